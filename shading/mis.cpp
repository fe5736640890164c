// The pilot-driven split of the `mis` strategy's samples and the pilots shared between grids
// (shading/mis.h has the derivation).
#include "shading/mis.h"

#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace tress {

std::string to_string(const MisAllocation& a) {
    return fmt::format("{}L+{}B {}", a.light_samples, a.bsdf_samples,
                       a.table == LightTable::full ? "full" : "compensated");
}

MisAllocator::MisAllocator(int n_light, int n_bsdf) {
    const int n = std::max(n_light, 0) + std::max(n_bsdf, 0);
    auto push = [&](MisAllocation a) {
        for (int i = 0; i < m_count; ++i)
            if (m_candidates[i] == a) return i;
        m_candidates[m_count] = a;
        return m_count++;
    };
    // The scene's own split first, so that it wins ties (strict < below).
    m_default = push({n_light, n_bsdf,
                      n_bsdf > 0 && n_light > 0 ? LightTable::mis_compensated : LightTable::full});
    for (const float fraction : k_bsdf_fractions) {
        const int nb = std::clamp(static_cast<int>(std::lround(fraction * float(n))), 0, n);
        // Light samples combined with BSDF samples use the compensated table; alone, the full one.
        push({n - nb, nb, nb > 0 && nb < n ? LightTable::mis_compensated : LightTable::full});
    }
}

void MisAllocator::add(float g, float pdf_full, float pdf_compensated, float pdf_bsdf) {
    ++m_samples;
    const double q0 = 0.5 * (double(pdf_full) + double(pdf_bsdf));
    if (!(g > 0.0f) || !(q0 > 0.0)) return;  // adds zero to every candidate
    const double g2 = double(g) * double(g);
    for (int i = 0; i < m_count; ++i) {
        const MisAllocation& a = m_candidates[i];
        const double n = double(a.light_samples + a.bsdf_samples);
        if (n == 0.0) continue;  // no budget: nothing to choose
        const double pl = a.table == LightTable::full ? pdf_full : pdf_compensated;
        const double q = (a.light_samples * pl + a.bsdf_samples * double(pdf_bsdf)) / n;
        m_moment[i] += q > 0.0 ? g2 / (q * q0) : std::numeric_limits<double>::infinity();
    }
}

double MisAllocator::second_moment(const MisAllocation& a) const {
    for (int i = 0; i < m_count; ++i)
        if (m_candidates[i] == a) return m_samples > 0 ? m_moment[i] / m_samples : 0.0;
    return std::numeric_limits<double>::quiet_NaN();
}

MisAllocation MisAllocator::best() const {
    int best = m_default;
    for (int i = 0; i < m_count; ++i)
        if (m_moment[i] < m_moment[best]) best = i;
    return m_candidates[best];
}

uint32_t octahedral_cell(const Vec3f& d, int bins) {
    const Vec2f p = octahedral(d);
    auto index = [bins](float c) {
        const float f = (c * 0.5f + 0.5f) * float(bins);
        return !(f >= 0.0f) ? 0 : f < float(bins) ? int(f) : bins - 1;  // NaN: 0
    };
    return uint32_t(index(p.y) * bins + index(p.x));
}

Vec3f octahedral_cell_centre(uint32_t cell, int bins) {
    const float x = (float(cell % uint32_t(bins)) + 0.5f) / float(bins);
    const float y = (float(cell / uint32_t(bins)) + 0.5f) / float(bins);
    return from_octahedral(Vec2f(2.0f * x - 1.0f, 2.0f * y - 1.0f));
}

uint64_t PilotKey::hash() const {
    uint64_t h = hash_combine({uint64_t(light), uint64_t(n_light), uint64_t(n_bsdf),
                               uint64_t(kind), frame, view, position, uint64_t(uint32_t(depth))});
    for (const uint32_t m : material) h = mix64(h ^ (m + 0x9e3779b97f4a7c15ull));
    return h;
}

struct SharedPilots::Impl {
    struct Entry {
        std::once_flag once;
        MisAllocation split;
    };
    struct KeyHash {
        size_t operator()(const PilotKey& k) const { return size_t(k.hash()); }
    };
    struct Shard {
        mutable std::mutex mutex;
        std::unordered_map<PilotKey, std::unique_ptr<Entry>, KeyHash> entries;
    };
    static constexpr size_t k_shards = 16;
    std::array<Shard, k_shards> shards;
};

SharedPilots::SharedPilots() : m_impl(std::make_unique<Impl>()) {}
SharedPilots::~SharedPilots() = default;

SharedPilots::Slot SharedPilots::slot(const PilotKey& key) {
    Impl::Shard& shard = m_impl->shards[(key.hash() >> 7) % Impl::k_shards];
    const std::lock_guard<std::mutex> lock(shard.mutex);
    std::unique_ptr<Impl::Entry>& e = shard.entries[key];
    if (!e) e = std::make_unique<Impl::Entry>();
    return {&e->once, &e->split};
}

size_t SharedPilots::size() const {
    size_t n = 0;
    for (const Impl::Shard& shard : m_impl->shards) {
        const std::lock_guard<std::mutex> lock(shard.mutex);
        n += shard.entries.size();
    }
    return n;
}

}  // namespace tress
