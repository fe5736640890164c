#include "reyes/curves.h"

#include "reyes/util/check.h"
#include "reyes/util/hash.h"
#include "shading/occlusion.h"

#include <emmintrin.h>

#include <algorithm>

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

// hash_combine({a, k}) for one a and many k (a grid's vertex ids): reyes/util/hash.h's recurrence
// with its first round, which depends on a alone, done once.
class VertexIds {
public:
    constexpr explicit VertexIds(uint64_t a)
        : m_h(hash_combine({a})), m_add(k_golden + (m_h << 6) + (m_h >> 2)) {}
    constexpr uint64_t operator()(uint64_t k) const { return mix64(m_h ^ (k + m_add)); }

private:
    static constexpr uint64_t k_golden = 0x9e3779b97f4a7c15ull;  // hash_combine's constant
    uint64_t m_h, m_add;
};
static_assert(VertexIds(0)(0) == hash_combine({0, 0}));
static_assert(VertexIds(0x123456789abcdefull)(77) == hash_combine({0x123456789abcdefull, 77}));
static_assert(VertexIds(~0ull)(~0ull) == hash_combine({~0ull, ~0ull}));

/// The frame of one diced row: its centre, unit tangent, unit sideways direction and normal, and
/// its width.
struct RowFrame {
    Vec3f P, T, side, normal;
    float width;
};

// One row's frame from its channel values and derivatives (`value`, `dvalue`, stride floats).
RowFrame row_frame(const CurveData& d, const float* q, const float* value, const float* dvalue,
                   const Vec3f& previous_T, const Camera& camera) {
    const int stride = d.stride();
    RowFrame f;
    f.P = Vec3f(value[0], value[1], value[2]);
    // The tangent: the derivative, or the chord where CVs coincide, or the previous tangent.
    Vec3f T(dvalue[0], dvalue[1], dvalue[2]);
    if (!(glm::dot(T, T) > 1e-30f)) {
        T = Vec3f(q[3 * stride] - q[0], q[3 * stride + 1] - q[1], q[3 * stride + 2] - q[2]);
        if (!(glm::dot(T, T) > 1e-30f)) T = previous_T != Vec3f(0.0f) ? previous_T : Vec3f(0, 1, 0);
    }
    T = glm::normalize(T);
    const Vec3f view = camera.view_vector(f.P);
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
    f.T = T;
    f.side = side;
    f.normal = normal;
    f.width = std::abs(value[3]);
    return f;
}

