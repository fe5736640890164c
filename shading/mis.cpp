// The pilot-driven split of the `mis` strategy's samples (shading/mis.h has the derivation).
#include "shading/mis.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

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

}  // namespace tress
