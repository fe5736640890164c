#include "reyes/shade.h"

#include "reyes/attributes.h"
#include "reyes/scene.h"
#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

namespace tress {

namespace {

const stats::Counter s_shaded_grids("shading/grids shaded");
const stats::Counter s_shaded_vertices("shading/vertices shaded");
const stats::Counter s_shade_time("time/shading", stats::Kind::time_ns);

void xyz(std::vector<std::string>& c, const std::string& n) {
    c = {n + ".X", n + ".Y", n + ".Z"};
}

}  // namespace

bool make_aov_spec(const std::string& name, AovSpec& out) {
    out.name = name;
    if (name == "P") xyz(out.channels, "P");
    else if (name == "N") xyz(out.channels, "N");
    else if (name == "tangent") xyz(out.channels, "tangent");
    else if (name == "u") out.channels = {"u"};
    else if (name == "v") out.channels = {"v"};
    else if (name == "depth") out.channels = {"Z"};
    else if (name == "gridid") out.channels = {"gridid.R", "gridid.G", "gridid.B"};
    else if (name == "Cs") out.channels = {"Cs.R", "Cs.G", "Cs.B"};
    else return false;
    return true;
}

size_t ShadedGrid::memory_bytes() const {
    return raster.capacity() * sizeof(Vec3f) + (Ci.capacity() + Oi.capacity()) * sizeof(Color3f) +
           aov.capacity() * sizeof(float) + sizeof(*this);
}

void shade_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out) {
    const stats::ScopedTimer timer(s_shade_time);
    const Camera& camera = *ctx.scene->camera;
    const int n = grid.vertex_count();
    out.nu = grid.nu;
    out.nv = grid.nv;
    out.grid_id = grid.grid_id;
    out.raster.resize(n);
    out.Ci.resize(n);
    out.Oi.resize(n);
    out.aov_stride = ctx.aov_floats;
    out.aov.assign(size_t(n) * ctx.aov_floats, 0.0f);
    out.raster_bound = Bounds2f();
    out.zmin = k_infinity;
    out.opaque = true;
    for (int k = 0; k < n; ++k) {
        out.raster[k] = camera.raster_from_camera(grid.P[k]);
        out.raster_bound.extend(Vec2f(out.raster[k]));
        out.zmin = std::min(out.zmin, out.raster[k].z);
        out.Oi[k] = glm::clamp(grid.Os[k], Color3f(0.0f), Color3f(1.0f));
        if (out.Oi[k] != Color3f(1.0f)) out.opaque = false;
    }

    const Material& material = *grid.attributes->material;
    switch (material.kind) {
        case SurfaceKind::emitter:
            for (int k = 0; k < n; ++k) out.Ci[k] = material.emission;
            break;
        default:
            // Constant shading; lit materials are shaded by the integrator once it is connected.
            for (int k = 0; k < n; ++k) out.Ci[k] = grid.Cs[k];
            break;
    }

    // Geometric AOVs.
    int offset = 0;
    const Color3f grid_colour(float(mix64(grid.grid_id) & 0xff) / 255.0f,
                              float((mix64(grid.grid_id) >> 8) & 0xff) / 255.0f,
                              float((mix64(grid.grid_id) >> 16) & 0xff) / 255.0f);
    for (const AovSpec& aov : ctx.aovs) {
        const int comps = static_cast<int>(aov.channels.size());
        for (int k = 0; k < n; ++k) {
            float* dst = &out.aov[size_t(k) * out.aov_stride + offset];
            auto put3 = [&](const Vec3f& v) { dst[0] = v.x, dst[1] = v.y, dst[2] = v.z; };
            if (aov.name == "P") put3(grid.P[k]);
            else if (aov.name == "N") put3(grid.N[k]);
            else if (aov.name == "tangent") put3(grid.T.empty() ? Vec3f(0.0f) : grid.T[k]);
            else if (aov.name == "u") dst[0] = grid.u[k];
            else if (aov.name == "v") dst[0] = grid.v[k];
            else if (aov.name == "depth") dst[0] = grid.P[k].z;
            else if (aov.name == "gridid") put3(grid_colour);
            else if (aov.name == "Cs") put3(grid.Cs[k]);
        }
        offset += comps;
    }
    s_shaded_grids.add();
    s_shaded_vertices.add(n);
}

}  // namespace tress
