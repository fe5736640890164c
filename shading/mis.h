// How the `mis` strategy splits a light's sample budget between its two techniques, light
// sampling and BSDF sampling, per grid and light, from a cheap pilot. With n = n_L + n_B samples
// and the balance heuristic, the multi-sample MIS estimator behaves like n samples of the mixture
// q_c = c p_L + (1 - c) p_B with c = n_L / n (Veach 1997, sec. 9.2; Sbert, Havran and
// Szirmay-Kalos 2016 study the choice of c), whose variance is at most (M(c) - I^2) / n (the
// multi-sample estimator is the stratified version), with the second moment
//     M(c) = integral of g(w)^2 / q_c(w) dw,   g = luminance(f L) cos (unshadowed, per vertex).
// M is convex in c and I does not depend on c, so the split that minimises M is the best one. A
// pilot of samples w_k drawn from the defensive mixture q_0 = (p_full + p_B) / 2 (half light
// samples on the full environment table, half BSDF samples; no shadow rays) estimates every
// candidate's M at once, M(c) ~ mean_k g(w_k)^2 / (q_c(w_k) q_0(w_k)), because each pilot sample
// also knows the other technique's pdf and the MIS-compensated table's (Karlik et al. 2019). The
// candidates are a few splits of n (k_bsdf_fractions): a split with both techniques uses the
// compensated table (issue #5's rule; the full table measured slightly worse there, 1.68e-4
// against 1.56e-4 lighting variance under the studio map), n_B = 0 the full table (the
// compensated one is zero under the map's mean, so light samples alone would be biased), and
// n_L = 0 is BSDF sampling alone. Every candidate
// is an unbiased estimator and the pilot's samples are independent of the ones the estimate
// uses, so the choice changes the variance, never the expectation. Ties (a grid the light does
// not reach) keep the scene's split (n_L, n_B) on the compensated table, the strategy's
// behaviour without a pilot. The estimate itself keeps the power heuristic weights.
// Shared pilot (Integrator::choose_splits, session 5): the pilot belongs to a cell, not a grid.
// A grid's key is its light, budget, material parameters and the octahedral cells of its middle
// vertex's tangent (surface: normal) and view direction, plus, for lights not at infinity, the
// cell of its position (direction from the camera, log distance). The first grid of a cell runs
// the cell's pilot once (std::call_once), from the key alone: the material without per-vertex
// tint at the cells' centre directions and position, so every grid of the cell gets the same
// split whichever grid, thread or bucket asks first. Its samples are seeded by the key and are
// independent of any estimate's, so the estimate stays unbiased; the cell only decides which
// vertices the pilot's second moments describe.
// Thread-safety: a MisAllocator is a value used by one thread; SharedPilots may be used from any
// number of threads.
#pragma once

#include "lights/light.h"

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

namespace tress {

/// One split of a light's n = light_samples + bsdf_samples samples per vertex.
struct MisAllocation {
    int light_samples = 0;
    int bsdf_samples = 0;
    LightTable table = LightTable::mis_compensated;  ///< always full when bsdf_samples == 0
    bool operator==(const MisAllocation&) const = default;
};
/// "8L+8B compensated", for logs and test messages.
std::string to_string(const MisAllocation& a);

/// Accumulates pilot samples of one grid and light and picks the split of smallest second moment.
class MisAllocator {
public:
    /// Fractions of n given to BSDF samples: light samples alone, the equal split, BSDF samples
    /// alone. Finer splits (1/16 ... 15/16) were measured and lost: the
    /// mixture model ignores the stratification of each technique's Sobol points, which favours
    /// giving all samples to one technique, and a 64-sample pilot cannot rank splits that close
    /// (docs/benchmarks.md, "Accuracy against time").
    static constexpr std::array<float, 3> k_bsdf_fractions{0.0f, 0.5f, 1.0f};
    static constexpr int k_max_candidates = int(k_bsdf_fractions.size()) + 1;  // + the scene's

    /// n_light, n_bsdf: the budget as the scene sets it (the equal split the tie falls back to).
    MisAllocator(int n_light, int n_bsdf);

    /// One pilot sample drawn from q_0 = (pdf_light_full + pdf_bsdf) / 2: g = luminance(f L) cos
    /// (>= 0, unshadowed), and the densities per solid angle of the light's full table, of its
    /// compensated table (equal to the full one for lights without one) and of the BSDF sampler.
    void add(float g, float pdf_light_full, float pdf_light_compensated, float pdf_bsdf);

    /// The candidate of smallest estimated second moment (the equal split on ties).
    MisAllocation best() const;
    /// The estimated second moment of candidate `a` (infinity when a pilot sample has g > 0
    /// where a's mixture density is 0), for tests.
    double second_moment(const MisAllocation& a) const;
    int candidates() const { return m_count; }
    const MisAllocation& candidate(int i) const { return m_candidates[i]; }
    int pilot_samples() const { return m_samples; }

private:
    std::array<MisAllocation, k_max_candidates> m_candidates{};
    std::array<double, k_max_candidates> m_moment{};
    int m_count = 0, m_default = 0, m_samples = 0;
};

/// The cell (0 ... bins^2 - 1) of direction d on a bins x bins octahedral map (Engelhardt and
/// Dachsbacher 2008); a zero or non-finite d falls in cell 0.
uint32_t octahedral_cell(const Vec3f& d, int bins);
/// The unit direction at the centre of an octahedral_cell().
Vec3f octahedral_cell_centre(uint32_t cell, int bins);

/// What a shared pilot is a function of (Integrator::choose_splits fills it): the light, the
/// budget, the material's parameters as bit patterns (so NaN keys compare equal), the cells of
/// the frame (hair tangent or surface normal) and view directions and, for lights not at
/// infinity, the position's cell (octahedral cell of the direction from the camera, octave).
struct PilotKey {
    static constexpr int k_material_words = 19;  ///< HairParams' floats (the integrator asserts it)
    int light = 0, n_light = 0, n_bsdf = 0, kind = 0;
    std::array<uint32_t, k_material_words> material{};
    uint32_t frame = 0, view = 0, position = 0;
    int32_t depth = 0;
    bool operator==(const PilotKey&) const = default;
    /// A well-mixed hash of every field (also the pilot's sample-stream id).
    uint64_t hash() const;
};

/// The shared pilots of one render: for each key, the split run(key) returns, computed once, by
/// the first caller, and then returned to every caller.
class SharedPilots {
public:
    SharedPilots();
    ~SharedPilots();
    SharedPilots(const SharedPilots&) = delete;
    SharedPilots& operator=(const SharedPilots&) = delete;

    /// The key's split; run(key) must be a function of the key alone (then the result does not
    /// depend on which caller or thread came first).
    template <typename Run>
    MisAllocation get(const PilotKey& key, Run&& run) {
        const Slot s = slot(key);
        std::call_once(*s.once, [&] { *s.split = run(key); });
        return *s.split;
    }
    /// Keys seen so far (for tests).
    size_t size() const;

private:
    struct Slot {
        std::once_flag* once;
        MisAllocation* split;
    };
    /// The key's entry, created on first use (a sharded map under mutexes; stable addresses).
    Slot slot(const PilotKey& key);
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace tress
