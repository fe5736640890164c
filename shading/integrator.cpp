#include "shading/integrator.h"

#include "reyes/util/check.h"
#include "reyes/util/sampling.h"
#include "reyes/util/stats.h"
#include "shading/hair_sadeghi.h"
#include "shading/lambert.h"
#include "shading/sampler.h"

namespace tress {

namespace {

const stats::Counter s_vertices("integrator/vertices lit");
const stats::Counter s_light_samples("integrator/light samples");
const stats::Counter s_bsdf_samples("integrator/bsdf samples");
const stats::Counter s_rays("integrator/shadow rays cast");
const stats::Counter s_rays_unneeded("integrator/shadow rays not needed (no occluders or shadows off)");
const stats::Counter s_skip_zero("integrator/samples skipped: zero contribution");
const stats::Counter s_skip_miss("integrator/samples skipped: direction misses the light");
const stats::Counter s_skip_unreachable("integrator/lights skipped: cannot reach the vertex");
const stats::Counter s_black_bsdf("integrator/vertices skipped: black BSDF");
const stats::Counter s_nonfinite("integrator/non-finite contributions (bugs)");
const stats::Counter s_time("time/integrator", stats::Kind::time_ns);
const stats::Counter s_time_rays("time/shadow rays", stats::Kind::time_ns);

constexpr uint64_t k_technique_light = 0, k_technique_bsdf = 1, k_technique_uniform = 2;

/// One BSDF evaluation with its per-lobe split (lambert: everything in the diffuse slot).
struct Evaluated {
    Color3f f{0.0f};
    std::array<Color3f, k_hair_lobe_count> lobes{};
    float pdf = 0.0f;
    float cos_term = 0.0f;
};

Evaluated evaluate(const SadeghiHair& h, const Vec3f& wi) {
    const SadeghiHair::Eval e = h.eval(wi);
    return {e.f, e.lobes, e.pdf, e.cos_term};
}
Evaluated evaluate(const Lambert& l, const Vec3f& wi) {
    Evaluated e;
    e.f = l.f(wi);
    e.pdf = l.pdf(wi);
    e.cos_term = l.cos_term(wi);
    return e;
}
Vec3f surface_normal(const SadeghiHair&) { return Vec3f(0.0f); }
Vec3f surface_normal(const Lambert& l) { return l.normal(); }
constexpr bool is_hair(const SadeghiHair*) { return true; }
constexpr bool is_hair(const Lambert*) { return false; }

/// A contribution waiting for its shadow ray.
struct Pending {
    Color3f c;                                     // weighted, unoccluded contribution
    std::array<Color3f, k_hair_lobe_count> lobes;  // its split by lobe (hair)
    int light;
    bool shadowed;                                 // a ray must be traced
};

struct Scratch {
    std::vector<Pending> pending;
    std::vector<ShadowRay> rays;
    std::vector<int> ray_of;  // pending index -> ray index or -1
    std::vector<Color3f> transmittance;
};

Scratch& scratch() {
    thread_local Scratch s;
    return s;
}

}  // namespace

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

Integrator::Integrator(const LightList& lights, const OcclusionScene* occlusion, IntegratorSettings settings)
    : m_lights(lights), m_occlusion(occlusion), m_settings(settings) {}

template <typename Bsdf>
void Integrator::shade_vertex(const Bsdf& bsdf, const ShadingBatch& b, int v, const AovLayout& layout,
                              Color3f& Ci, float* aov) const {
    const Strategy strategy = m_settings.strategy;
    const int nL = m_settings.samples_override > 0 ? m_settings.samples_override : b.light_samples;
    const int nB = m_settings.samples_override > 0 ? m_settings.samples_override : b.bsdf_samples;
    const Vec3f p = b.P[v];
    const float hair_width = is_hair(&bsdf) ? b.width[v] : 0.0f;
    const Vec3f normal = surface_normal(bsdf);
    const LightTable table = strategy == Strategy::mis ? LightTable::mis_compensated : LightTable::full;
    Scratch& sc = scratch();
    sc.pending.clear();
    int64_t light_samples = 0, bsdf_samples = 0, zero = 0, miss = 0, unreachable = 0;

    for (const int j : b.lights) {
        const Light& light = m_lights.light(j);
        LightPoint lp;
        if (!light.prepare(p, lp)) {
            ++unreachable;
            continue;
        }
        const bool shadowed = light.casts_shadows() && m_occlusion != nullptr;
        auto add = [&](const Evaluated& e, const Color3f& L, float weight_over_pdf) {
            Pending pd;
            const float s = e.cos_term * weight_over_pdf;
            pd.c = e.f * L * s;
            for (int k = 0; k < k_hair_lobe_count; ++k) pd.lobes[k] = e.lobes[k] * L * s;
            pd.light = j;
            pd.shadowed = shadowed;
            if (!is_finite(pd.c)) {
                s_nonfinite.add();
                return;
            }
            sc.pending.push_back(pd);
        };
        // Light samples.
        if (strategy == Strategy::mis || strategy == Strategy::light) {
            const int n = strategy == Strategy::mis ? nL : nL + nB;
            const uint64_t seed = sample_stream(m_settings.seed, b.id[v], uint64_t(j), k_technique_light);
            for (int i = 0; i < n; ++i) {
                ++light_samples;
                LightSample ls;
                if (!light.sample(lp, sobol_2d(uint32_t(i), seed), table, ls) || !(ls.pdf > 0.0f) ||
                    is_black(ls.Li)) {
                    ++zero;
                    continue;
                }
                const Evaluated e = evaluate(bsdf, ls.wi);
                if (is_black(e.f) || !(e.cos_term > 0.0f)) {
                    ++zero;
                    continue;
                }
                const float w = strategy == Strategy::mis ? power_heuristic(float(nL), ls.pdf, float(nB), e.pdf) : 1.0f;
                if (w == 0.0f) {
                    ++zero;
                    continue;
                }
                const size_t before = sc.pending.size();
                add(e, ls.Li, w / (ls.pdf * float(n)));
                if (sc.pending.size() > before && shadowed)
                    sc.rays.push_back(make_shadow_ray(p, ls.wi, ls.distance, hair_width, normal, b.skip_key));
            }
        }
        // BSDF (or uniform) samples; the light is found along the sampled direction.
        if (strategy != Strategy::light) {
            const int n = strategy == Strategy::mis ? nB : nL + nB;
            const bool uniform = strategy == Strategy::uniform;
            const uint64_t seed = sample_stream(m_settings.seed, b.id[v], uint64_t(j),
                                                uniform ? k_technique_uniform : k_technique_bsdf);
            for (int i = 0; i < n; ++i) {
                ++bsdf_samples;
                const Vec2f u = sobol_2d(uint32_t(i), seed);
                Vec3f wi;
                float pdf;
                if (uniform) {
                    wi = sample_uniform_sphere(u);
                    pdf = pdf_uniform_sphere();
                } else {
                    const BsdfSample bs = bsdf.sample(u);
                    if (!(bs.pdf > 0.0f)) {
                        ++zero;
                        continue;
                    }
                    wi = bs.wi;
                    pdf = bs.pdf;
                }
                const Evaluated e = evaluate(bsdf, wi);
                if (is_black(e.f) || !(e.cos_term > 0.0f)) {
                    ++zero;
                    continue;
                }
                LightHit hit;
                if (!light.eval(lp, wi, table, hit) || is_black(hit.Le)) {
                    ++miss;
                    continue;
                }
                const float w = strategy == Strategy::mis ? power_heuristic(float(nB), pdf, float(nL), hit.pdf) : 1.0f;
                if (w == 0.0f) {
                    ++zero;
                    continue;
                }
                const size_t before = sc.pending.size();
                add(e, hit.Le, w / (pdf * float(n)));
                if (sc.pending.size() > before && shadowed)
                    sc.rays.push_back(make_shadow_ray(p, wi, hit.distance, hair_width, normal, b.skip_key));
            }
        }
    }
    s_light_samples.add(light_samples);
    s_bsdf_samples.add(bsdf_samples);
    s_skip_zero.add(zero);
    s_skip_miss.add(miss);
    s_skip_unreachable.add(unreachable);

    // Trace this vertex's shadow rays together, then accumulate.
    sc.transmittance.resize(sc.rays.size());
    if (!sc.rays.empty()) {
        const stats::ScopedTimer timer(s_time_rays);
        m_occlusion->transmittance(sc.rays.data(), static_cast<int>(sc.rays.size()), sc.transmittance.data());
        s_rays.add(static_cast<int64_t>(sc.rays.size()));
    }
    Color3f total(0.0f), unshadowed(0.0f);
    std::array<Color3f, k_hair_lobe_count> lobes{};
    size_t ray = 0;
    int64_t unneeded = 0;
    for (const Pending& pd : sc.pending) {
        Color3f T(1.0f);
        if (pd.shadowed) T = sc.transmittance[ray++];
        else ++unneeded;
        total += pd.c * T;
        unshadowed += pd.c;
        for (int k = 0; k < k_hair_lobe_count; ++k) lobes[k] += pd.lobes[k] * T;
        if (!layout.per_light.empty() && layout.per_light[pd.light] >= 0) {
            float* dst = aov + layout.per_light[pd.light];
            const Color3f c = pd.c * T;
            dst[0] += c.x, dst[1] += c.y, dst[2] += c.z;
        }
    }
    TRESS_CHECK_EQ(ray, sc.rays.size());
    sc.rays.clear();
    s_rays_unneeded.add(unneeded);
    Ci = total;
    auto put = [&](int offset, const Color3f& c) {
        if (offset >= 0) aov[offset] = c.x, aov[offset + 1] = c.y, aov[offset + 2] = c.z;
    };
    if (is_hair(&bsdf)) {
        for (int k = 0; k < k_hair_lobe_count; ++k) put(layout.lobe[k], lobes[k]);
    } else {
        put(layout.diffuse, total);
    }
    put(layout.unshadowed, unshadowed);
    put(layout.samples, Color3f(float(light_samples), float(bsdf_samples), float(sc.transmittance.size())));
}

void Integrator::shade(const LitMaterial& m, const ShadingBatch& b, const AovLayout& layout, Color3f* Ci,
                       float* aov) const {
    const stats::ScopedTimer timer(s_time);
    for (int v = 0; v < b.count; ++v) {
        float* vertex_aov = aov ? aov + size_t(v) * layout.stride : nullptr;
        const Color3f tint = b.tint ? b.tint[v] : Color3f(1.0f);
        if (m.kind == LitMaterial::Kind::hair) {
            HairParams params = b.hair ? b.hair[v] : m.hair;
            params.color_tt *= tint;
            params.color_trt *= tint;
            const SadeghiHair hair(params, b.T[v], b.wo[v]);
            if (hair.is_black()) {
                s_black_bsdf.add();
                Ci[v] = Color3f(0.0f);
                continue;
            }
            shade_vertex(hair, b, v, layout, Ci[v], vertex_aov);
        } else {
            const Lambert lambert(b.N[v], b.wo[v], m.albedo * tint);
            if (lambert.is_black()) {
                s_black_bsdf.add();
                Ci[v] = Color3f(0.0f);
                continue;
            }
            shade_vertex(lambert, b, v, layout, Ci[v], vertex_aov);
        }
    }
    s_vertices.add(b.count);
}

}  // namespace tress
