// The environment light (PxrDomeLight, LightSource "envlight"): radiance from a lat-long HDR map
// at infinity, or a constant colour. Importance sampling picks a texel with probability
// proportional to luminance x texel solid angle (lights/env_table.h), then a direction uniformly
// in solid angle inside the texel, so the density is piecewise constant per unit solid angle and
// exactly proportional to the nearest-texel luminance that radiance() returns:
// pdf = P(texel) / solid_angle(texel). A second table implements MIS compensation (Karlik, Sik,
// Vevoda, Skrivan, Krivanek 2019, "MIS Compensation: Optimizing Sampling Techniques in Multiple
// Importance Sampling", eq. 12 with the mean as offset): weights max(L - mean, 0); when the map
// is nearly constant (the excess over the mean is under 1% of the integral) it falls back to the
// full table. sample() reports the texel pdf() and eval() find from the returned direction: it
// looks the texel up again unless the sample lies farther inside its texel than the rounding of
// the direction can move it (see k_direction_error in environment.cpp). A sample prefetches the
// CDF line and the radiance of its block together (one DRAM wait instead of two in series);
// sample_n() draws a shading point's samples with all their fetches in flight at once, and
// lookup_n() answers the mis pilot's eval(full) and pdf(compensated) of many directions the same way.
// Axis convention: lights/latlong.h. Thread-safety: immutable after construction.
#pragma once

#include "lights/latlong.h"
#include "lights/light.h"
#include "lights/env_table.h"

#include <span>
#include <string>
#include <vector>

namespace tress {

class EnvironmentLight final : public Light {
public:
    /// A map, whose texels are multiplied by `constant` (intensity x 2^exposure x colour) and
    /// sanitised (see rejected_texels()), or, when `map` is empty, the constant radiance
    /// `constant`. `light_from_render` must be a rotation
    /// (or a reflection) with orthonormal columns to float precision: directions only.
    EnvironmentLight(const Mat3f& light_from_render, RgbImage map, const Color3f& constant,
                     bool camera_visible);

    LightKind kind() const override { return LightKind::environment; }
    bool prepare(const Vec3f& p, LightPoint& lp) const override;
    bool sample(const LightPoint& lp, Vec2f u, LightTable table, LightSample& out) const override;
    /// Draws u.size() samples (out.size() must be the same): out[i] is, bit for bit, what
    /// sample(lp, u[i], table, out[i]) writes when it returns true, and LightSample{} (pdf 0)
    /// where it returns false. The memory fetches of up to k_batch samples are in flight at
    /// once, so this is the cheaper way to draw a shading point's n_L samples from a large map.
    /// Returns the number of samples with pdf > 0.
    int sample_n(const LightPoint& lp, std::span<const Vec2f> u, LightTable table,
                 std::span<LightSample> out) const override;
    /// Samples whose fetches sample_n() overlaps.
    static constexpr int k_batch = 16;
    float pdf(const LightPoint& lp, const Vec3f& wi, LightTable table) const override;
    bool eval(const LightPoint& lp, const Vec3f& wi, LightTable table,
              LightHit& out) const override;
    /// What the mis pilot asks of a direction (shading/mis.h): the radiance and full-table pdf
    /// of eval(lp, wi, LightTable::full) and pdf(lp, wi, LightTable::mis_compensated).
    struct Lookup {
        Color3f Le{0.0f};
        float pdf_full = 0.0f;
        float pdf_compensated = 0.0f;
    };
    /// lookup_n: out[i] is, bit for bit, what eval(lp, wi[i], full) and pdf(lp, wi[i],
    /// mis_compensated) report (out.size() == wi.size()); the memory fetches of up to k_batch
    /// directions are in flight at once (the pilot's single calls each wait for DRAM).
    void lookup_n(std::span<const Vec3f> wi, std::span<Lookup> out) const;
    /// The fluence: integral of luminance over the sphere (W m^-2 scale, not a power).
    float power() const override { return m_fluence; }
    float importance(const Vec3f& p) const override;
    bool can_reach(const Bounds3f& b) const override;

    /// Radiance seen along a render-space direction (camera rays that miss everything).
    /// Nearest texel, the same texel the sampling table uses.
    Color3f radiance(const Vec3f& direction_render) const;
    /// Whether camera rays see the environment ("int camera" 1, the default).
    bool camera_visible() const { return m_camera_visible; }

    /// True when a map (not a constant colour) is used.
    bool has_map() const { return m_grid.width() > 0; }
    /// True when LightTable::mis_compensated uses its own table (false: the map is nearly
    /// constant, or constant, and the full table is used for both).
    bool has_compensated_table() const { return m_tables.compensated.valid(); }
    int map_width() const { return m_grid.width(); }
    int map_height() const { return m_grid.height(); }
    /// Texels of the map that had a NaN, infinite or negative channel (after scaling), set to 0.
    int64_t rejected_texels() const { return m_rejected; }
    /// Bytes held by the texels and tables.
    size_t memory_bytes() const;

private:
    const EnvTable& table_for(LightTable table) const {
        return table == LightTable::mis_compensated && m_tables.compensated.valid()
                   ? m_tables.compensated
                   : m_tables.full;
    }
    // The texel's three floats in the map.
    const float* texel_data(Vec2i t) const {
        return &m_rgb[3 * (static_cast<size_t>(t.y) * m_grid.width() + t.x)];
    }
    Color3f texel_rgb(Vec2i t) const {
        const float* c = texel_data(t);
        return {c[0], c[1], c[2]};
    }
    // Prefetches the block's CDF line and the radiance of its texels (for one sample: the
    // radiance is then in flight with the CDF line instead of after it).
    void prefetch(const EnvTable& dist, const EnvTable::Locus& l) const;
    // The direction, pdf and radiance of a table sample; false where the pdf is 0.
    bool finish_sample(const EnvTable& dist, const EnvTable::Sample& s, LightSample& out) const;
    // The fractions inside a texel of row y beyond which the direction built from them is
    // certain to be found in that texel again: fraction.y in (y_lo, y_hi), fraction.x in
    // (x, 1 - x). Empty (y_lo >= y_hi or x >= 0.5) where rounding may cross the texel.
    struct SafeInterior {
        float y_lo = 1.0f, y_hi = 0.0f, x = 1.0f;
    };
    static std::vector<SafeInterior> safe_interiors(int width, int height);

    Mat3f m_light_from_render;
    Mat3f m_render_from_light;
    LatLongGrid m_grid;
    RgbImage::Texels m_rgb;
    Color3f m_constant{0.0f};
    EnvTables m_tables;
    std::vector<SafeInterior> m_safe;  // per row
    float m_fluence = 0.0f;
    int64_t m_rejected = 0;
    bool m_camera_visible = true;
};

}  // namespace tress
