// Axis-aligned boxes in 2-D and 3-D. An empty box has min > max.
#pragma once

#include "reyes/util/math.h"

namespace tress {

template <typename V>
struct Bounds {
    static constexpr int k_dims = static_cast<int>(V::length());

    V min{k_infinity};
    V max{-k_infinity};

    Bounds() = default;
    Bounds(const V& a, const V& b) : min(glm::min(a, b)), max(glm::max(a, b)) {}
    explicit Bounds(const V& p) : min(p), max(p) {}

    bool empty() const {
        for (int i = 0; i < k_dims; ++i)
            if (min[i] > max[i]) return true;
        return false;
    }
    void extend(const V& p) {
        min = glm::min(min, p);
        max = glm::max(max, p);
    }
    void extend(const Bounds& b) {
        min = glm::min(min, b.min);
        max = glm::max(max, b.max);
    }
    void pad(float r) {
        min -= V(r);
        max += V(r);
    }
    V diagonal() const { return max - min; }
    V centre() const { return 0.5f * (min + max); }
    bool overlaps(const Bounds& b) const {
        for (int i = 0; i < k_dims; ++i)
            if (max[i] < b.min[i] || min[i] > b.max[i]) return false;
        return true;
    }
    bool contains(const V& p) const {
        for (int i = 0; i < k_dims; ++i)
            if (p[i] < min[i] || p[i] > max[i]) return false;
        return true;
    }
};

using Bounds2f = Bounds<Vec2f>;
using Bounds3f = Bounds<Vec3f>;

}  // namespace tress
