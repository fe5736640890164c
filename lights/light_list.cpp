#include "lights/light_list.h"

#include "reyes/util/stats.h"

#include <algorithm>

namespace tress {

namespace {
const stats::Counter s_lists("lights/light lists built");
const stats::Counter s_lights("lights/lights in lists");
}  // namespace

LightList::LightList(std::vector<std::unique_ptr<Light>> lights) : m_lights(std::move(lights)) {
    for (const auto& l : m_lights)
        if (!m_environment && l->kind() == LightKind::environment)
            m_environment = static_cast<const EnvironmentLight*>(l.get());
    s_lists.add();
    s_lights.add(size());
}

void LightList::reachable(const Bounds3f& b, std::vector<int>& out) const {
    for (int i = 0; i < size(); ++i)
        if (m_lights[i]->can_reach(b)) out.push_back(i);
}

bool LightSelector::prepare(const LightList& lights, const Vec3f& p,
                            std::span<const int> candidates) {
    for (int i : m_index) m_pmf[i] = 0.0f;
    if (m_single >= 0) m_pmf[m_single] = 0.0f;
    m_index.clear();
    m_cdf.clear();
    m_single = -1;
    m_pmf.resize(lights.size(), 0.0f);
    const int n = candidates.empty() ? lights.size() : static_cast<int>(candidates.size());
    const auto index_of = [&](int k) { return candidates.empty() ? k : candidates[k]; };
    if (n == 1) {
        const int i = index_of(0);
        if (!(lights.light(i).importance(p) > 0.0f)) return false;
        m_single = i;
        m_pmf[i] = 1.0f;
        return true;
    }
    double total = 0.0;
    for (int k = 0; k < n; ++k) {
        const int i = index_of(k);
        const float w = lights.light(i).importance(p);
        if (!(w > 0.0f)) continue;
        m_index.push_back(i);
        total += w;
        m_cdf.push_back(static_cast<float>(total));
        m_pmf[i] = w;
    }
    if (m_index.empty()) return false;
    const float inv = static_cast<float>(1.0 / total);
    for (size_t k = 0; k < m_index.size(); ++k) {
        m_cdf[k] *= inv;
        m_pmf[m_index[k]] *= inv;
    }
    m_cdf.back() = 1.0f;
    return true;
}

int LightSelector::choose(float u, float& pmf, float* u_remapped) const {
    if (m_single >= 0) {
        pmf = 1.0f;
        if (u_remapped) *u_remapped = u;
        return m_single;
    }
    if (m_index.empty()) {
        pmf = 0.0f;
        return -1;
    }
    const size_t k = std::min<size_t>(
        std::upper_bound(m_cdf.begin(), m_cdf.end(), u) - m_cdf.begin(), m_cdf.size() - 1);
    const float lo = k == 0 ? 0.0f : m_cdf[k - 1];
    const float width = m_cdf[k] - lo;
    pmf = m_pmf[m_index[k]];
    if (u_remapped)
        *u_remapped = width > 0.0f ? std::clamp((u - lo) / width, 0.0f, k_one_minus_epsilon) : 0.0f;
    return m_index[k];
}

float LightSelector::pmf(int index) const {
    return index >= 0 && index < static_cast<int>(m_pmf.size()) ? m_pmf[index] : 0.0f;
}

}  // namespace tress
