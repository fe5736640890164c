#include "reyes/shade.h"

#include "reyes/attributes.h"
#include "reyes/scene.h"
#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

namespace tress {

namespace {

const stats::Counter s_shaded_grids("shading/grids shaded");
const stats::Counter s_shaded_vertices("shading/vertices shaded");
const stats::Counter s_unlit("shading/lit grids without lights (black)");
const stats::Counter s_shade_time("time/shading", stats::Kind::time_ns);

std::vector<std::string> rgb(const std::string& n) { return {n + ".R", n + ".G", n + ".B"}; }
std::vector<std::string> xyz(const std::string& n) { return {n + ".X", n + ".Y", n + ".Z"}; }

const char* const k_lobe_aovs[k_hair_lobe_count] = {"lobe_R", "lobe_TT", "lobe_TRT", "lobe_G"};

/// Per-vertex hair parameters when the grid carries hair primitive variables (e.g. a uniform
/// phiG per strand); empty when every vertex uses the material's.
std::vector<HairParams> vertex_hair_params(const Grid& grid, const Material& m) {
    std::vector<const GridPrimvar*> overrides;
    for (const GridPrimvar& pv : grid.primvars)
        if (is_hair_param(pv.name)) overrides.push_back(&pv);
    if (overrides.empty()) return {};
    std::vector<HairParams> out(grid.vertex_count());
    for (int k = 0; k < grid.vertex_count(); ++k) {
        HairArtistParams a = m.hair;
        for (const GridPrimvar* pv : overrides)
            set_hair_param(a, pv->name, std::span<const float>(&pv->values[size_t(k) * pv->components],
                                                               size_t(pv->components)));
        out[k] = resolve(a);
    }
    return out;
}

}  // namespace

bool make_aov_spec(const std::string& name, const LightList& lights, AovSpec& out) {
    out.name = name;
    if (name == "P") out.channels = xyz("P");
    else if (name == "N") out.channels = xyz("N");
    else if (name == "tangent") out.channels = xyz("tangent");
    else if (name == "u") out.channels = {"u"};
    else if (name == "v") out.channels = {"v"};
    else if (name == "depth") out.channels = {"Z"};
    else if (name == "gridid" || name == "Cs" || name == "diffuse" || name == "unshadowed")
        out.channels = rgb(name);
    else if (name == "samples") out.channels = {"samples.light", "samples.bsdf", "samples.rays"};
    else {
        for (const char* lobe : k_lobe_aovs)
            if (name == lobe) {
                out.channels = rgb(name);
                return true;
            }
        for (int i = 0; i < lights.size(); ++i)
            if (name == "light_" + lights.light(i).name()) {
                out.channels = rgb(name);
                return true;
            }
        return false;
    }
    return true;
}

void ShadeContext::layout_aovs(const LightList& lights) {
    lighting = AovLayout{};
    lighting.stride = aov_floats;
    lighting.per_light.assign(lights.size(), -1);
    int offset = 0;
    for (const AovSpec& a : aovs) {
        for (int k = 0; k < k_hair_lobe_count; ++k)
            if (a.name == k_lobe_aovs[k]) lighting.lobe[k] = offset;
        if (a.name == "diffuse") lighting.diffuse = offset;
        if (a.name == "unshadowed") lighting.unshadowed = offset;
        if (a.name == "samples") lighting.samples = offset;
        for (int i = 0; i < lights.size(); ++i)
            if (a.name == "light_" + lights.light(i).name()) lighting.per_light[i] = offset;
        offset += static_cast<int>(a.channels.size());
    }
}

size_t ShadedGrid::memory_bytes() const {
    return raster.capacity() * sizeof(Vec3f) + (Ci.capacity() + Oi.capacity()) * sizeof(Color3f) +
           aov.capacity() * sizeof(float) + band_bounds.capacity() * sizeof(Bounds2f) +
           sizeof(*this);
}

void compute_band_bounds(ShadedGrid& g) {
    // `x < min` style updates ignore NaN: a micropolygon with a NaN vertex is never sampled, and
    // it must not hide its finite neighbours.
    const int rows = std::max(g.nv - 1, 0);
    g.band_bounds.assign(size_t(rows + ShadedGrid::k_band_rows - 1) / ShadedGrid::k_band_rows,
                         Bounds2f());
    for (size_t b = 0; b < g.band_bounds.size(); ++b) {
        Bounds2f& bb = g.band_bounds[b];
        const int j0 = static_cast<int>(b) * ShadedGrid::k_band_rows;
        const int j1 = std::min(j0 + ShadedGrid::k_band_rows, g.nv - 1);
        for (int k = j0 * g.nu; k < (j1 + 1) * g.nu; ++k) {
            const Vec3f& r = g.raster[k];
            if (r.x < bb.min.x) bb.min.x = r.x;
            if (r.x > bb.max.x) bb.max.x = r.x;
            if (r.y < bb.min.y) bb.min.y = r.y;
            if (r.y > bb.max.y) bb.max.y = r.y;
        }
    }
}

void shade_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out) {
    const stats::ScopedTimer timer(s_shade_time);
    const Scene& scene = *ctx.scene;
    const Camera& camera = *scene.camera;
    const int n = grid.vertex_count();
    out.nu = grid.nu;
    out.nv = grid.nv;
    out.grid_id = grid.grid_id;
    out.raster.resize(n);
    out.Ci.resize(n);
    out.aov_stride = ctx.aov_floats;
    out.aov.assign(size_t(n) * ctx.aov_floats, 0.0f);
    out.raster_bound = Bounds2f();
    out.zmin = k_infinity;
    // An opaque grid keeps no opacities (the hider reads none): a third of its memory.
    auto opacity = [&](int k) { return glm::clamp(grid.Os[k], Color3f(0.0f), Color3f(1.0f)); };
    out.opaque = true;
    for (int k = 0; k < n && out.opaque; ++k) out.opaque = opacity(k) == Color3f(1.0f);
    out.Oi.clear();
    if (!out.opaque) {
        out.Oi.resize(n);
        for (int k = 0; k < n; ++k) out.Oi[k] = opacity(k);
    }
    for (int k = 0; k < n; ++k) {
        out.raster[k] = camera.raster_from_camera(grid.P[k]);
        out.raster_bound.extend(Vec2f(out.raster[k]));
        out.zmin = std::min(out.zmin, out.raster[k].z);
    }
    compute_band_bounds(out);

    const Material& material = *grid.attributes->material;
    switch (material.kind) {
        case SurfaceKind::constant:
            for (int k = 0; k < n; ++k) out.Ci[k] = grid.Cs[k];
            break;
        case SurfaceKind::emitter:
            for (int k = 0; k < n; ++k) out.Ci[k] = material.emission;
            break;
        case SurfaceKind::matte:
        case SurfaceKind::diffuse:
        case SurfaceKind::hair: {
            if (!ctx.integrator) {
                s_unlit.add();
                std::fill(out.Ci.begin(), out.Ci.end(), Color3f(0.0f));
                break;
            }
            const bool hair = material.kind == SurfaceKind::hair && grid.kind == GridKind::hair;
            LitMaterial lit;
            if (hair) {
                lit.kind = LitMaterial::Kind::hair;
                lit.hair = resolve(material.hair);
            } else {
                lit.kind = LitMaterial::Kind::lambert;
                lit.albedo = material.diffuse_color;
            }
            // A ribbon one micropolygon across is shaded once per row, at its centre line: both
            // edges of a thin strand see the same light, and this halves the rays.
            const bool centre_line = hair && grid.nu == 2;
            const int m = centre_line ? grid.nv : n;
            std::vector<Vec3f> P(m), wo(m);
            std::vector<Color3f> Cs(m);
            std::vector<uint64_t> ids(m);
            std::vector<int> row_of(n);
            for (int k = 0; k < m; ++k) {
                if (centre_line) {
                    const int a = grid.index(0, k), c = grid.index(1, k);
                    P[k] = 0.5f * (grid.P[a] + grid.P[c]);
                    Cs[k] = 0.5f * (grid.Cs[a] + grid.Cs[c]);
                    ids[k] = grid.id[a];
                    row_of[a] = row_of[c] = k;
                } else {
                    P[k] = grid.P[k];
                    Cs[k] = grid.Cs[k];
                    ids[k] = grid.id[k];
                    row_of[k] = k;
                }
                wo[k] = camera.view_vector(P[k]);
            }
            std::vector<Vec3f> T, N;
            std::vector<float> width;
            if (centre_line) {
                T.resize(m), N.resize(m), width.resize(m);
                for (int k = 0; k < m; ++k) {
                    const int a = grid.index(0, k);
                    T[k] = grid.T[a], N[k] = grid.N[a], width[k] = grid.width[a];
                }
            }
            std::vector<HairParams> per_vertex = hair ? vertex_hair_params(grid, material)
                                                      : std::vector<HairParams>{};
            if (centre_line && !per_vertex.empty())
                for (int k = 0; k < m; ++k) per_vertex[k] = per_vertex[grid.index(0, k)];
            std::vector<int> lights;
            scene.lights.reachable(grid.bound(), lights);
            const std::vector<int>& on = grid.attributes->lights;
            lights.erase(std::remove_if(lights.begin(), lights.end(),
                                        [&](int i) { return std::find(on.begin(), on.end(), i) == on.end(); }),
                         lights.end());
            ShadingBatch b;
            b.count = m;
            b.P = P.data();
            b.N = centre_line ? N.data() : grid.N.data();
            b.T = hair ? (centre_line ? T.data() : grid.T.data()) : nullptr;
            b.width = hair ? (centre_line ? width.data() : grid.width.data()) : nullptr;
            b.wo = wo.data();
            // Matte multiplies Kd by the colour; PxrDiffuse's diffuseColor stands alone; hair
            // takes Cs as a tint of the light that passed through the fibre (TT, TRT).
            b.tint = material.kind == SurfaceKind::diffuse ? nullptr : Cs.data();
            b.id = ids.data();
            b.hair = per_vertex.empty() ? nullptr : per_vertex.data();
            if (hair && grid.has_occluder_key) b.skip_key = grid.occluder_key;
            b.lights = lights;
            b.light_samples = grid.attributes->light_samples;
            b.bsdf_samples = grid.attributes->bsdf_samples;
            std::vector<Color3f> Ci(m);
            std::vector<float> aov(size_t(m) * ctx.aov_floats, 0.0f);
            ctx.integrator->shade(lit, b, ctx.lighting, Ci.data(), ctx.aov_floats ? aov.data() : nullptr);
            for (int k = 0; k < n; ++k) {
                out.Ci[k] = Ci[row_of[k]];
                if (ctx.aov_floats > 0)
                    std::copy_n(aov.begin() + size_t(row_of[k]) * ctx.aov_floats, ctx.aov_floats,
                                out.aov.begin() + size_t(k) * ctx.aov_floats);
            }
            break;
        }
    }

    // Geometric AOVs.
    int offset = 0;
    const uint64_t h = mix64(grid.grid_id);
    const Color3f grid_colour(float(h & 0xff) / 255.0f, float((h >> 8) & 0xff) / 255.0f,
                              float((h >> 16) & 0xff) / 255.0f);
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