// The frames of four rows (at t[0..3]) of a camera-facing ribbon (no N), one row per SSE lane:
// each lane performs row_frame()'s operations in the same order (the Bernstein weights of
// bernstein(), each channel as ((w0 q0 + w1 q1) + w2 q2) + w3 q3, glm::dot as (x x + y y) + z z,
// glm::normalize as v * (1 / sqrt(dot(v, v))), glm::cross, the view vector -normalize(P) or
// (0, 0, -1)), so every row equals row_frame() bit for bit. Returns false when a row needs
// one of row_frame()'s fallbacks (a degenerate derivative or side): the caller then uses it.
bool facing_frames4(const float* q, int stride, const float t[4], bool perspective,
                    RowFrame out[4]) {
    const __m128 vt = _mm_loadu_ps(t);
    const __m128 one = _mm_set1_ps(1.0f), three = _mm_set1_ps(3.0f), six = _mm_set1_ps(6.0f);
    const __m128 s = _mm_sub_ps(one, vt);
    const __m128 w0 = _mm_mul_ps(_mm_mul_ps(s, s), s);
    const __m128 w1 = _mm_mul_ps(_mm_mul_ps(_mm_mul_ps(three, vt), s), s);
    const __m128 w2 = _mm_mul_ps(_mm_mul_ps(_mm_mul_ps(three, vt), vt), s);
    const __m128 w3 = _mm_mul_ps(_mm_mul_ps(vt, vt), vt);
    const __m128 d0 = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(-3.0f), s), s);
    const __m128 d1 = _mm_sub_ps(_mm_mul_ps(_mm_mul_ps(three, s), s),
                                 _mm_mul_ps(_mm_mul_ps(six, vt), s));
    const __m128 d2 = _mm_sub_ps(_mm_mul_ps(_mm_mul_ps(six, vt), s),
                                 _mm_mul_ps(_mm_mul_ps(three, vt), vt));
    const __m128 d3 = _mm_mul_ps(_mm_mul_ps(three, vt), vt);
    auto channel = [&](__m128 a, __m128 b, __m128 c, __m128 e, int k) {
        __m128 r = _mm_add_ps(_mm_mul_ps(a, _mm_set1_ps(q[k])),
                              _mm_mul_ps(b, _mm_set1_ps(q[stride + k])));
        r = _mm_add_ps(r, _mm_mul_ps(c, _mm_set1_ps(q[2 * stride + k])));
        return _mm_add_ps(r, _mm_mul_ps(e, _mm_set1_ps(q[3 * stride + k])));
    };
    auto dot = [](__m128 ax, __m128 ay, __m128 az, __m128 bx, __m128 by, __m128 bz) {
        return _mm_add_ps(_mm_add_ps(_mm_mul_ps(ax, bx), _mm_mul_ps(ay, by)), _mm_mul_ps(az, bz));
    };
    const __m128 sign = _mm_set1_ps(-0.0f);
    const __m128 px = channel(w0, w1, w2, w3, 0), py = channel(w0, w1, w2, w3, 1);
    const __m128 pz = channel(w0, w1, w2, w3, 2);
    const __m128 width = _mm_andnot_ps(sign, channel(w0, w1, w2, w3, 3));
    __m128 tx = channel(d0, d1, d2, d3, 0), ty = channel(d0, d1, d2, d3, 1);
    __m128 tz = channel(d0, d1, d2, d3, 2);
    const __m128 tt = dot(tx, ty, tz, tx, ty, tz);
    __m128 ok = _mm_cmpgt_ps(tt, _mm_set1_ps(1e-30f));
    const __m128 inv_t = _mm_div_ps(one, _mm_sqrt_ps(tt));
    tx = _mm_mul_ps(tx, inv_t), ty = _mm_mul_ps(ty, inv_t), tz = _mm_mul_ps(tz, inv_t);
    __m128 vx = _mm_setzero_ps(), vy = _mm_setzero_ps(), vz = _mm_set1_ps(-1.0f);
    if (perspective) {
        const __m128 inv_p = _mm_div_ps(one, _mm_sqrt_ps(dot(px, py, pz, px, py, pz)));
        vx = _mm_xor_ps(_mm_mul_ps(px, inv_p), sign);
        vy = _mm_xor_ps(_mm_mul_ps(py, inv_p), sign);
        vz = _mm_xor_ps(_mm_mul_ps(pz, inv_p), sign);
    }
    // side = cross(T, view), then normalised.
    __m128 sx = _mm_sub_ps(_mm_mul_ps(ty, vz), _mm_mul_ps(vy, tz));
    __m128 sy = _mm_sub_ps(_mm_mul_ps(tz, vx), _mm_mul_ps(vz, tx));
    __m128 sz = _mm_sub_ps(_mm_mul_ps(tx, vy), _mm_mul_ps(vx, ty));
    const __m128 ss = dot(sx, sy, sz, sx, sy, sz);
    ok = _mm_and_ps(ok, _mm_cmpgt_ps(ss, _mm_set1_ps(1e-20f)));
    if (_mm_movemask_ps(ok) != 0xf) return false;
    const __m128 inv_s = _mm_div_ps(one, _mm_sqrt_ps(ss));
    sx = _mm_mul_ps(sx, inv_s), sy = _mm_mul_ps(sy, inv_s), sz = _mm_mul_ps(sz, inv_s);
    // normal = cross(side, T), facing the viewer.
    __m128 nx = _mm_sub_ps(_mm_mul_ps(sy, tz), _mm_mul_ps(ty, sz));
    __m128 ny = _mm_sub_ps(_mm_mul_ps(sz, tx), _mm_mul_ps(tz, sx));
    __m128 nz = _mm_sub_ps(_mm_mul_ps(sx, ty), _mm_mul_ps(tx, sy));
    const __m128 flip =
        _mm_and_ps(_mm_cmplt_ps(dot(nx, ny, nz, vx, vy, vz), _mm_setzero_ps()), sign);
    nx = _mm_xor_ps(nx, flip), ny = _mm_xor_ps(ny, flip), nz = _mm_xor_ps(nz, flip);
    alignas(16) float lanes[13][4];
    const __m128 all[13] = {px, py, pz, tx, ty, tz, sx, sy, sz, nx, ny, nz, width};
    for (int c = 0; c < 13; ++c) _mm_store_ps(lanes[c], all[c]);
    for (int r = 0; r < 4; ++r) {
        out[r].P = Vec3f(lanes[0][r], lanes[1][r], lanes[2][r]);
        out[r].T = Vec3f(lanes[3][r], lanes[4][r], lanes[5][r]);
        out[r].side = Vec3f(lanes[6][r], lanes[7][r], lanes[8][r]);
        out[r].normal = Vec3f(lanes[9][r], lanes[10][r], lanes[11][r]);
        out[r].width = lanes[12][r];
    }
    return true;
}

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
    const bool perspective = camera.projection() == ProjectionKind::perspective;
    const VertexIds vertex_id(id());
    // u of each column, the same in every row.
    Scratch us(static_cast<size_t>(nu));
    for (int i = 0; i < nu; ++i) us[size_t(i)] = i / float(nu - 1);
    Vec3f* const out_P = grid.P.data();
    Vec3f* const out_N = grid.N.data();
    Vec3f* const out_T = grid.T.data();
    float* const out_u = grid.u.data();
    float* const out_v = grid.v.data();
    float* const out_width = grid.width.data();
    Color3f* const out_Cs = grid.Cs.data();
    Color3f* const out_Os = grid.Os.data();
    uint64_t* const out_id = grid.id.data();
    Vec3f previous_T(0.0f);
    // Rows four at a time: camera-facing frames from facing_frames4, else (normals given, or a
    // row of the four needs a fallback) row by row.
    RowFrame frames[4];
    for (int j0 = 0; j0 < nv; j0 += 4) {
        const int count = std::min(4, nv - j0);
        float ts[4];
        for (int r = 0; r < 4; ++r) ts[r] = (j0 + std::min(r, count - 1)) / float(nv - 1);
        const bool four = d.ch_N < 0 && facing_frames4(q.data(), stride, ts, perspective, frames);
        for (int r = 0; r < count; ++r) {
            const int j = j0 + r;
            const float t = ts[r];
            float w[4], dw[4];
            bernstein(t, w, dw);
            RowFrame& f = frames[r];
            if (four) {
                // The other channels (colours, extras) of the row.
                for (int k = 4; k < stride; ++k)
                    value[k] = w[0] * q[k] + w[1] * q[stride + k] + w[2] * q[2 * stride + k] +
                               w[3] * q[3 * stride + k];
            } else {
                for (int k = 0; k < stride; ++k) {
                    value[k] = w[0] * q[k] + w[1] * q[stride + k] + w[2] * q[2 * stride + k] +
                               w[3] * q[3 * stride + k];
                    dvalue[k] = dw[0] * q[k] + dw[1] * q[stride + k] + dw[2] * q[2 * stride + k] +
                                dw[3] * q[3 * stride + k];
                }
                f = row_frame(d, q.data(), value.data(), dvalue.data(), previous_T, camera);
            }
            previous_T = f.T;
            const Color3f Cs = d.ch_Cs >= 0
                                   ? Color3f(value[d.ch_Cs], value[d.ch_Cs + 1], value[d.ch_Cs + 2])
                                   : d.constant_Cs;
            const Color3f Os = d.ch_Os >= 0
                                   ? Color3f(value[d.ch_Os], value[d.ch_Os + 1], value[d.ch_Os + 2])
                                   : d.constant_Os;
            const float v_curve = (local_segment + glm::mix(m_t0, m_t1, t)) / nsegs;
            for (int i = 0; i < nu; ++i) {
                const float u = us[size_t(i)];
                const int k = grid.index(i, j);
                out_P[k] = f.P + ((u - 0.5f) * f.width) * f.side;
                out_N[k] = f.normal;
                out_T[k] = f.T;
                out_u[k] = u;
                out_v[k] = v_curve;
                out_width[k] = f.width;
                out_Cs[k] = Cs;
                out_Os[k] = Os;
                out_id[k] = vertex_id(uint64_t(k));
                for (size_t e = 0; e < d.extras.size(); ++e) {
                    const CurveData::Extra& ex = d.extras[e];
                    float* dst = &grid.primvars[e].values[size_t(k) * ex.components];
                    for (int m = 0; m < ex.components; ++m)
                        dst[m] = ex.channel >= 0 ? value[ex.channel + m] : ex.value[m];
                }
            }
        }
    }
}

}  // namespace tress
