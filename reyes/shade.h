// The pipeline's shading step: one call per diced grid turns its vertices into colours, opacities
// and AOV values, then keeps only what the hider needs (raster positions and those values), so the
// grid's geometry can be freed. Surface "constant" and the geometric debug AOVs are computed here;
// lit materials are handed to the shading/ integrator as one batch per grid.
// Thread-safety: shade_grid() may run concurrently on different grids.
#pragma once

#include "reyes/grid.h"
#include "reyes/util/math.h"
#include "shading/integrator.h"

#include <string>
#include <vector>

namespace tress {

struct Scene;

/// An AOV the render writes: its name (as --aov takes it), channel names in the image and how many
/// floats per vertex it carries.
struct AovSpec {
    std::string name;
    std::vector<std::string> channels;
};

/// The AOVs the pipeline can compute, by --aov name: geometric (P, N, tangent, u, v, depth,
/// gridid, Cs) and lighting (lobe_R, lobe_TT, lobe_TRT, lobe_G, diffuse, unshadowed, samples,
/// light_<handle>). Returns false for an unknown name.
bool make_aov_spec(const std::string& name, const LightList& lights, AovSpec& out);

/// What the hider needs of a shaded grid.
struct ShadedGrid {
    int nu = 0, nv = 0;
    uint64_t grid_id = 0;
    std::vector<Vec3f> raster;   ///< raster x, y and camera depth z per vertex
    std::vector<Color3f> Ci;     ///< colour (not premultiplied) per vertex
    std::vector<Color3f> Oi;     ///< opacity per vertex; empty when the grid is opaque
    std::vector<float> aov;      ///< aov_stride floats per vertex
    int aov_stride = 0;
    bool opaque = true;  ///< every vertex opacity is (1, 1, 1), and Oi is empty
    Bounds2f raster_bound;
    float zmin = 0.0f;
    /// Raster x-y bound of the vertices of each band of k_band_rows micropolygon rows (rows
    /// [b * k_band_rows, (b + 1) * k_band_rows] of vertices, clamped), ignoring NaN coordinates:
    /// it contains the bound of every micropolygon of the band whose vertices are finite, so the
    /// hider skips a band outside its bucket without looking at its micropolygons.
    std::vector<Bounds2f> band_bounds;
    static constexpr int k_band_rows = 8;

    size_t memory_bytes() const;
};

struct ShadeContext {
    const Scene* scene = nullptr;
    const Integrator* integrator = nullptr;  ///< lights the lit materials; null: no lights
    std::vector<AovSpec> aovs;  ///< in channel order
    int aov_floats = 0;         ///< total floats per vertex over all AOVs
    AovLayout lighting;         ///< where the integrator writes its AOVs

    /// Fills aovs' offsets into `lighting` (call after aovs is final).
    void layout_aovs(const LightList& lights);
};

/// Fills g.band_bounds from g.raster, g.nu and g.nv (shade_grid calls it).
void compute_band_bounds(ShadedGrid& g);

/// Shades every vertex of `grid` and fills `out`.
void shade_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out);

}  // namespace tress
