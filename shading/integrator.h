// Direct lighting of a whole grid: for every vertex, every light that can reach it, by one of four
// strategies behind one switch:
//   mis      light samples and BSDF (ISHair / cosine) samples combined with the power heuristic
//            (Veach 1997, ch. 9); per grid and light, a pilot without shadow rays splits the
//            n_L + n_B samples (light only, equal, BSDF only) and picks the environment table
//            (MIS-compensated, Karlik et al. 2019, or full) by the smallest estimated second
//            moment (shading/mis.h);
//   light    light samples only, the full environment table;
//   bsdf     BSDF samples only; lights are found by intersecting them (environment by lookup);
//   uniform  stratified uniform sphere sampling, the ISHair paper's baseline and our reference.
// With n_L light samples per light and n_B BSDF samples, every strategy spends n_L + n_B samples
// (shadow rays at most) per light and vertex, so strategies compare at equal cost. Sample streams
// are Owen-scrambled Sobol (shading/sampler.h) seeded by the vertex id, the light and the
// technique. Shadow rays that would carry nothing are never cast. Lights do not occlude each other.
// The shadow rays of a call (a grid, or with shade_jobs the grids a bucket needs) are traced
// together, in vertex order, after every vertex has been sampled (docs/occlusion.md has the
// measurements against one call per vertex, one per grid and one rtcOccluded1 per ray). Optionally
// (IntegratorSettings::shadow_roulette), a vertex's samples whose unshadowed contribution is small
// beside its mean play Russian roulette for their shadow ray (shading/shadow_roulette.h): unbiased,
// the survivors weighted by 1 / p in the beauty and the lobe and per-light AOVs alike, the
// unshadowed AOV untouched.
//
// Statistics: besides counts and times, two maxima over every sample the estimator keeps (before
// shadowing, MIS weight included):
//   integrator/max sample weight        max luminance( w f(wi) cos_term(wi) / pdf(wi) ),
//   integrator/max sample contribution  max luminance( w f(wi) L(wi) cos_term(wi) / (pdf(wi) n) ),
// where pdf is the density of the technique that drew wi (light or BSDF / uniform), w its power
// heuristic weight (1 outside mis), L the light's radiance and n the technique's sample count.
// For a perfect BSDF sampler the weight is the albedo; large values flag fireflies.
// A grid may also be shaded in pieces (shade_range, or several at once with one ray stream:
// shade_ranges; several grids' pieces: shade_jobs) with the splits its pilot chose on the whole
// grid, so deferred shading lights only the vertices the image needs, with shade()'s result. The
// mis pilot is shared by the grids of one cell and lives in integrator_pilot.cpp (shading/mis.h
// "Shared pilot").
// Thread-safety: an Integrator is immutable apart from its once-computed shared pilots; shade()
// may run concurrently on different batches.
#pragma once

