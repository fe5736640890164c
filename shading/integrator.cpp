#include "shading/integrator.h"

#include "reyes/util/check.h"
#include "reyes/util/sampling.h"
#include "reyes/util/stats.h"
#include "shading/integrator_detail.h"
#include "shading/mis.h"
#include "shading/sampler.h"
#include "shading/shadow_roulette.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <type_traits>

namespace tress {

using namespace integrator_detail;

namespace {

const stats::Counter s_vertices("integrator/vertices lit");
const stats::Counter s_light_samples("integrator/light samples");
const stats::Counter s_bsdf_samples("integrator/bsdf samples");
const stats::Counter s_rays("integrator/shadow rays cast");
const stats::Counter s_rays_roulette("integrator/shadow rays skipped: russian roulette");
const stats::Counter s_rays_unneeded("integrator/shadow rays not needed (no occluders or shadows off)");
const stats::Counter s_skip_zero("integrator/samples skipped: zero contribution");
const stats::Counter s_skip_miss("integrator/samples skipped: direction misses the light");
const stats::Counter s_skip_unreachable("integrator/lights skipped: cannot reach the vertex");
const stats::Counter s_black_bsdf("integrator/vertices skipped: black BSDF");
const stats::Counter s_nonfinite("integrator/non-finite contributions (bugs)");
const stats::Counter s_time("time/integrator", stats::Kind::time_ns);
const stats::Counter s_time_rays("time/shadow rays", stats::Kind::time_ns);
const stats::Maximum s_max_weight("integrator/max sample weight");
const stats::Maximum s_max_contribution("integrator/max sample contribution");

Evaluated from_sample(const BsdfSample& bs) {
    Evaluated e;
    e.f = bs.f;
    e.pdf = bs.pdf;
    e.cos_term = bs.cos_term;
    return e;
}

/// A contribution waiting for its shadow ray.
struct Pending {
    Color3f c;      // weighted, unoccluded contribution
    int light;
    bool shadowed;  // needs a shadow ray (traced unless the roulette dropped it)
    // The roulette's weight of the shadowed result: 1 / p when traced, 0 when dropped (no ray).
    float weight = 1.0f;
    // The shadow ray's direction and length, made into a ray once the roulette has kept it.
    Vec3f wi{0.0f};
    float distance = 0.0f;
};

/// A vertex's slice of the batch's contributions and its sample counts.
struct VertexRange {
    uint32_t first = 0, end = 0;
    uint32_t light_samples = 0, bsdf_samples = 0, rays = 0;
    bool black = false;
    bool lobes = false;  // its samples' per-lobe contributions are in Work::lobes, in order
};

bool wants_lobes(const AovLayout& layout, const Integrator::Job& job) {
    if (!job.aov || job.material->kind != LitMaterial::Kind::hair) return false;
    for (int k = 0; k < k_hair_lobe_count; ++k)
        if (layout.lobe[k] >= 0) return true;
    return false;
}

}  // namespace

/// Everything one shade() call accumulates before tracing; reused per thread.
struct Integrator::Work {
    std::vector<Pending> pending;
    // The per-lobe contributions of the pending samples of vertices with lobe AOVs, in order.
    std::vector<std::array<Color3f, k_hair_lobe_count>> lobes;
    std::vector<ShadowRay> rays;                                 // in pending order
    std::vector<Color3f> transmittance;                          // by ray
    std::vector<VertexRange> vertices;
    std::vector<MisAllocation> splits;  // shade()'s, by position in the batch's light list
    std::vector<Vec2f> light_u;             // one vertex's light-sample numbers (sample_n)
    std::vector<LightSample> light_samples;  // and its samples
    std::vector<Vec3f> light_wi;             // their directions
    std::vector<Evaluated> light_evals;      // and the BSDF there
    // One vertex's roulette chain: its samples below the threshold, each as its direction key
    // (roulette_order_key) above its pending index, sorted into chain order; the probability of
    // each shadowed sample (by pending index from the vertex's first), the chain's in chain
    // order, and the selection.
    std::vector<uint64_t> chain;
    std::vector<double> sample_p;
    std::vector<double> chain_p;
    std::vector<uint8_t> traced;
    int64_t zero = 0, miss = 0, unreachable = 0, nonfinite = 0, black = 0, dropped = 0;
    double max_weight = 0.0, max_contribution = 0.0;

