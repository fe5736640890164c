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
    std::vector<Color3f> Ci, Oi; ///< colour (not premultiplied) and opacity per vertex
    std::vector<float> aov;      ///< aov_stride floats per vertex
    int aov_stride = 0;
    bool opaque = true;          ///< every Oi is (1, 1, 1)
    Bounds2f raster_bound;
    float zmin = 0.0f;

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

/// Shades every vertex of `grid` and fills `out`.
void shade_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out);

}  // namespace tress
