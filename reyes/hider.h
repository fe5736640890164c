// The stochastic hider of one bucket (Cook et al. 1987): jittered sample positions inside every
// pixel of the bucket's sample region (the bucket grown by the filter radius), micropolygons tested
// against the samples they may cover, a nearest opaque hit per sample, and semi-transparent
// fragments kept and composited front to back (with ties in depth broken by the leaf's stable id,
// so the result never depends on threads). Also the bucket's occlusion test: a grid whose bound
// lies behind the opaque samples under it need neither be shaded nor sampled. Thin hair
// micropolygons have bounds far larger than their area, so each pixel of a bound is first tested
// against the two triangles' edge functions (with a rounding margin) and only the strata of
// samples that the clipped bound overlaps are visited; the samples tested are unchanged. A
// micropolygon is skipped for a pixel whose samples all hold opaque hits nearer than its nearest
// vertex (and a sample is not tested when its own hit is): a decision made per pixel from that
// pixel's samples only, so it is the same in every bucket that holds the pixel. The farthest
// opaque depth is kept per pixel and per row of pixels (rows let both tests skip at once), and a
// pixel's candidate samples are screened against the bound and their depths without branches
// (a bit mask, four samples at a time) before the triangle tests, which also take four samples
// at a time; none of this changes which samples are tested or any value computed.
// Shading is deferred (issue #5): a sample's opaque hit and each transparent fragment keep the
// grid, the micropolygon triangle's vertex indices and barycentrics, not colours (opacity, which
// needs no lighting, is interpolated at once; so is the colour of an opaque hit on a grid that
// needs no lighting). resolve() collects the lighting chunks of the grids its visible hits and
// fragments need, has them lit (a callback the bucket driver provides), then interpolates Ci and
// the AOVs exactly as sampling did before, fills the background and composites. The grids a
// hider has sampled must stay alive until resolve() returns.
// Thread-safety: one BucketHider per bucket task.
#pragma once

#include "reyes/shade.h"
#include "reyes/util/bounds.h"

#include <functional>
#include <span>
#include <utility>
#include <vector>

namespace tress {

class Camera;

struct HiderSettings {
    int samples_x = 2, samples_y = 2;  ///< PixelSamples
    uint64_t seed = 0;
    int aov_floats = 0;
    float near_clip = 0.0f, far_clip = 1e30f;
    /// Radiance for a sample that hits nothing (the camera-visible environment), or empty.
    std::function<Color3f(Vec2f raster)> background;
};

class BucketHider {
public:
    /// Samples the pixels [x0, x1) x [y0, y1).
    BucketHider(const HiderSettings& settings, int x0, int y0, int x1, int y1);
    /// Starts over on the pixels [x0, x1) x [y0, y1), as a new hider with the same settings
    /// would (keeping the arrays' storage).
    void reset(int x0, int y0, int x1, int y1);

    /// Tests every micropolygon of the grid against the samples; `order` (the leaf's stable id)
    /// breaks depth ties between transparent fragments.
    void sample(const ShadedGrid& grid, uint64_t order);
    /// True when every sample under `raster` already has an opaque hit nearer than zmin.
    bool occluded(const Bounds2f& raster, float zmin) const;
    /// Lights the given chunks of deferred grids (light_chunks() or a wrapper of it).
    using ChunkLighter = std::function<void(std::span<const GridChunks> grids)>;
    /// Lights the chunks the visible hits need, of every grid at once (through `lighter`;
    /// empty: light_chunks()), then colours every sample and composites the transparent
    /// fragments over the opaque hit or background.
    void resolve(const ChunkLighter& lighter = {});

    int x0() const { return m_x0; }
    int y0() const { return m_y0; }
    int x1() const { return m_x1; }
    int y1() const { return m_y1; }
    int samples_per_pixel() const { return m_spp; }
    /// Floats per resolved sample: R G B A then the AOVs.
    int channels() const { return m_channels; }
    Vec2f sample_position(int px, int py, int s) const { return m_pos[sample_index(px, py, s)]; }
    /// The positions of pixel (px, py)'s samples, samples_per_pixel() of them in order.
    const Vec2f* sample_positions(int px, int py) const { return &m_pos[sample_index(px, py, 0)]; }
    /// The resolved value of a sample (valid after resolve()).
    const float* sample_value(int px, int py, int s) const {
        return &m_value[size_t(sample_index(px, py, s)) * m_channels];
    }

private:
    int sample_index(int px, int py, int s) const {
        return ((py - m_y0) * (m_x1 - m_x0) + (px - m_x0)) * m_spp + s;
    }
    /// Recomputes the farthest opaque depth over the samples of pixel (px, py), and over its row.
    void update_pixel_depth(int px, int py);
    /// Depth-tests the point with barycentrics (l0, l1, l2) of the grid's vertices v against
    /// sample si and stores it (opaque hit or transparent fragment); true when an opaque hit was
    /// stored.
    bool write_hit(const ShadedGrid& g, uint64_t order, int si, const int v[3], float l0, float l1,
                   float l2);
    /// A point on a micropolygon triangle: its grid (null once the value is final: grids
    /// without deferred lighting are coloured when hit), vertices and barycentrics.
    struct Hit {
        const ShadedGrid* grid;
        int v[3];
        float l[3];
    };
    /// Writes sample si's value (Ci, alpha 1, the AOVs) interpolated on the grid's triangle.
    void store_value(int si, const ShadedGrid& g, const int v[3], const float l[3]);
    /// Samples tested at once by sample() (SSE lanes).
    static constexpr int k_lanes = 4;
    /// Lights what the visible hits need (resolve's first step).
    void light_visible(const ChunkLighter& lighter);

    HiderSettings m_settings;
    int m_x0 = 0, m_y0 = 0, m_x1 = 0, m_y1 = 0;
    int m_sx, m_sy, m_spp, m_channels;  // m_sx x m_sy strata per pixel
    int m_samples = 0;                 // samples in the region; m_pos and m_z have k_lanes more
    std::vector<Vec2f> m_pos;
    std::vector<float> m_z;            // nearest opaque depth per sample
    std::vector<Hit> m_hit;            // opaque hit per sample (valid where m_z is finite)
    std::vector<float> m_value;        // colours of hits coloured when written, then every value
    std::vector<float> m_pixel_max_z;  // farthest opaque depth over a pixel's samples, kept exact
    std::vector<float> m_row_max_z;    // farthest of m_pixel_max_z over each row of pixels
    struct Fragment {
        int sample;
        float z;
        uint64_t order;
        uint32_t index;  // into m_fragment_hits
    };
    struct FragmentHit {
        Hit hit;
        Color3f Oi;
    };
    bool m_any_deferred = false;  // some sampled grid's lighting is deferred
    std::vector<Fragment> m_fragments;
    // light_visible()'s (grid, chunk) pairs, their chunks grid by grid and the grids' spans of
    // them, kept for their capacity.
    std::vector<std::pair<const ShadedGrid*, int>> m_need;
    std::vector<int> m_chunks;
    std::vector<GridChunks> m_requests;
    std::vector<FragmentHit> m_fragment_hits;
};

}  // namespace tress
