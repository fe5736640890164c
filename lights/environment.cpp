#include "lights/environment.h"

#include "reyes/util/sampling.h"
#include "reyes/util/stats.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <memory>

namespace tress {

namespace {

const stats::Counter s_tables_built("lights/environment tables built");
const stats::Counter s_table_time("lights/environment table build", stats::Kind::time_ns);
const stats::Counter s_table_bytes("lights/environment table memory", stats::Kind::bytes);

// Below this share of the integral above the mean, a map counts as nearly constant and MIS
// compensation would only remove samples from where they are still useful.
constexpr double k_min_compensated_share = 0.01;

}  // namespace

EnvironmentLight::EnvironmentLight(const Mat3f& light_from_render, RgbImage map,
                                   const Color3f& constant, bool camera_visible)
    : m_light_from_render(light_from_render),
      m_render_from_light(glm::transpose(light_from_render)),
      m_constant(constant),
      m_camera_visible(camera_visible) {
    if (map.width <= 0 || map.height <= 0) {
        m_fluence = k_four_pi * luminance(m_constant);
        return;
    }
    const stats::ScopedTimer timer(s_table_time);
    m_grid = LatLongGrid(map.width, map.height);
    m_rgb = std::move(map.rgb);
    const int w = map.width, h = map.height;
    // Luminance once per texel (rows in parallel), and the solid-angle-weighted integral.
    std::unique_ptr<float[]> lum(new float[static_cast<size_t>(w) * h]);
    const double integral = tbb::parallel_reduce(
        tbb::blocked_range<int>(0, h, std::max(1, 16384 / w)), 0.0,
        [&](const tbb::blocked_range<int>& rows, double acc) {
            for (int y = rows.begin(); y != rows.end(); ++y) {
                const size_t base = static_cast<size_t>(y) * w;
                double row = 0.0;
                for (int x = 0; x < w; ++x) {
                    const float* c = &m_rgb[3 * (base + x)];
                    lum[base + x] = luminance({c[0], c[1], c[2]});
                    row += lum[base + x];
                }
                acc += row * m_grid.texel_solid_angle_exact(y);
            }
            return acc;
        },
        std::plus<double>());
    m_fluence = static_cast<float>(integral);
    if (!(integral > 0.0)) return;  // all black: nothing to sample, no table

    m_full = PiecewiseConstant2D(w, h, [&](int y, std::span<double> row) {
        const double omega = m_grid.texel_solid_angle_exact(y);
        const float* l = &lum[static_cast<size_t>(y) * w];
        for (int x = 0; x < w; ++x) row[x] = l[x] * omega;
    });
    s_tables_built.add();

    // Integral of max(L - mean, 0): decides whether the compensated table is worth having.
    const double mean = integral / (4.0 * 3.14159265358979323846);
    const double excess = tbb::parallel_reduce(
        tbb::blocked_range<int>(0, h, std::max(1, 16384 / w)), 0.0,
        [&](const tbb::blocked_range<int>& rows, double acc) {
            for (int y = rows.begin(); y != rows.end(); ++y) {
                const float* l = &lum[static_cast<size_t>(y) * w];
                double row = 0.0;
                for (int x = 0; x < w; ++x) row += std::max(l[x] - mean, 0.0);
                acc += row * m_grid.texel_solid_angle_exact(y);
            }
            return acc;
        },
        std::plus<double>());
    if (excess > k_min_compensated_share * integral) {
        m_mis = PiecewiseConstant2D(w, h, [&](int y, std::span<double> row) {
            const double omega = m_grid.texel_solid_angle_exact(y);
            const float* l = &lum[static_cast<size_t>(y) * w];
            for (int x = 0; x < w; ++x) row[x] = std::max(l[x] - mean, 0.0) * omega;
        });
        s_tables_built.add();
    }
    s_table_bytes.add(static_cast<int64_t>(memory_bytes()));
}

size_t EnvironmentLight::memory_bytes() const {
    return m_rgb.size() * sizeof(float) + m_full.memory_bytes() + m_mis.memory_bytes();
}

bool EnvironmentLight::prepare(const Vec3f& p, LightPoint& lp) const {
    lp.p = p;
    return m_fluence > 0.0f;
}

bool EnvironmentLight::sample(const LightPoint&, Vec2f u, LightTable table,
                              LightSample& out) const {
    if (!(m_fluence > 0.0f)) return false;
    if (!has_map()) {
        out.wi = sample_uniform_sphere(u);
        out.Li = m_constant;
        out.pdf = pdf_uniform_sphere();
        out.distance = k_infinity;
        return true;
    }
    const PiecewiseConstant2D& dist = table_for(table);
    const PiecewiseConstant2D::Sample s = dist.sample(u);
    out.wi = glm::normalize(m_render_from_light * m_grid.direction(s.cell.x, s.cell.y, s.fraction));
    // Look the texel up again from the render-space direction, exactly as pdf() and eval() do,
    // so that the three agree bit for bit even when rounding lands on a texel boundary.
    const Vec2i t = m_grid.texel(m_light_from_render * out.wi);
    out.pdf = texel_pdf(dist, t);
    if (!(out.pdf > 0.0f)) return false;
    out.Li = texel_rgb(t);
    out.distance = k_infinity;
    return true;
}

float EnvironmentLight::pdf(const LightPoint&, const Vec3f& wi, LightTable table) const {
    if (!(m_fluence > 0.0f)) return 0.0f;
    if (!has_map()) return pdf_uniform_sphere();
    return texel_pdf(table_for(table), m_grid.texel(m_light_from_render * wi));
}

bool EnvironmentLight::eval(const LightPoint&, const Vec3f& wi, LightTable table,
                            LightHit& out) const {
    out.distance = k_infinity;
    if (!(m_fluence > 0.0f)) {
        out.Le = Color3f(0.0f);
        out.pdf = 0.0f;
        return false;
    }
    if (!has_map()) {
        out.Le = m_constant;
        out.pdf = pdf_uniform_sphere();
        return true;
    }
    const Vec2i t = m_grid.texel(m_light_from_render * wi);
    out.Le = texel_rgb(t);
    out.pdf = texel_pdf(table_for(table), t);
    return true;
}

float EnvironmentLight::importance(const Vec3f&) const { return m_fluence; }

bool EnvironmentLight::can_reach(const Bounds3f&) const { return m_fluence > 0.0f; }

Color3f EnvironmentLight::radiance(const Vec3f& direction_render) const {
    if (!has_map()) return m_constant;
    return texel_rgb(m_grid.texel(m_light_from_render * direction_render));
}

}  // namespace tress
