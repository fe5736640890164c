#include "reyes/shade.h"

#include "reyes/attributes.h"
#include "reyes/chunk_claims.h"
#include "reyes/scene.h"
#include "reyes/util/hash.h"
#include "reyes/util/stats.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <mutex>
#include <optional>

namespace tress {

namespace {

const stats::Counter s_shaded_grids("shading/grids shaded");
const stats::Counter s_shaded_vertices("shading/vertices shaded");
const stats::Counter s_unlit("shading/lit grids without lights (black)");
const stats::Counter s_shade_time("time/shading", stats::Kind::time_ns);
const stats::Counter s_chunks_lit("shading/lighting chunks lit");
const stats::Counter s_lighting_calls("shading/lighting calls (one ray stream each)");
const stats::Counter s_chunks_skipped("shading/lighting chunks never lit (hidden)");
const stats::Counter s_deferred_grids("shading/lit grids deferred");
const stats::Counter s_pilot_skipped("shading/lit grids never lit (no pilot run)");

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

struct DeferredLighting {
    const ShadeContext* ctx = nullptr;
    LitMaterial material;
    /// The batch the integrator reads, one entry per shading point: a vertex, or a row of a
    /// ribbon's centre line. T and width for hair only, N for lambert only.
    std::vector<Vec3f> P, N, T, wo;
    std::vector<float> width;
    std::vector<Color3f> tint;
    std::vector<uint64_t> ids;
    std::vector<HairParams> hair;  ///< per point, or empty: the material's
    std::vector<int> lights;
    std::optional<uint64_t> skip_key;
    int light_samples = 16, bsdf_samples = 16;
    bool centre_line = false;  ///< one shading point per row, for both of its vertices
    int points_per_row = 0;    ///< nu, or 1 on a centre line
    int rows = 0, chunks = 0, chunk_rows = 1;
    /// The mis splits, chosen once on the whole batch by the first chunk lit.
    std::once_flag pilot_once;
    std::vector<MisAllocation> splits;
    /// Which chunks are lit, being lit by a thread, or failed (reyes/chunk_claims.h).
    std::optional<ChunkClaims> claims;
    std::atomic<int> lit{0};

