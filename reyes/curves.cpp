#include "reyes/curves.h"

#include "reyes/util/check.h"
#include "reyes/util/hash.h"
#include "shading/occlusion.h"

namespace tress {

namespace {

// The controls of [t0, t1] of a cubic Bezier, for every channel (two de Casteljau splits).
void bezier_subrange(const float* in, float* out, int stride, float t0, float t1) {
    for (int k = 0; k < stride; ++k) {
        float p[4] = {in[k], in[stride + k], in[2 * stride + k], in[3 * stride + k]};
        // Left part of a split at t1: p0, p01, p012, p0123.
        auto split_left = [](float q[4], float t) {
            const float a = glm::mix(q[0], q[1], t), b = glm::mix(q[1], q[2], t),
                        c = glm::mix(q[2], q[3], t);
            const float d = glm::mix(a, b, t), e = glm::mix(b, c, t);
            q[1] = a;
            q[2] = d;
            q[3] = glm::mix(d, e, t);
        };
        auto split_right = [](float q[4], float t) {
            const float a = glm::mix(q[0], q[1], t), b = glm::mix(q[1], q[2], t),
                        c = glm::mix(q[2], q[3], t);
            const float d = glm::mix(a, b, t), e = glm::mix(b, c, t);
            q[0] = glm::mix(d, e, t);
            q[1] = e;
            q[2] = c;
        };
        if (t1 < 1.0f) split_left(p, t1);
        if (t0 > 0.0f) split_right(p, t1 > 0.0f ? t0 / t1 : 0.0f);
        for (int i = 0; i < 4; ++i) out[i * stride + k] = p[i];
    }
}

}  // namespace

CurvesPrimitive::CurvesPrimitive(std::shared_ptr<const Attributes> attributes, uint64_t id,
                                 std::shared_ptr<const CurveData> data, int first_curve,
                                 int end_curve, const CurvesPrimitive* root)
    : Primitive(std::move(attributes), id),
      m_data(std::move(data)),
      m_first(first_curve),
      m_end(end_curve),
      m_root(root) {}

Bounds3f CurvesPrimitive::bound() const {
    Bounds3f b;
    for (int c = m_first; c < m_end; ++c) b.extend(m_data->curve_bound(c));
    return b;
}

namespace {

// A non-owning alias of p (no control block, so copying it costs no atomic operation): split
// pieces borrow their root primitive's attributes and curve data, and the root outlives them
// (the scene owns it through the render; see curves.h).
template <typename T>
std::shared_ptr<const T> borrow(const std::shared_ptr<const T>& p) {
    return std::shared_ptr<const T>(std::shared_ptr<const T>(), p.get());
}

// The leaf of local segment s of stored curve `curve`: its id hashes the request id with the
// curve's request index, whatever the stored order and however the curve was split to reach it.
std::unique_ptr<Primitive> make_segment(const Primitive& parent,
                                        const std::shared_ptr<const CurveData>& data, int curve,
                                        int s, const CurvesPrimitive* root) {
    const uint64_t seg_id =
        hash_combine({parent.id(), uint64_t(data->source_curve(curve)), uint64_t(s)});
    return std::make_unique<CurveSegment>(borrow(parent.shared_attributes()), seg_id, borrow(data),
                                          curve, data->first_segment(curve) + s, 0.0f, 1.0f,
                                          parent.id(), root);
}

// Splits local segments [first, end) (at least two) of a curve into two halves.
void split_span(const Primitive& parent, const std::shared_ptr<const CurveData>& data, int curve,
                int first, int end, const CurvesPrimitive* root,
                std::vector<std::unique_ptr<Primitive>>& out) {
    const int mid = first + (end - first) / 2;
    for (const auto& [a, b] : {std::pair(first, mid), std::pair(mid, end)}) {
        if (b - a == 1)
            out.push_back(make_segment(parent, data, curve, a, root));
        else
            out.push_back(std::make_unique<CurveSpan>(borrow(parent.shared_attributes()),
                                                      parent.id(), borrow(data), curve, a, b,
                                                      root));
    }
}

// PieceRef::kind of the curve pieces.
constexpr uint8_t k_kind_range = 0, k_kind_span = 1, k_kind_segment = 2;

}  // namespace

void CurvesPrimitive::split(const DiceContext&, std::vector<std::unique_ptr<Primitive>>& out) const {
    // Ranges of curves halve (in space: the curves are stored in spatial order); one curve halves
    // its segment range, so the parts of it in later bands of buckets wait as one piece.
    const CurvesPrimitive* r = &root();
    if (m_end - m_first > 1) {
        const int mid = m_first + (m_end - m_first) / 2;
        out.push_back(std::make_unique<CurvesPrimitive>(borrow(shared_attributes()), id(),
                                                        borrow(m_data), m_first, mid, r));
        out.push_back(std::make_unique<CurvesPrimitive>(borrow(shared_attributes()), id(),
                                                        borrow(m_data), mid, m_end, r));
        return;
    }
    for (int c = m_first; c < m_end; ++c) {
        const int n = m_data->segment_count(c);
        if (n > 1)
            split_span(*this, m_data, c, 0, n, r, out);
        else if (n == 1)
            out.push_back(make_segment(*this, m_data, c, 0, r));
    }
}

bool CurvesPrimitive::compact(PieceRef& ref) const {
    ref = PieceRef{};
    ref.root = &root();
    ref.id = id();
    ref.index[0] = m_first;
    ref.index[1] = m_end;
    ref.kind = k_kind_range;
    return true;
}

const Primitive& CurvesPrimitive::expand(const PieceRef& ref, PieceStorage& storage) const {
    TRESS_CHECK(ref.root == this && m_root == nullptr);
    const auto attributes = borrow(shared_attributes());
    const auto data = borrow(m_data);
    switch (ref.kind) {
    case k_kind_range:
        return storage.emplace<CurvesPrimitive>(attributes, id(), data, ref.index[0],
                                                ref.index[1], this);
    case k_kind_span:
        return storage.emplace<CurveSpan>(attributes, id(), data, ref.index[0], ref.index[1],
                                          ref.index[2], this);
    default:
        TRESS_CHECK_OP(int(ref.kind), ==, int(k_kind_segment));
        return storage.emplace<CurveSegment>(attributes, ref.id, data, ref.index[0],
                                             ref.index[1], ref.t[0], ref.t[1], id(), this);
    }
}

CurveSpan::CurveSpan(std::shared_ptr<const Attributes> attributes, uint64_t request_id,
                     std::shared_ptr<const CurveData> data, int curve, int first_segment,
                     int end_segment, const CurvesPrimitive* root)
    : Primitive(std::move(attributes), request_id),
      m_data(std::move(data)),
      m_curve(curve),
      m_first(first_segment),
      m_end(end_segment),
      m_root(root) {}

Bounds3f CurveSpan::bound() const {
    const int stride = m_data->stride();
    const int base = m_data->first_segment(m_curve);
    Bounds3f b;
    float max_width = 0.0f;
    for (int s = m_first; s < m_end; ++s) {
        const float* q = m_data->controls(base + s);
        for (int k = 0; k < 4; ++k) {
            b.extend(Vec3f(q[k * stride], q[k * stride + 1], q[k * stride + 2]));
            max_width = std::max(max_width, std::abs(q[k * stride + 3]));
        }
    }
    b.pad(0.5f * max_width);
    return b;
}

void CurveSpan::split(const DiceContext&, std::vector<std::unique_ptr<Primitive>>& out) const {
    split_span(*this, m_data, m_curve, m_first, m_end, m_root, out);
}

bool CurveSpan::compact(PieceRef& ref) const {
    if (!m_root) return false;
    ref = PieceRef{};
    ref.root = m_root;
    ref.id = id();
    ref.index[0] = m_curve;
    ref.index[1] = m_first;
    ref.index[2] = m_end;
    ref.kind = k_kind_span;
    return true;
}

CurveSegment::CurveSegment(std::shared_ptr<const Attributes> attributes, uint64_t id,
                           std::shared_ptr<const CurveData> data, int curve, int segment, float t0,
                           float t1, uint64_t request_id, const CurvesPrimitive* root)
    : Primitive(std::move(attributes), id),
      m_data(std::move(data)),
      m_curve(curve),
      m_segment(segment),
      m_t0(t0),
      m_t1(t1),
      m_request_id(request_id),
      m_root(root) {}

bool CurveSegment::compact(PieceRef& ref) const {
    if (!m_root) return false;
    ref = PieceRef{};
    ref.root = m_root;
    ref.id = id();
    ref.index[0] = m_curve;
    ref.index[1] = m_segment;
    ref.t[0] = m_t0;
    ref.t[1] = m_t1;
    ref.kind = k_kind_segment;
    return true;
}

namespace {

// Scratch floats for a segment's control values (4 x stride) or one evaluated value: on the
// stack for the usual strides, so bounding, rating and dicing a piece do not allocate.
class Scratch {
public:
    explicit Scratch(size_t n) : m_data(m_local) {
        if (n > k_local) {
            m_heap.resize(n);
            m_data = m_heap.data();
        }
    }
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;
    float* data() { return m_data; }
    float& operator[](size_t i) { return m_data[i]; }

private:
    static constexpr size_t k_local = 96;
    float m_local[k_local];
    std::vector<float> m_heap;
    float* m_data;
};

}  // namespace

void CurveSegment::sub_controls(float* out) const {
    bezier_subrange(m_data->controls(m_segment), out, m_data->stride(), m_t0, m_t1);
}

Bounds3f CurveSegment::bound() const {
    const int stride = m_data->stride();
    Scratch q(4 * size_t(stride));
    sub_controls(q.data());
    Bounds3f b;
    float max_width = 0.0f;
    for (int k = 0; k < 4; ++k) {
        b.extend(Vec3f(q[k * stride], q[k * stride + 1], q[k * stride + 2]));
        max_width = std::max(max_width, std::abs(q[k * stride + 3]));
    }
    b.pad(0.5f * max_width);
    return b;
}

std::optional<Vec2i> CurveSegment::dice_rate(const DiceContext& ctx) const {
    const Camera& camera = *ctx.camera;
    const int stride = m_data->stride();
    Scratch q(4 * size_t(stride));
    sub_controls(q.data());
    Vec2f r[4];
    float max_raster_width = 0.0f;
    for (int k = 0; k < 4; ++k) {
        const Vec3f p(q[k * stride], q[k * stride + 1], q[k * stride + 2]);
        if (camera.projection() == ProjectionKind::perspective && !(p.z > 1e-6f)) return std::nullopt;
        const Vec3f rp = camera.raster_from_camera(p);
        r[k] = Vec2f(rp);
        const float w = std::abs(q[k * stride + 3]);
        const Vec2f rw(camera.raster_from_camera(p + Vec3f(w, 0.0f, 0.0f)));
        max_raster_width = std::max(max_raster_width, glm::length(rw - r[k]));
    }
    const float length = glm::length(r[1] - r[0]) + glm::length(r[2] - r[1]) + glm::length(r[3] - r[2]);
    if (!std::isfinite(length) || !std::isfinite(max_raster_width)) return std::nullopt;
    const float edge = std::sqrt(std::max(attributes().shading_rate, 1e-4f));
    const int nu = std::clamp(static_cast<int>(std::ceil(max_raster_width / edge)), 1, 16);
    const int nv = std::max(1, static_cast<int>(std::ceil(length / edge)));
    if (static_cast<int64_t>(nu) * nv > ctx.max_grid_size) return std::nullopt;
    return Vec2i(nu, nv);
}

void CurveSegment::split(const DiceContext&, std::vector<std::unique_ptr<Primitive>>& out) const {
    const float tm = 0.5f * (m_t0 + m_t1);
    out.push_back(std::make_unique<CurveSegment>(borrow(shared_attributes()), child_id(0),
                                                 borrow(m_data), m_curve, m_segment, m_t0, tm,
                                                 m_request_id, m_root));
    out.push_back(std::make_unique<CurveSegment>(borrow(shared_attributes()), child_id(1),
                                                 borrow(m_data), m_curve, m_segment, tm, m_t1,
                                                 m_request_id, m_root));
}

void CurveSegment::dice(const DiceContext& ctx, Vec2i rate, Grid& grid) const {
    const CurveData& d = *m_data;
    const int stride = d.stride();
    Scratch q(4 * size_t(stride)), value(stride), dvalue(stride);
    sub_controls(q.data());
    const int nu = rate.x + 1, nv = rate.y + 1;
    grid.allocate(nu, nv, GridKind::hair);
    grid.attributes = &attributes();
    grid.primitive_id = id();
    grid.grid_id = id();
    grid.occluder_key = occluder_key(m_request_id, static_cast<uint32_t>(m_segment));
    grid.has_occluder_key = true;
    grid.primvars.clear();
    for (const CurveData::Extra& e : d.extras)
        grid.primvars.push_back({e.name, e.components, std::vector<float>(size_t(nu) * nv * e.components)});

    const int local_segment = m_segment - d.first_segment(m_curve);
    const float nsegs = static_cast<float>(d.segment_count(m_curve));
    const Camera& camera = *ctx.camera;
    Vec3f previous_T(0.0f);
    for (int j = 0; j < nv; ++j) {
        const float t = j / float(nv - 1);
        float w[4], dw[4];
        bernstein(t, w, dw);
        for (int k = 0; k < stride; ++k) {
            value[k] = w[0] * q[k] + w[1] * q[stride + k] + w[2] * q[2 * stride + k] + w[3] * q[3 * stride + k];
            dvalue[k] = dw[0] * q[k] + dw[1] * q[stride + k] + dw[2] * q[2 * stride + k] + dw[3] * q[3 * stride + k];
        }
        const Vec3f P(value[0], value[1], value[2]);
        // The tangent: the derivative, or the chord where CVs coincide, or the previous tangent.
        Vec3f T(dvalue[0], dvalue[1], dvalue[2]);
        if (!(glm::dot(T, T) > 1e-30f)) {
            T = Vec3f(q[3 * stride] - q[0], q[3 * stride + 1] - q[1], q[3 * stride + 2] - q[2]);
            if (!(glm::dot(T, T) > 1e-30f)) T = previous_T != Vec3f(0.0f) ? previous_T : Vec3f(0, 1, 0);
        }
        T = glm::normalize(T);
        previous_T = T;
        const Vec3f view = camera.view_vector(P);
        Vec3f side(0.0f), normal(0.0f);
        if (d.ch_N >= 0) {
            const Vec3f N(value[d.ch_N], value[d.ch_N + 1], value[d.ch_N + 2]);
            side = glm::cross(N, T);
            normal = N;
        }
        if (!(glm::dot(side, side) > 1e-20f)) {
            // Camera-facing: sideways is perpendicular to the tangent and the view vector.
            side = glm::cross(T, view);
            normal = Vec3f(0.0f);
        }
        if (!(glm::dot(side, side) > 1e-20f)) {
            Vec3f b2;
            coordinate_system(T, side, b2);  // looking straight down the fibre
        }
        side = glm::normalize(side);
        if (normal == Vec3f(0.0f)) {
            normal = glm::cross(side, T);
            if (glm::dot(normal, view) < 0.0f) normal = -normal;
        } else {
            normal = glm::normalize(normal - T * glm::dot(normal, T));
        }
        const float width = std::abs(value[3]);
        const Color3f Cs = d.ch_Cs >= 0 ? Color3f(value[d.ch_Cs], value[d.ch_Cs + 1], value[d.ch_Cs + 2])
                                        : d.constant_Cs;
        const Color3f Os = d.ch_Os >= 0 ? Color3f(value[d.ch_Os], value[d.ch_Os + 1], value[d.ch_Os + 2])
                                        : d.constant_Os;
        const float v_curve = (local_segment + glm::mix(m_t0, m_t1, t)) / nsegs;
        for (int i = 0; i < nu; ++i) {
            const float u = i / float(nu - 1);
            const int k = grid.index(i, j);
            grid.P[k] = P + ((u - 0.5f) * width) * side;
            grid.N[k] = normal;
            grid.T[k] = T;
            grid.u[k] = u;
            grid.v[k] = v_curve;
            grid.width[k] = width;
            grid.Cs[k] = Cs;
            grid.Os[k] = Os;
            grid.id[k] = hash_combine({id(), uint64_t(k)});
            for (size_t e = 0; e < d.extras.size(); ++e) {
                const CurveData::Extra& ex = d.extras[e];
                float* dst = &grid.primvars[e].values[size_t(k) * ex.components];
                for (int m = 0; m < ex.components; ++m)
                    dst[m] = ex.channel >= 0 ? value[ex.channel + m] : ex.value[m];
            }
        }
    }
}

}  // namespace tress