    void reset(int count) {
        pending.clear();
        lobes.clear();
        rays.clear();
        vertices.assign(size_t(count), VertexRange{});
        zero = miss = unreachable = nonfinite = black = dropped = 0;
        max_weight = max_contribution = 0.0;
    }
};

std::optional<Strategy> parse_strategy(const std::string& name) {
    if (name == "mis") return Strategy::mis;
    if (name == "light") return Strategy::light;
    if (name == "bsdf") return Strategy::bsdf;
    if (name == "uniform") return Strategy::uniform;
    return std::nullopt;
}

const char* to_string(Strategy s) {
    switch (s) {
        case Strategy::mis: return "mis";
        case Strategy::light: return "light";
        case Strategy::bsdf: return "bsdf";
        case Strategy::uniform: return "uniform";
    }
    return "?";
}

Integrator::Integrator(const LightList& lights, const OcclusionScene* occlusion,
                       IntegratorSettings settings)
    : m_lights(lights), m_occlusion(occlusion), m_settings(settings) {}

void Integrator::choose_splits(const LitMaterial& m, const ShadingBatch& b,
                               std::vector<MisAllocation>& splits) const {
    const stats::ScopedTimer timer(s_time);
    pick_splits(m, b, splits);
}

template <typename Bsdf>
void Integrator::sample_vertex(const Bsdf& bsdf, const ShadingBatch& b,
                               std::span<const MisAllocation> splits, int v, int k,
                               Work& w) const {
    const Strategy strategy = m_settings.strategy;
    const Vec3f p = b.P[v];
    VertexRange& range = w.vertices[k];
    const size_t first_ray = w.rays.size();
    auto shadow_ray = [&](const Vec3f& wi, float distance) {
        if constexpr (std::is_same_v<Bsdf, SadeghiHair>)
            return make_shadow_ray(p, wi, distance, b.width[v], Vec3f(0.0f), b.skip_key);
        else
            return make_surface_shadow_ray(p, wi, distance, surface_normal(bsdf));
    };

    for (size_t li = 0; li < b.lights.size(); ++li) {
        const int j = b.lights[li];
        const Light& light = m_lights.light(j);
        // mis: the split the grid's pilot chose for this light (shading/mis.h).
        const MisAllocation& split = splits[li];
        const int nL = split.light_samples, nB = split.bsdf_samples;
        const LightTable table = strategy == Strategy::mis ? split.table : LightTable::full;
        LightPoint lp;
        if (!light.prepare(p, lp)) {
            ++w.unreachable;
            continue;
        }
        const bool shadowed = light.casts_shadows() && m_occlusion != nullptr;
        // Keeps one sample: mis_weight / pdf is its estimator weight, n its technique's count.
        auto add = [&](const Evaluated& e, const Color3f& L, float mis_weight, float pdf, int n,
                       const Vec3f& wi, float distance) {
            const float s = e.cos_term * (mis_weight / (pdf * float(n)));
            const Color3f c = e.f * L * s;
            if (!is_finite(c)) {
                ++w.nonfinite;
                return;
            }
            w.max_weight = std::max(w.max_weight, double(luminance(e.f)) * e.cos_term *
                                                      mis_weight / pdf);
            w.max_contribution = std::max(w.max_contribution, double(luminance(c)));
            w.pending.push_back({c, j, shadowed, 1.0f, wi, distance});
            if (range.lobes) {
                std::array<Color3f, k_hair_lobe_count>& lobes = w.lobes.emplace_back();
                for (int k = 0; k < k_hair_lobe_count; ++k) lobes[k] = e.lobes[k] * L * s;
            }
        };
        // Light samples.
        if (strategy == Strategy::mis || strategy == Strategy::light) {
            const int n = strategy == Strategy::mis ? nL : nL + nB;
            const uint64_t seed =
                sample_stream(m_settings.seed, b.id[v], uint64_t(j), k_technique_light);
            range.light_samples += uint32_t(n);
            // All n drawn at once: an environment map keeps their memory fetches in flight
            // together (Light::sample_n; the samples are those of sample(), bit for bit).
            w.light_u.resize(size_t(n));
            w.light_samples.resize(size_t(n));
            for (int i = 0; i < n; ++i) w.light_u[size_t(i)] = sobol_2d(uint32_t(i), seed);
            light.sample_n(lp, w.light_u, table, w.light_samples);
            // The BSDF at every sampled direction at once (a sample the light could not draw
            // has wi = 0, which evaluates to nothing, and is skipped below).
            w.light_wi.resize(size_t(n));
            w.light_evals.resize(size_t(n));
            for (int i = 0; i < n; ++i) w.light_wi[size_t(i)] = w.light_samples[size_t(i)].wi;
            evaluate_n(bsdf, w.light_wi, w.light_evals);
            for (int i = 0; i < n; ++i) {
                const LightSample& ls = w.light_samples[size_t(i)];
                if (!(ls.pdf > 0.0f) || is_black(ls.Li)) {
                    ++w.zero;
                    continue;
                }
                const Evaluated& e = w.light_evals[size_t(i)];
                if (is_black(e.f) || !(e.cos_term > 0.0f)) {
                    ++w.zero;
                    continue;
                }
                const float mw = strategy == Strategy::mis
                                     ? power_heuristic(float(nL), ls.pdf, float(nB), e.pdf)
                                     : 1.0f;
                if (mw == 0.0f) {
                    ++w.zero;
                    continue;
                }
                add(e, ls.Li, mw, ls.pdf, n, ls.wi, ls.distance);
            }
        }
        // BSDF (or uniform) samples; the light is found along the sampled direction.
        if (strategy != Strategy::light) {
            const int n = strategy == Strategy::mis ? nB : nL + nB;
            const bool uniform = strategy == Strategy::uniform;
            const uint64_t seed = sample_stream(m_settings.seed, b.id[v], uint64_t(j),
                                                uniform ? k_technique_uniform : k_technique_bsdf);
            range.bsdf_samples += uint32_t(n);
            for (int i = 0; i < n; ++i) {
                const Vec2f u = sobol_2d(uint32_t(i), seed);
                BsdfSample bs;
                if (uniform) {
                    bs.wi = sample_uniform_sphere(u);
                    bs.pdf = pdf_uniform_sphere();
                } else {
                    bs = bsdf.sample(u);
                    // A sample carries f, cos_term and the full pdf (shading/bsdf.h).
                    if (!(bs.pdf > 0.0f) || is_black(bs.f) || !(bs.cos_term > 0.0f)) {
                        ++w.zero;
                        continue;
                    }
                }
                // The light first: most BSDF directions miss an area light.
                LightHit hit;
                if (!light.eval(lp, bs.wi, table, hit) || is_black(hit.Le)) {
                    ++w.miss;
                    continue;
                }
                // The sample's own f is the eval's (bsdf.h); eval again only for the lobe split.
                const Evaluated e =
                    uniform || range.lobes ? evaluate(bsdf, bs.wi) : from_sample(bs);
                if (is_black(e.f) || !(e.cos_term > 0.0f)) {
                    ++w.zero;
                    continue;
                }
                const float mw = strategy == Strategy::mis
                                     ? power_heuristic(float(nB), bs.pdf, float(nL), hit.pdf)
                                     : 1.0f;
                if (mw == 0.0f) {
                    ++w.zero;
                    continue;
                }
                add(e, hit.Le, mw, bs.pdf, n, bs.wi, hit.distance);
            }
        }
    }
    if (m_settings.shadow_roulette > 0.0f) roulette(b.id[v], range.first, w);
    // The rays of the shadowed samples the roulette kept, in pending order.
    for (size_t i = range.first; i < w.pending.size(); ++i) {
        const Pending& pd = w.pending[i];
        if (pd.shadowed && pd.weight > 0.0f) w.rays.push_back(shadow_ray(pd.wi, pd.distance));
    }
    range.rays = static_cast<uint32_t>(w.rays.size() - first_ray);
}

void Integrator::roulette(uint64_t id, size_t first, Work& w) const {
    // Each shadowed sample's luminance (kept in sample_p until its probability replaces it).
    w.sample_p.resize(w.pending.size() - first);
    double sum = 0.0;
    int count = 0;
    for (size_t i = first; i < w.pending.size(); ++i)
        if (w.pending[i].shadowed) {
            const double y = double(luminance(w.pending[i].c));
            w.sample_p[i - first] = y;
            sum += y, ++count;
        }
    const double t = roulette_threshold(double(m_settings.shadow_roulette), sum, count);
    if (!(t > 0.0)) return;
    // The samples below the threshold, chained by their rays' directions, ties by pending
    // index; one systematic selection decides them all.
    w.chain.clear();
    for (size_t i = first; i < w.pending.size(); ++i) {
        const Pending& pd = w.pending[i];
        if (!pd.shadowed) continue;
        const double p = roulette_probability(w.sample_p[i - first], t);
        w.sample_p[i - first] = p;
        if (p < 1.0) w.chain.push_back(uint64_t(roulette_order_key(pd.wi)) << 32 | uint32_t(i));
    }
    if (w.chain.empty()) return;
    std::sort(w.chain.begin(), w.chain.end());
    w.chain_p.resize(w.chain.size());
    w.traced.resize(w.chain.size());
    auto pending_of = [](uint64_t link) { return static_cast<uint32_t>(link); };
    for (size_t j = 0; j < w.chain.size(); ++j)
        w.chain_p[j] = w.sample_p[pending_of(w.chain[j]) - first];
    systematic_selection(w.chain_p, roulette_offset(m_settings.seed, id), w.traced);
    for (size_t j = 0; j < w.chain.size(); ++j) {
        Pending& pd = w.pending[pending_of(w.chain[j])];
        pd.weight = w.traced[j] ? float(1.0 / w.chain_p[j]) : 0.0f;
        w.dropped += !w.traced[j];
    }
}

void Integrator::trace(Work& w, size_t first) const {
    const size_t n = w.rays.size() - first;
    if (n == 0) return;
    w.transmittance.resize(w.rays.size());
    const stats::ScopedTimer timer(s_time_rays);
    if (m_settings.batching == RayBatching::single)
        m_occlusion->transmittance_single(w.rays.data() + first, static_cast<int>(n),
                                          w.transmittance.data() + first);
    else
        m_occlusion->transmittance(w.rays.data() + first, static_cast<int>(n),
                                   w.transmittance.data() + first);
}

Integrator::Work& Integrator::start_work(int count) {
    thread_local Work w;
    w.reset(count);
    return w;
}

void Integrator::shade(const LitMaterial& m, const ShadingBatch& b, const AovLayout& layout,
                       Color3f* Ci, float* aov) const {
    const stats::ScopedTimer timer(s_time);
    Work& w = start_work(b.count);
    // mis: split each light's budget from a pilot; every strategy: the per-light sample counts.
    pick_splits(m, b, w.splits);
    const Range all{0, b.count};
    const Job job{&m, &b, w.splits, std::span<const Range>(&all, 1), Ci, aov};
    shade_prepared(std::span<const Job>(&job, 1), layout, w);
}

void Integrator::shade_range(const LitMaterial& m, const ShadingBatch& b,
                             std::span<const MisAllocation> splits, int begin, int end,
                             const AovLayout& layout, Color3f* Ci, float* aov) const {
    const Range range{begin, end};
    shade_ranges(m, b, splits, std::span<const Range>(&range, 1), layout, Ci, aov);
}

void Integrator::shade_ranges(const LitMaterial& m, const ShadingBatch& b,
                              std::span<const MisAllocation> splits,
                              std::span<const Range> ranges, const AovLayout& layout, Color3f* Ci,
                              float* aov) const {
    const Job job{&m, &b, splits, ranges, Ci, aov};
    shade_jobs(std::span<const Job>(&job, 1), layout);
}

void Integrator::shade_jobs(std::span<const Job> jobs, const AovLayout& layout) const {
    int count = 0;
    for (const Job& job : jobs) {
        TRESS_CHECK(job.material && job.batch);
        TRESS_CHECK_EQ(job.splits.size(), job.batch->lights.size());
        int previous_end = 0;
        for (const Range& r : job.ranges) {
            TRESS_CHECK(r.begin >= previous_end && r.begin <= r.end && r.end <= job.batch->count);
            previous_end = r.end;
            count += r.end - r.begin;
        }
    }
    const stats::ScopedTimer timer(s_time);
    Work& w = start_work(count);
    shade_prepared(jobs, layout, w);
}

void Integrator::shade_prepared(std::span<const Job> jobs, const AovLayout& layout,
                                Work& w) const {
    // Sample every vertex (k: packed index over the jobs, v: index in its batch); trace per
    // vertex or, by default, all of them at once.
    int k = 0;
    for (const Job& job : jobs) {
        const ShadingBatch& b = *job.batch;
        const bool lobes = wants_lobes(layout, job);
        for (const Range& r : job.ranges)
            for (int v = r.begin; v < r.end; ++v, ++k) {
                VertexRange& range = w.vertices[k];
                range.first = static_cast<uint32_t>(w.pending.size());
                range.lobes = lobes;
                const size_t first_ray = w.rays.size();
                range.black = !with_bsdf(*job.material, b, v, [&](const auto& bsdf) {
                    sample_vertex(bsdf, b, job.splits, v, k, w);
                });
                w.black += range.black;
                range.end = static_cast<uint32_t>(w.pending.size());
                if (m_settings.batching != RayBatching::grid) trace(w, first_ray);
            }
    }
    if (m_settings.batching == RayBatching::grid) trace(w, 0);

    // Accumulate: rays are in pending order; a sample the roulette dropped has no ray and
    // weight 0, a survivor's transmittance is scaled by its weight 1 / p (so the beauty, lobe
    // and per-light sums share it; the unshadowed estimate does not).
    size_t ray = 0, lobe = 0;
    int64_t unneeded = 0;
    auto accumulate = [&](const VertexRange& range, bool hair, Color3f& Ci, float* out) {
        Ci = Color3f(0.0f);
        if (range.black) return;
        Color3f total(0.0f), unshadowed(0.0f);
        std::array<Color3f, k_hair_lobe_count> lobes{};
        for (uint32_t i = range.first; i < range.end; ++i) {
            const Pending& pd = w.pending[i];
            Color3f T(1.0f);
            if (pd.shadowed) {
                T = pd.weight > 0.0f ? w.transmittance[ray++] * pd.weight : Color3f(0.0f);
            } else {
                ++unneeded;
            }
            total += pd.c * T;
            unshadowed += pd.c;
            if (range.lobes) {
                for (int l = 0; l < k_hair_lobe_count; ++l) lobes[l] += w.lobes[lobe][l] * T;
                ++lobe;
            }
            if (out && !layout.per_light.empty() && layout.per_light[pd.light] >= 0) {
                float* dst = out + layout.per_light[pd.light];
                const Color3f c = pd.c * T;
                dst[0] += c.x, dst[1] += c.y, dst[2] += c.z;
            }
        }
        Ci = total;
        if (!out) return;
        auto put = [&](int offset, const Color3f& c) {
            if (offset >= 0) out[offset] = c.x, out[offset + 1] = c.y, out[offset + 2] = c.z;
        };
        if (hair) {
            if (range.lobes)
                for (int l = 0; l < k_hair_lobe_count; ++l) put(layout.lobe[l], lobes[l]);
        } else {
            put(layout.diffuse, total);
        }
        put(layout.unshadowed, unshadowed);
        put(layout.samples,
            Color3f(float(range.light_samples), float(range.bsdf_samples), float(range.rays)));
    };
    // Each job's vertices are packed in its Ci and aov in range order.
    size_t next = 0;
    for (const Job& job : jobs) {
        const bool hair = job.material->kind == LitMaterial::Kind::hair;
        int n = 0;
        for (const Range& r : job.ranges) n += r.end - r.begin;
        for (int j = 0; j < n; ++j)
            accumulate(w.vertices[next++], hair, job.Ci[j],
                       job.aov ? job.aov + size_t(j) * layout.stride : nullptr);
    }
    TRESS_CHECK_EQ(ray, w.rays.size());
    TRESS_CHECK_EQ(lobe, w.lobes.size());

    // Statistics once per call.
    const int count = static_cast<int>(w.vertices.size());
    int64_t light_samples = 0, bsdf_samples = 0;
    for (const VertexRange& r : w.vertices) {
        light_samples += r.light_samples;
        bsdf_samples += r.bsdf_samples;
    }
    s_vertices.add(count);
    s_light_samples.add(light_samples);
    s_bsdf_samples.add(bsdf_samples);
    if (!w.rays.empty()) s_rays.add(static_cast<int64_t>(w.rays.size()));
    if (unneeded) s_rays_unneeded.add(unneeded);
    if (w.dropped) s_rays_roulette.add(w.dropped);
    if (w.zero) s_skip_zero.add(w.zero);
    if (w.miss) s_skip_miss.add(w.miss);
    if (w.unreachable) s_skip_unreachable.add(w.unreachable);
    if (w.black) s_black_bsdf.add(w.black);
    if (w.nonfinite) s_nonfinite.add(w.nonfinite);
    if (w.max_weight > 0.0) s_max_weight.update(w.max_weight);
    if (w.max_contribution > 0.0) s_max_contribution.update(w.max_contribution);
}

}  // namespace tress