#include "lights/light_list.h"
#include "shading/bsdf.h"
#include "shading/hair_params.h"
#include "shading/mis.h"
#include "shading/occlusion.h"

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace tress {

enum class Strategy { mis, light, bsdf, uniform };
/// How shadow rays reach Embree: all of a batch in one stream call (default), one stream call per
/// vertex, or one rtcOccluded1 per ray (the last two kept for the benchmark).
enum class RayBatching { grid, vertex, single };
std::optional<Strategy> parse_strategy(const std::string& name);
const char* to_string(Strategy s);

struct IntegratorSettings {
    Strategy strategy = Strategy::mis;
    uint64_t seed = 0;
    int samples_override = 0;  ///< --light-samples: n_L = n_B = this when > 0
    RayBatching batching = RayBatching::grid;
    /// Shadow-ray Russian roulette (shading/shadow_roulette.h): a sample whose unshadowed
    /// luminance is below `shadow_roulette` times the mean of its vertex's shadowed samples is
    /// traced with probability luminance / threshold and weighted by its inverse; 0: off.
    /// Option "tress" "float shadowroulette".
    float shadow_roulette = 0.0f;
    /// Tests and benchmarks (RenderSettings::mis_pilot): false gives mis the scene's split (n_L
    /// light + n_B BSDF samples, compensated table), i.e. session 2's estimator.
    bool mis_pilot = true;
    /// Tests and benchmarks (RenderSettings::shared_mis_pilot): false runs the session-4 mis
    /// pilot on each grid's own vertices instead of the pilots shared by grids of the same cell
    /// (shading/mis.h, "Shared pilot").
    bool shared_mis_pilot = true;
};

/// What one lit material is.
struct LitMaterial {
    enum class Kind { hair, lambert } kind = Kind::lambert;
    Color3f albedo{0.5f};  ///< lambert
    HairParams hair{};     ///< hair, when no vertex overrides it
};

/// One grid's vertices as the shading stage sees them (structure-of-arrays views, render space).
struct ShadingBatch {
    int count = 0;
    const Vec3f* P = nullptr;
    const Vec3f* N = nullptr;          ///< surface normal (lambert)
    const Vec3f* T = nullptr;          ///< hair tangent, root to tip
    const Vec3f* wo = nullptr;         ///< towards the viewer
    const float* width = nullptr;      ///< hair width
    const Color3f* tint = nullptr;     ///< per-vertex multiplier: albedo (lambert), TT and TRT (hair)
    const uint64_t* id = nullptr;      ///< stable vertex ids
    const HairParams* hair = nullptr;  ///< per-vertex hair parameters, or null: the material's
    std::optional<uint64_t> skip_key;  ///< the occluder element the grid lies on (hair)
    std::span<const int> lights;       ///< indices of the lights that can reach the grid
    int light_samples = 16, bsdf_samples = 16;
};

/// Where each AOV goes in a vertex's float record (-1: not requested). Each AOV is 3 floats
/// except `samples` (3: light samples, BSDF samples, shadow rays).
struct AovLayout {
    int stride = 0;
    std::array<int, k_hair_lobe_count> lobe{-1, -1, -1, -1};
    int diffuse = -1;
    int unshadowed = -1;         ///< the same estimate with every shadow ray unoccluded
    int samples = -1;
    std::vector<int> per_light;  ///< by light index
};

class Integrator {
public:
    Integrator(const LightList& lights, const OcclusionScene* occlusion, IntegratorSettings settings);

    Strategy strategy() const { return m_settings.strategy; }
    /// Writes Ci (outgoing radiance towards wo) for every vertex, and the AOVs of `layout` into
    /// aov[vertex * layout.stride + offset].
    void shade(const LitMaterial& material, const ShadingBatch& batch, const AovLayout& layout,
               Color3f* Ci, float* aov) const;
    /// Each light's split of the sample budget, by position in batch.lights: the scene's
    /// (n_L, n_B), or for mis the split its pilot chooses from the whole batch (shading/mis.h).
    /// shade() calls it once per batch.
    void choose_splits(const LitMaterial& material, const ShadingBatch& batch,
                       std::vector<MisAllocation>& splits) const;
    /// Deferred shading of a grid in pieces: what shade() writes for vertices [begin, end) of
    /// `batch`, with `splits` from choose_splits() on the whole batch (so the result of each
    /// vertex is shade()'s). Ci and aov are indexed from `begin` (Ci[0] is vertex begin's). The
    /// shadow rays of the range are traced together.
    void shade_range(const LitMaterial& material, const ShadingBatch& batch,
                     std::span<const MisAllocation> splits, int begin, int end,
                     const AovLayout& layout, Color3f* Ci, float* aov) const;
    /// A piece [begin, end) of a batch's vertices.
    struct Range {
        int begin = 0, end = 0;
    };
    /// shade_range() for several pieces at once (ascending, disjoint), their shadow rays traced
    /// in one stream: Ci and aov hold the pieces' vertices back to back in range order. Each
    /// vertex's result is shade_range()'s (and shade()'s) bit for bit.
    void shade_ranges(const LitMaterial& material, const ShadingBatch& batch,
                      std::span<const MisAllocation> splits, std::span<const Range> ranges,
                      const AovLayout& layout, Color3f* Ci, float* aov) const;
    /// One batch's part of a shade_jobs() call: shade_ranges()'s arguments.
    struct Job {
        const LitMaterial* material = nullptr;
        const ShadingBatch* batch = nullptr;
        std::span<const MisAllocation> splits;
        std::span<const Range> ranges;
        Color3f* Ci = nullptr;
        float* aov = nullptr;  ///< null: no AOV record for this job
    };
    /// shade_ranges() of several batches (e.g. the grids one bucket needs) with all their shadow
    /// rays traced in one stream: bigger streams than one grid's, traced while the BVH nodes
    /// the batches' rays share are still in cache. Each job's vertices get what shade_ranges()
    /// on that job alone writes, bit for bit.
    void shade_jobs(std::span<const Job> jobs, const AovLayout& layout) const;

private:
    struct Work;
    /// choose_splits() without its timer (shade() times the whole batch).
    void pick_splits(const LitMaterial& material, const ShadingBatch& batch,
                     std::vector<MisAllocation>& splits) const;
    /// This thread's reused Work (every shading call shares it), reset for `count` vertices.
    static Work& start_work(int count);
    /// Samples, traces and accumulates the vertices of the jobs' ranges (work.vertices packed
    /// in job and range order, each job's Ci and aov in its range order).
    void shade_prepared(std::span<const Job> jobs, const AovLayout& layout, Work& work) const;
    /// Draws vertex v's samples into work (contributions, and their shadow rays) with the
    /// batch's per-light `splits`, as packed vertex k of work.vertices; then plays the
    /// shadow-ray roulette on them and makes the rays of those it kept.
    template <typename Bsdf>
    void sample_vertex(const Bsdf& bsdf, const ShadingBatch& batch,
                       std::span<const MisAllocation> splits, int v, int k, Work& work) const;
    /// The shadow-ray roulette on the shadowed samples of vertex `id` from pending index `first`
    /// on: reweights each to 1 / p or drops it (weight 0); their rays are made afterwards, for
    /// the samples it kept.
    void roulette(uint64_t id, size_t first, Work& work) const;
    /// Traces work's rays from index `first` on.
    void trace(Work& work, size_t first) const;

    const LightList& m_lights;
    const OcclusionScene* m_occlusion;
    IntegratorSettings m_settings;
    /// The shared mis pilots, one per key, each computed once from its key (shading/mis.h).
    std::shared_ptr<SharedPilots> m_pilots = std::make_shared<SharedPilots>();
};

}  // namespace tress
