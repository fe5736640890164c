// The scene's lights and the per-shading-point choice among them. A light is chosen with
// probability proportional to Light::importance(p) (luminance x estimated subtended solid angle:
// power, distance and orientation in one number), so a light that cannot reach p (behind a
// one-sided emitter, inside a one-sided sphere, black) has probability exactly 0 there and is
// never chosen; one candidate needs no table. Per-grid culling: reachable(bounds) keeps the
// lights whose can_reach() accepts the grid's bound. Thread-safety: LightList is immutable after
// construction; a LightSelector belongs to one thread (reuse it across points: no allocation
// once it has grown).
#pragma once

#include "lights/environment.h"
#include "lights/light.h"

#include <memory>
#include <span>
#include <vector>

namespace tress {

class LightList {
public:
    LightList() = default;
    explicit LightList(std::vector<std::unique_ptr<Light>> lights);

    int size() const { return static_cast<int>(m_lights.size()); }
    bool empty() const { return m_lights.empty(); }
    const Light& light(int i) const { return *m_lights[i]; }
    /// The first environment light (what camera rays that miss everything see), or null.
    const EnvironmentLight* environment() const { return m_environment; }

    /// Appends to `out` the indices of the lights that may reach some point of b (render space).
    void reachable(const Bounds3f& b, std::vector<int>& out) const;

private:
    std::vector<std::unique_ptr<Light>> m_lights;
    const EnvironmentLight* m_environment = nullptr;
};

/// Chooses one light at a shading point, proportionally to importance.
class LightSelector {
public:
    /// Prepares the choice at p among `candidates` (indices into `lights`; empty = all lights).
    /// Returns false when no candidate can illuminate p.
    bool prepare(const LightList& lights, const Vec3f& p, std::span<const int> candidates = {});

    /// The chosen light's index (-1 if none), its probability, and u rescaled to [0,1) inside
    /// the chosen interval (so one number can drive both the choice and a later decision).
    int choose(float u, float& pmf, float* u_remapped = nullptr) const;
    /// The probability that choose() returns light `index` at the prepared point.
    float pmf(int index) const;

private:
    std::vector<int> m_index;     // candidate light indices with importance > 0
    std::vector<float> m_cdf;     // normalised running sums, last = 1
    std::vector<float> m_pmf;     // by light index
    int m_single = -1;            // the only candidate, when there is one
};

}  // namespace tress