    ~DeferredLighting() {
        s_chunks_skipped.add(chunks - lit.load());
        if (lit.load() == 0) s_pilot_skipped.add();
    }
    ShadingBatch batch() const {
        ShadingBatch b;
        b.count = static_cast<int>(P.size());
        b.P = P.data();
        b.N = N.empty() ? nullptr : N.data();
        b.T = T.empty() ? nullptr : T.data();
        b.width = width.empty() ? nullptr : width.data();
        b.wo = wo.data();
        b.tint = tint.empty() ? nullptr : tint.data();
        b.id = ids.data();
        b.hair = hair.empty() ? nullptr : hair.data();
        b.skip_key = skip_key;
        b.lights = lights;
        b.light_samples = light_samples;
        b.bsdf_samples = bsdf_samples;
        return b;
    }
    size_t memory_bytes() const {
        return (P.capacity() + N.capacity() + T.capacity() + wo.capacity()) * sizeof(Vec3f) +
               width.capacity() * sizeof(float) + tint.capacity() * sizeof(Color3f) +
               ids.capacity() * sizeof(uint64_t) + hair.capacity() * sizeof(HairParams) +
               size_t(chunks) * sizeof(std::atomic<uint8_t>) + sizeof(*this);
    }
    /// The shading-point ranges of `claimed` chunks (ascending): runs of consecutive chunks as
    /// one range each; returns the number of shading points.
    int ranges_of(std::span<const int> claimed, std::vector<Integrator::Range>& ranges) const;
    /// Lights the whole grid with one Integrator::shade() call (the path before deferral).
    void light_whole(const ShadedGrid& g) const;
    /// Stores the colours and lighting AOVs of shading points [first, first + m) into g, from
    /// entries [from, from + m) of Ci and aov.
    void store(const ShadedGrid& g, int first, int m, const std::vector<Color3f>& Ci,
               const std::vector<float>& aov, int from = 0) const;
};

void DeferredLighting::store(const ShadedGrid& g, int first, int m, const std::vector<Color3f>& Ci,
                             const std::vector<float>& aov, int from) const {
    const int nu = g.nu, stride = ctx->aov_floats;
    auto put_aovs = [&](int vertex, int k) {
        for (const auto& [offset, floats] : ctx->lighting_ranges)
            std::copy_n(aov.begin() + size_t(k) * stride + offset, floats,
                        g.aov.begin() + size_t(vertex) * stride + offset);
    };
    // A centre line's colours are one per row (g.colour_shift 1), which both its vertices read.
    for (int k = 0; k < m; ++k) {
        const int point = first + k;
        g.Ci[size_t(point)] = Ci[size_t(from + k)];
        if (ctx->lighting_ranges.empty()) continue;
        if (centre_line) {
            put_aovs(point * nu, from + k);
            put_aovs(point * nu + 1, from + k);
        } else {
            put_aovs(point, from + k);
        }
    }
}

void DeferredLighting::light_whole(const ShadedGrid& g) const {
    const stats::ScopedTimer timer(s_shade_time);
    const ShadingBatch b = batch();
    const int stride = ctx->aov_floats;
    std::vector<Color3f> Ci(size_t(b.count), Color3f(0.0f));
    std::vector<float> aov(size_t(b.count) * stride, 0.0f);
    ctx->integrator->shade(material, b, ctx->lighting, Ci.data(), stride ? aov.data() : nullptr);
    store(g, 0, b.count, Ci, aov);
}

int DeferredLighting::ranges_of(std::span<const int> claimed,
                                std::vector<Integrator::Range>& ranges) const {
    ranges.clear();
    int m = 0;
    for (int c : claimed) {
        const int begin = c * chunk_rows * points_per_row;
        const int end = std::min((c + 1) * chunk_rows, rows) * points_per_row;
        if (!ranges.empty() && ranges.back().end == begin) ranges.back().end = end;
        else ranges.push_back({begin, end});
        m += end - begin;
    }
    return m;
}

int lighting_chunk_count(const ShadedGrid& g) { return g.deferred ? g.deferred->chunks : 0; }

namespace {

/// One grid's share of a light_chunks() call: the chunks it claimed and those it waits for.
struct GridLighting {
    const ShadedGrid* grid = nullptr;
    std::vector<int> claimed, busy;
    ShadingBatch batch;
    std::vector<Integrator::Range> ranges;
    size_t first = 0;  // its first shading point in the call's Ci and aov
};

/// Lights the claimed chunks of parts (all of one ShadeContext) in one Integrator::shade_jobs()
/// call and stores them into their grids. A vertex's colour does not depend on which others
/// are lit with it (its samples and rays are its own), so it is the one chunk-by-chunk lighting
/// or shade() on the whole grid gives.
void light_claimed(std::span<GridLighting* const> parts) {
    const ShadeContext& ctx = *parts.front()->grid->deferred->ctx;
    const stats::ScopedTimer timer(s_shade_time);
    size_t points = 0;
    for (GridLighting* p : parts) {
        DeferredLighting& d = *p->grid->deferred;
        p->batch = d.batch();
        // The mis splits, chosen once on the whole grid by whichever thread gets there first.
        std::call_once(d.pilot_once,
                       [&] { ctx.integrator->choose_splits(d.material, p->batch, d.splits); });
        p->first = points;
        points += size_t(d.ranges_of(p->claimed, p->ranges));
    }
    // The integrator's AOVs go to a scratch record; only its slots are copied, so the geometric
    // AOVs written at dicing stay.
    const int stride = ctx.aov_floats;
    thread_local std::vector<Color3f> Ci;
    thread_local std::vector<float> aov;
    thread_local std::vector<Integrator::Job> jobs;
    Ci.assign(points, Color3f(0.0f));
    aov.assign(points * size_t(stride), 0.0f);
    jobs.clear();
    for (const GridLighting* p : parts) {
        const DeferredLighting& d = *p->grid->deferred;
        jobs.push_back({&d.material, &p->batch, d.splits, p->ranges, Ci.data() + p->first,
                        stride ? aov.data() + p->first * size_t(stride) : nullptr});
    }
    ctx.integrator->shade_jobs(jobs, ctx.lighting);
    for (const GridLighting* p : parts) {
        int k = static_cast<int>(p->first);
        for (const Integrator::Range& r : p->ranges) {
            p->grid->deferred->store(*p->grid, r.begin, r.end - r.begin, Ci, aov, k);
            k += r.end - r.begin;
        }
    }
    s_lighting_calls.add();
}

}  // namespace

void light_chunks(std::span<const GridChunks> grids) {
    // Claim first, light everything claimed (one integrator call per shading context: a render
    // has one), publish, and only then wait for what other threads hold, so that two threads
    // never wait on each other's claims. An exception fails every chunk claimed here (their
    // waiters throw too) and propagates.
    thread_local std::vector<GridLighting> parts;
    thread_local std::vector<GridLighting*> group;
    size_t used = 0;
    try {
        // Room for every grid first, so that the claiming itself cannot throw half-way.
        if (parts.size() < grids.size()) parts.resize(grids.size());
        for (const GridChunks& gc : grids) {
            if (!gc.grid || !gc.grid->deferred) continue;
            GridLighting& p = parts[used++];
            p.grid = gc.grid;
            p.claimed.clear();
            p.busy.clear();
            gc.grid->deferred->claims->claim(gc.chunks, p.claimed, p.busy);
        }
        for (size_t begin = 0; begin < used;) {
            group.clear();
            const ShadeContext* ctx = nullptr;
            size_t end = begin;
            for (; end < used; ++end) {
                GridLighting& p = parts[end];
                if (p.claimed.empty()) continue;
                if (ctx && p.grid->deferred->ctx != ctx) break;
                ctx = p.grid->deferred->ctx;
                group.push_back(&p);
            }
            if (!group.empty()) light_claimed(group);
            for (GridLighting* p : group) {
                DeferredLighting& d = *p->grid->deferred;
                d.claims->publish(p->claimed, true);
                d.lit.fetch_add(static_cast<int>(p->claimed.size()), std::memory_order_relaxed);
                s_chunks_lit.add(static_cast<int64_t>(p->claimed.size()));
                p->claimed.clear();  // published: not failed by a later exception
            }
            begin = end;
        }
    } catch (...) {
        for (size_t i = 0; i < used; ++i)
            if (!parts[i].claimed.empty())
                parts[i].grid->deferred->claims->publish(parts[i].claimed, false);
        throw;
    }
    for (size_t i = 0; i < used; ++i) parts[i].grid->deferred->claims->wait(parts[i].busy);
}

void light_chunks(const ShadedGrid& g, std::span<const int> chunks) {
    const GridChunks one{&g, chunks};
    light_chunks(std::span<const GridChunks>(&one, 1));
}

void light_all_chunks(const ShadedGrid& g) {
    if (!g.deferred) return;
    std::vector<int> all(size_t(g.deferred->chunks));
    for (int c = 0; c < g.deferred->chunks; ++c) all[size_t(c)] = c;
    light_chunks(g, all);
}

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
    lighting_ranges.clear();
    lighting.stride = aov_floats;
    lighting.per_light.assign(lights.size(), -1);
    int offset = 0;
    for (const AovSpec& a : aovs) {
        for (int k = 0; k < k_hair_lobe_count; ++k)
            if (a.name == k_lobe_aovs[k]) lighting.lobe[k] = offset;
        if (a.name == "diffuse") lighting.diffuse = offset;
        if (a.name == "unshadowed") lighting.unshadowed = offset;
        if (a.name == "samples") lighting.samples = offset;
        // Every light of that name: lights that share a name share their AOV (a light group).
        for (int i = 0; i < lights.size(); ++i)
            if (a.name == "light_" + lights.light(i).name()) lighting.per_light[i] = offset;
        const bool geometric = a.name == "P" || a.name == "N" || a.name == "tangent" ||
                               a.name == "u" || a.name == "v" || a.name == "depth" ||
                               a.name == "gridid" || a.name == "Cs";
        if (!geometric) lighting_ranges.emplace_back(offset, static_cast<int>(a.channels.size()));
        offset += static_cast<int>(a.channels.size());
    }
}

size_t ShadedGrid::memory_bytes() const {
    return raster.capacity() * sizeof(Vec3f) + (Ci.capacity() + Oi.capacity()) * sizeof(Color3f) +
           aov.capacity() * sizeof(float) + band_bounds.capacity() * sizeof(Bounds2f) +
           sizeof(*this) + (deferred ? deferred->memory_bytes() : 0);
}

void compute_band_bounds(ShadedGrid& g) {
    // `x < min` style updates ignore NaN: a micropolygon with a NaN vertex is never sampled, and
    // it must not hide its finite neighbours.
    const int rows = std::max(g.nv - 1, 0);
    g.band_bounds.assign(size_t(rows + ShadedGrid::k_band_rows - 1) / ShadedGrid::k_band_rows,
                         Bounds2f());
    const Vec3f* const raster = g.raster.data();
    for (size_t b = 0; b < g.band_bounds.size(); ++b) {
        // In a local, so that it stays in registers.
        Bounds2f bb;
        const int j0 = static_cast<int>(b) * ShadedGrid::k_band_rows;
        const int j1 = std::min(j0 + ShadedGrid::k_band_rows, g.nv - 1);
        for (int k = j0 * g.nu; k < (j1 + 1) * g.nu; ++k) {
            const Vec3f& r = raster[k];
            if (r.x < bb.min.x) bb.min.x = r.x;
            if (r.x > bb.max.x) bb.max.x = r.x;
            if (r.y < bb.min.y) bb.min.y = r.y;
            if (r.y > bb.max.y) bb.max.y = r.y;
        }
        g.band_bounds[b] = bb;
    }
}

namespace {

/// True when f(k) has the same bits for every k in [0, n) (so that storing f(0) once gives the
/// hider's arithmetic the same operands: -0 and 0, or two NaNs, are not merged).
template <class F>
bool all_equal(int n, F&& f) {
    if (n <= 0) return true;
    const Color3f first = f(0);
    for (int k = 1; k < n; ++k) {
        const Color3f c = f(k);
        if (std::memcmp(&c, &first, sizeof(Color3f)) != 0) return false;
    }
    return true;
}

/// Frees a per-vertex array a grid no longer needs (a recycled grid keeps its capacity
/// otherwise, and memory_bytes() counts capacity).
void release(std::vector<Color3f>& a) {
    if (a.capacity() != 0) std::vector<Color3f>().swap(a);
}

/// Sets `a` to m copies of `value` with a capacity of exactly m (what a fresh grid holds).
void assign_exactly(std::vector<Color3f>& a, size_t m, const Color3f& value) {
    if (a.capacity() == m) a.assign(m, value);
    else std::vector<Color3f>(m, value).swap(a);
}

/// shade_grid() but the eager lighting.
void prepare_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out) {
    const stats::ScopedTimer timer(s_shade_time);
    const Scene& scene = *ctx.scene;
    const Camera& camera = *scene.camera;
    const int n = grid.vertex_count();
    out.nu = grid.nu;
    out.nv = grid.nv;
    out.grid_id = grid.grid_id;
    out.raster.resize(n);
    out.aov_stride = ctx.aov_floats;
    out.aov.assign(size_t(n) * ctx.aov_floats, 0.0f);
    out.deferred.reset();
    out.chunk_rows = 1;
    out.colour_shift = 0;
    // An opaque grid keeps no opacities (the hider reads none): a third of its memory. A vertex
    // is opaque when its clamped opacity is 1, i.e. when every component is >= 1 (NaN is not).
    auto opacity = [&](int k) { return glm::clamp(grid.Os[k], Color3f(0.0f), Color3f(1.0f)); };
    bool opaque = true;
    for (int k = 0; k < n && opaque; ++k) {
        const Color3f& o = grid.Os[k];
        opaque = o.x >= 1.0f && o.y >= 1.0f && o.z >= 1.0f;
    }
    out.opaque = opaque;
    out.Oi_shared = Color3f(1.0f);
    if (out.opaque) {
        out.Oi.clear();
    } else if (const Color3f o = opacity(0); all_equal(n, [&](int k) { return opacity(k); })) {
        out.Oi_shared = o;
        release(out.Oi);
    } else {
        out.Oi.resize(n);
        for (int k = 0; k < n; ++k) out.Oi[k] = opacity(k);
    }
    // Bound and depth in locals: kept in registers, not reloaded after every store to raster.
    Bounds2f bound;
    float zmin = k_infinity;
    Vec3f* const raster = out.raster.data();
    for (int k = 0; k < n; ++k) {
        const Vec3f r = camera.raster_from_camera(grid.P[k]);
        raster[k] = r;
        bound.extend(Vec2f(r));
        zmin = std::min(zmin, r.z);
    }
    out.raster_bound = bound;
    out.zmin = zmin;
    compute_band_bounds(out);

    // Colours that need no lighting are stored once when every vertex's is the same bit for
    // bit (the values are compared, whatever the primitive variable's class).
    const Material& material = *grid.attributes->material;
    out.Ci_shared = Color3f(0.0f);
    auto shared_colour = [&](const Color3f& c) {
        out.Ci_shared = c;
        release(out.Ci);
    };
    switch (material.kind) {
        case SurfaceKind::constant:
            if (n > 0 && all_equal(n, [&](int k) { return grid.Cs[k]; })) {
                shared_colour(grid.Cs[0]);
            } else {
                assign_exactly(out.Ci, size_t(n), Color3f(0.0f));
                for (int k = 0; k < n; ++k) out.Ci[k] = grid.Cs[k];
            }
            break;
        case SurfaceKind::emitter:
            shared_colour(material.emission);
            break;
        case SurfaceKind::matte:
        case SurfaceKind::diffuse:
        case SurfaceKind::hair: {
            if (!ctx.integrator) {
                s_unlit.add();
                shared_colour(Color3f(0.0f));
                break;
            }
            const bool hair = material.kind == SurfaceKind::hair && grid.kind == GridKind::hair;
            auto d = std::make_shared<DeferredLighting>();
            d->ctx = &ctx;
            if (hair) {
                d->material.kind = LitMaterial::Kind::hair;
                d->material.hair = resolve(material.hair);
            } else {
                d->material.kind = LitMaterial::Kind::lambert;
                d->material.albedo = material.diffuse_color;
            }
            // A ribbon one micropolygon across is shaded once per row, at its centre line: both
            // edges of a thin strand see the same light, and this halves the rays.
            d->centre_line = hair && grid.nu == 2;
            d->points_per_row = d->centre_line ? 1 : grid.nu;
            const int m = d->centre_line ? grid.nv : n;
            // One colour per shading point (a centre line's row: both its vertices read it),
            // black until its chunk is lit (a recycled grid would otherwise hold its last ones).
            out.colour_shift = d->centre_line ? 1 : 0;
            assign_exactly(out.Ci, size_t(m), Color3f(0.0f));
            // Matte multiplies Kd by the colour; PxrDiffuse's diffuseColor stands alone; hair
            // takes Cs as a tint of the light that passed through the fibre (TT, TRT).
            const bool tinted = material.kind != SurfaceKind::diffuse;
            d->P.resize(m), d->wo.resize(m), d->ids.resize(m);
            if (tinted) d->tint.resize(m);
            if (hair) d->T.resize(m), d->width.resize(m);
            else d->N.resize(m);
            for (int k = 0; k < m; ++k) {
                // The shading point's vertex (a centre line: the row's first) and its partner.
                const int a = d->centre_line ? grid.index(0, k) : k;
                const int c = d->centre_line ? grid.index(1, k) : k;
                d->P[k] = d->centre_line ? 0.5f * (grid.P[a] + grid.P[c]) : grid.P[k];
                if (tinted)
                    d->tint[k] = d->centre_line ? 0.5f * (grid.Cs[a] + grid.Cs[c]) : grid.Cs[k];
                d->ids[k] = grid.id[a];
                d->wo[k] = camera.view_vector(d->P[k]);
                if (hair) d->T[k] = grid.T[a], d->width[k] = grid.width[a];
                else d->N[k] = grid.N[a];
            }
            if (hair) {
                std::vector<HairParams> per_vertex = vertex_hair_params(grid, material);
                if (d->centre_line && !per_vertex.empty()) {
                    d->hair.resize(m);
                    for (int k = 0; k < m; ++k) d->hair[k] = per_vertex[grid.index(0, k)];
                } else {
                    d->hair = std::move(per_vertex);
                }
            }
            scene.lights.reachable(grid.bound(), d->lights);
            const std::vector<int>& on = grid.attributes->lights;
            std::erase_if(d->lights, [&](int i) {
                return std::find(on.begin(), on.end(), i) == on.end();
            });
            if (hair && grid.has_occluder_key) d->skip_key = grid.occluder_key;
            d->light_samples = grid.attributes->light_samples;
            d->bsdf_samples = grid.attributes->bsdf_samples;
            d->rows = grid.nv;
            d->chunk_rows = std::max(1, ctx.chunk_rows);
            d->chunks = (d->rows + d->chunk_rows - 1) / d->chunk_rows;
            d->claims.emplace(d->chunks);
            out.chunk_rows = d->chunk_rows;
            out.deferred = std::move(d);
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

}  // namespace

void shade_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out) {
    prepare_grid(grid, ctx, out);
    if (out.deferred && !ctx.defer_lighting) {
        // Not deferred: the whole grid in one shade() call, and the grid keeps no lighting state.
        out.deferred->light_whole(out);
        out.deferred->lit.store(out.deferred->chunks);
        out.deferred.reset();
        out.chunk_rows = 1;
    }
    if (out.deferred) s_deferred_grids.add();
}

}  // namespace tress
