#include "lights/rect.h"

#include "reyes/util/check.h"
#include "reyes/util/fast_math.h"

#include <type_traits>

namespace tress {

namespace {

constexpr double k_two_pi_d = 2.0 * 3.14159265358979323846;
// Below this solid angle (sr) the rectangle is sampled by area: the cancellation in
// S = sum(gamma) - 2 pi would cost digits, and area sampling is uniform in solid angle there.
constexpr double k_min_solid_angle = 1e-7;

enum class RectMode : int { spherical = 0, area = 1 };

// Per-point constants of Urena et al. 2013, section 3: the rectangle [x0,x1] x [y0,y1] at
// z = z0 < 0 in a frame at p whose x, y axes are the rectangle's edges.
struct RectState {
    double x0, y0, z0, x1, y1;
    double b0, b1, k, S;
    float z_sign;  // the frame's z axis is z_sign * m_ez
    RectMode mode;
};

}  // namespace

RectLight::RectLight(const Vec3f& corner, const Vec3f& edge_x, const Vec3f& edge_y,
                     const Vec3f& normal, const Color3f& L, bool two_sided)
    : PlanarLight(L, PlanarEmitter(PlanarEmitter::Shape::parallelogram, corner, edge_x, edge_y,
                                   normal, two_sided)) {
    m_len_x = glm::length(edge_x);
    m_len_y = glm::length(edge_y);
    m_ex = edge_x / m_len_x;
    m_ey = edge_y / m_len_y;
    m_rectangle = std::abs(glm::dot(m_ex, m_ey)) < 1e-5f;
    m_ez = glm::normalize(glm::cross(m_ex, m_ey));
}

namespace {

// Fills the spherical-rectangle constants; false if the rectangle must be sampled by area.
bool spherical_setup(const Vec3f& p, const Vec3f& corner, const Vec3f& ex, const Vec3f& ey,
                     const Vec3f& ez, double len_x, double len_y, RectState& s) {
    const Vec3d d = Vec3d(corner) - Vec3d(p);
    double z0 = glm::dot(d, Vec3d(ez));
    s.z_sign = 1.0f;
    if (z0 > 0.0) {
        z0 = -z0;
        s.z_sign = -1.0f;
    }
    if (!(z0 < 0.0)) return false;
    s.x0 = glm::dot(d, Vec3d(ex));
    s.y0 = glm::dot(d, Vec3d(ey));
    s.z0 = z0;
    s.x1 = s.x0 + len_x;
    s.y1 = s.y0 + len_y;
    const double z2 = z0 * z0;
    // z components of the unit normals of the four planes through p and an edge.
    const double n0z = -s.y0 / std::sqrt(z2 + s.y0 * s.y0);
    const double n1z = s.x1 / std::sqrt(z2 + s.x1 * s.x1);
    const double n2z = s.y1 / std::sqrt(z2 + s.y1 * s.y1);
    const double n3z = -s.x0 / std::sqrt(z2 + s.x0 * s.x0);
    const auto angle = [](double c) { return std::acos(std::clamp(c, -1.0, 1.0)); };
    const double g0 = angle(-n0z * n1z), g1 = angle(-n1z * n2z);
    const double g2 = angle(-n2z * n3z), g3 = angle(-n3z * n0z);
    s.b0 = n0z;
    s.b1 = n2z;
    s.k = k_two_pi_d - g2 - g3;
    s.S = g0 + g1 + g2 + g3 - k_two_pi_d;
    return s.S >= k_min_solid_angle && std::isfinite(s.S);
}

}  // namespace

double RectLight::solid_angle(const Vec3f& p) const {
    if (!m_emitter.lit_side(p) || !m_rectangle) return 0.0;
    RectState s{};
    spherical_setup(p, m_emitter.origin(), m_ex, m_ey, m_ez, m_len_x, m_len_y, s);
    return std::max(s.S, 0.0);
}

bool RectLight::prepare(const Vec3f& p, LightPoint& lp) const {
    lp.p = p;
    if (is_black(m_L) || !m_emitter.lit_side(p)) return false;
    RectState s{};
    const bool spherical =
        m_rectangle && spherical_setup(p, m_emitter.origin(), m_ex, m_ey, m_ez, m_len_x, m_len_y, s);
    s.mode = spherical ? RectMode::spherical : RectMode::area;
    store_point_state(lp, s);
    return true;
}

namespace {

// The arithmetic of spherical_point on double, on two doubles in SSE2 lanes (GCC's vector type:
// + - * / are lane-wise) or on four (D4), with std::max's, std::clamp's and the ternary's
// choices, so that a lane equals the scalar result bit for bit.
inline double sqrt_of(double x) { return std::sqrt(x); }
inline __v2df sqrt_of(__v2df x) { return _mm_sqrt_pd(x); }
inline double select_lt(double a, double b, double yes, double no) { return a < b ? yes : no; }
inline __v2df select_lt(__v2df a, __v2df b, __v2df yes, __v2df no) {
    const __m128d m = _mm_cmplt_pd(a, b);
    return _mm_or_pd(_mm_and_pd(m, yes), _mm_andnot_pd(m, no));
}
template <typename T>
T max_of(T a, T b) { return select_lt(a, b, b, a); }  // std::max(a, b)
template <typename T>
T clamp_of(T v, T lo, T hi) {  // std::clamp(v, lo, hi)
    return select_lt(v, lo, lo, select_lt(hi, v, hi, v));
}
inline double copysign_of(double magnitude, double sign) { return std::copysign(magnitude, sign); }
inline __v2df copysign_of(__v2df magnitude, __v2df sign) {
    const __m128d bit = _mm_set1_pd(-0.0);
    return _mm_or_pd(_mm_andnot_pd(bit, magnitude), _mm_and_pd(bit, sign));
}
// Four doubles as two pairs of lanes, each operation on one pair then the other: two
// independent dependency chains in the instruction stream, which the CPU overlaps (the sampler
// is one long chain of square roots and divisions).
struct D4 {
    __v2df a, b;
};
inline D4 operator+(D4 x, D4 y) { return {x.a + y.a, x.b + y.b}; }
inline D4 operator-(D4 x, D4 y) { return {x.a - y.a, x.b - y.b}; }
inline D4 operator*(D4 x, D4 y) { return {x.a * y.a, x.b * y.b}; }
inline D4 operator/(D4 x, D4 y) { return {x.a / y.a, x.b / y.b}; }
inline D4 operator+(D4 x, double y) { return {x.a + y, x.b + y}; }
inline D4 operator-(D4 x, double y) { return {x.a - y, x.b - y}; }
inline D4 operator*(D4 x, double y) { return {x.a * y, x.b * y}; }
inline D4 operator-(double x, D4 y) { return {x - y.a, x - y.b}; }
inline D4 operator/(double x, D4 y) { return {x / y.a, x / y.b}; }
inline D4 sqrt_of(D4 x) { return {sqrt_of(x.a), sqrt_of(x.b)}; }
inline D4 select_lt(D4 x, D4 y, D4 yes, D4 no) {
    return {select_lt(x.a, y.a, yes.a, no.a), select_lt(x.b, y.b, yes.b, no.b)};
}
inline D4 copysign_of(D4 m, D4 s) { return {copysign_of(m.a, s.a), copysign_of(m.b, s.b)}; }
using tress::sincos_double;
inline SinCosOf<D4> sincos_double(D4 x) {
    const SinCosOf<__v2df> a = tress::sincos_double(x.a), b = tress::sincos_double(x.b);
    return {{a.sin, b.sin}, {a.cos, b.cos}};
}

template <typename T>
T splat(double v) {
    if constexpr (std::is_same_v<T, double>) return v;
    else if constexpr (std::is_same_v<T, D4>) return {_mm_set1_pd(v), _mm_set1_pd(v)};
    else return _mm_set1_pd(v);
}

template <typename T>
struct RectPoint {
    T x, y;
};

// Urena et al. 2013, Algorithm 1: u.x picks the sub-solid-angle S * u.x, which fixes the x
// coordinate; u.y is linear in the sine of the elevation along that column. With cu = sign(fu)
// / sqrt(fu^2 + b0^2), xu = -cu z0 / sqrt(1 - cu^2) simplifies to sign(fu) |z0| / sqrt(fu^2 +
// b0^2 - 1) (z0 < 0): one square root and division fewer. The point (x, y) on the rectangle in
// the frame of RectState.
template <typename T>
[[gnu::always_inline]] inline RectPoint<T> spherical_point(const RectState& s, T ux, T uy) {
    const T au = ux * s.S + s.k;
    const SinCosOf<T> a = sincos_double(au);
    const T fu = (a.cos * s.b0 - s.b1) / a.sin;
    T xu = copysign_of(splat<T>(s.z0), fu) /
           sqrt_of(max_of(fu * fu + s.b0 * s.b0 - 1.0, splat<T>(1e-300)));
    xu = clamp_of(xu, splat<T>(s.x0), splat<T>(s.x1));
    const T dd = sqrt_of(xu * xu + s.z0 * s.z0);
    const T h0 = s.y0 / sqrt_of(dd * dd + s.y0 * s.y0);
    const T h1 = s.y1 / sqrt_of(dd * dd + s.y1 * s.y1);
    const T hv = h0 + uy * (h1 - h0), hv2 = hv * hv;
    // (The quotient of a lane that takes y1 may be NaN; it is not selected.)
    T yv = select_lt(hv2, splat<T>(1.0 - 1e-14), (hv * dd) / sqrt_of(1.0 - hv2), splat<T>(s.y1));
    yv = clamp_of(yv, splat<T>(s.y0), splat<T>(s.y1));
    return {xu, yv};
}

}  // namespace

bool RectLight::finish_sample(const Vec3f& v, float pdf, LightSample& out) const {
    out.pdf = pdf;
    const float dist = glm::length(v);
    if (!(dist > 0.0f) || !(out.pdf > 0.0f) || !std::isfinite(out.pdf)) return false;
    out.wi = v / dist;
    out.distance = dist;
    out.Li = m_L;
    return is_finite(out.wi);
}

Vec3f RectLight::from_frame(double x, double y, double z0_signed) const {
    const Vec3d local = x * Vec3d(m_ex) + y * Vec3d(m_ey) + z0_signed * Vec3d(m_ez);
    return Vec3f(local);
}

bool RectLight::sample(const LightPoint& lp, Vec2f u, LightTable, LightSample& out) const {
    const RectState s = load_point_state<RectState>(lp);
    if (s.mode == RectMode::spherical) {
        const RectPoint<double> q = spherical_point(s, double(u.x), double(u.y));
        return finish_sample(from_frame(q.x, q.y, s.z0 * s.z_sign),
                             static_cast<float>(1.0 / s.S), out);
    }
    const Vec3f q = m_emitter.origin() + u.x * m_emitter.axis_x() + u.y * m_emitter.axis_y();
    const Vec3f v = q - lp.p;
    const float d2 = glm::dot(v, v);
    const float cos_l = std::abs(glm::dot(v, m_emitter.normal())) / std::sqrt(d2);
    return finish_sample(v, d2 / (m_emitter.area() * cos_l), out);
}

int RectLight::sample_n(const LightPoint& lp, std::span<const Vec2f> u, LightTable table,
                        std::span<LightSample> out) const {
    TRESS_CHECK(u.size() == out.size());
    const RectState s = load_point_state<RectState>(lp);
    if (s.mode != RectMode::spherical) return Light::sample_n(lp, u, table, out);
    // Four samples at a time in two pairs of double lanes (the sampler is a chain of square
    // roots and divisions: two chains of two lanes for the latency of one), then each finished
    // as sample() does; the last one to three one by one.
    const float pdf = static_cast<float>(1.0 / s.S);
    const double z = s.z0 * s.z_sign;
    int drawn = 0;
    auto finish = [&](size_t i, double x, double y) {
        if (finish_sample(from_frame(x, y, z), pdf, out[i])) ++drawn;
        else out[i] = LightSample{};
    };
    size_t i = 0;
    for (; i + 3 < u.size(); i += 4) {
        const RectPoint<D4> q = spherical_point(
            s, D4{__v2df{double(u[i].x), double(u[i + 1].x)},
                  __v2df{double(u[i + 2].x), double(u[i + 3].x)}},
            D4{__v2df{double(u[i].y), double(u[i + 1].y)},
               __v2df{double(u[i + 2].y), double(u[i + 3].y)}});
        alignas(16) double x[4], y[4];
        _mm_store_pd(x, q.x.a);
        _mm_store_pd(x + 2, q.x.b);
        _mm_store_pd(y, q.y.a);
        _mm_store_pd(y + 2, q.y.b);
        for (int j = 0; j < 4; ++j) finish(i + j, x[j], y[j]);
    }
    for (; i < u.size(); ++i) {
        const RectPoint<double> q = spherical_point(s, double(u[i].x), double(u[i].y));
        finish(i, q.x, q.y);
    }
    return drawn;
}

float RectLight::pdf(const LightPoint& lp, const Vec3f& wi, LightTable) const {
    float cos_l = 0.0f;
    const float t = m_emitter.intersect(lp.p, wi, cos_l);
    if (t == 0.0f) return 0.0f;
    const RectState s = load_point_state<RectState>(lp);
    if (s.mode == RectMode::spherical) return static_cast<float>(1.0 / s.S);
    return t * t / (m_emitter.area() * cos_l);
}

bool RectLight::eval(const LightPoint& lp, const Vec3f& wi, LightTable table,
                     LightHit& out) const {
    float cos_l = 0.0f;
    const float t = m_emitter.intersect(lp.p, wi, cos_l);
    if (t == 0.0f || is_black(m_L)) {
        out = LightHit{};
        return false;
    }
    out.Le = m_L;
    out.distance = t;
    out.pdf = pdf(lp, wi, table);
    return true;
}

}  // namespace tress
