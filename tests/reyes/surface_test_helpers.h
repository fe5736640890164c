// Shared helpers for the surface primitive tests: attribute states, dicing a primitive (and its
// random split pieces), grid areas, and the "every diced vertex lies in the bound" check.
#pragma once

#include "reyes/surface.h"
#include "reyes/util/hash.h"
#include "reyes/util/transform.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

namespace tress::test {

inline std::shared_ptr<const Attributes> default_attributes(bool reverse = false) {
    auto a = std::make_shared<Attributes>();
    a->reverse_orientation = reverse;
    return a;
}

inline const ParametricSurface& as_surface(const Primitive& p) {
    const auto* s = dynamic_cast<const ParametricSurface*>(&p);
    EXPECT_NE(s, nullptr);
    return *s;
}

inline Grid dice(const Primitive& p, int nu, int nv) {
    Grid g;
    DiceContext ctx;
    p.dice(ctx, Vec2i(nu, nv), g);
    return g;
}

/// Sum of the areas of the grid's micropolygons (each split into two triangles), in double.
inline double grid_area(const Grid& g) {
    double a = 0.0;
    for (int j = 0; j + 1 < g.nv; ++j)
        for (int i = 0; i + 1 < g.nu; ++i) {
            const Vec3d p00(g.P[g.index(i, j)]), p10(g.P[g.index(i + 1, j)]);
            const Vec3d p01(g.P[g.index(i, j + 1)]), p11(g.P[g.index(i + 1, j + 1)]);
            a += 0.5 * glm::length(glm::cross(p10 - p00, p11 - p00));
            a += 0.5 * glm::length(glm::cross(p11 - p00, p01 - p00));
        }
    return a;
}

inline double total_area(const std::vector<std::unique_ptr<Primitive>>& prims, int n) {
    double a = 0.0;
    for (const auto& p : prims) a += grid_area(dice(*p, n, n));
    return a;
}

inline bool inside(const Bounds3f& b, const Vec3f& p) {
    return p.x >= b.min.x && p.x <= b.max.x && p.y >= b.min.y && p.y <= b.max.y &&
           p.z >= b.min.z && p.z <= b.max.z;
}

/// Counts diced vertices of `p` outside its bound (and non-finite values anywhere in the grid).
inline int vertices_outside_bound(const Primitive& p, int n) {
    const Bounds3f b = p.bound();
    const Grid g = dice(p, n, n);
    int bad = 0;
    for (int k = 0; k < g.vertex_count(); ++k) {
        if (!inside(b, g.P[k]) || !is_finite(g.P[k]) || !is_finite(g.N[k])) ++bad;
    }
    return bad;
}

/// Checks the bound of `p` and of random split pieces of it (random sub-rectangles).
inline void expect_bounds_conservative(const Primitive& p, uint64_t seed, const std::string& what) {
    EXPECT_EQ(vertices_outside_bound(p, 64), 0) << what;
    const auto* s = dynamic_cast<const ParametricSurface*>(&p);
    if (!s) return;
    Pcg32 rng(seed);
    for (int t = 0; t < 12; ++t) {
        const float u0 = rng.next_float(), u1 = rng.next_float();
        const float v0 = rng.next_float(), v1 = rng.next_float();
        Bounds2f r(Vec2f(glm::mix(s->range().min.x, s->range().max.x, u0),
                         glm::mix(s->range().min.y, s->range().max.y, v0)),
                   Vec2f(glm::mix(s->range().min.x, s->range().max.x, u1),
                         glm::mix(s->range().min.y, s->range().max.y, v1)));
        if (t % 3 == 0) r = Bounds2f(r.min, r.min + 0.05f * (r.max - r.min) + 1e-3f);
        r.max = glm::min(r.max, Vec2f(1.0f));
        const auto piece = s->with_range(r, 1);
        EXPECT_EQ(vertices_outside_bound(*piece, 24), 0) << what << " piece " << t;
    }
}

/// A random rigid-plus-scale transform; every third one flips handedness.
inline Mat4f random_transform(Pcg32& rng, int i) {
    Mat4f m(1.0f);
    m = glm::translate(m, Vec3f(rng.next_float() * 4 - 2, rng.next_float() * 4 - 2,
                                5.0f + rng.next_float() * 5));
    const Vec3f axis = glm::normalize(Vec3f(rng.next_float() - 0.5f, rng.next_float() - 0.5f,
                                            rng.next_float() - 0.5f) +
                                      Vec3f(1e-3f));
    m = glm::rotate(m, rng.next_float() * k_two_pi, axis);
    Vec3f scale(0.5f + rng.next_float() * 2, 0.5f + rng.next_float() * 2,
                0.5f + rng.next_float() * 2);
    if (i % 3 == 2) scale.x = -scale.x;
    return glm::scale(m, scale);
}

}  // namespace tress::test
