// Catmull-Clark subdivision meshes through OpenSubdiv Bfr: the limit surface of a cube (inside
// the cage, known limit points, smooth across faces), infinitely sharp creases reproducing the
// cage, holes, boundary interpolation, non-quad faces, primvar classes, conservative bounds and
// degenerate input.
#include "reyes/subdiv.h"
#include "surface_test_helpers.h"

#include <gtest/gtest.h>

namespace tress {
namespace {

using test::default_attributes;
using test::dice;

PrimvarData points(const std::vector<Vec3f>& p) {
    PrimvarData d{"P", Interp::vertex, 3, {}};
    for (const Vec3f& q : p) d.values.insert(d.values.end(), {q.x, q.y, q.z});
    return d;
}

struct Mesh {
    std::vector<Vec3f> P;
    std::vector<int> nverts, indices;
};

// A cube [-1,1]^3 whose faces are wound so that cross(b - a, c - a) points outwards.
Mesh cube() {
    Mesh m;
    for (int k = 0; k < 8; ++k)
        m.P.push_back(Vec3f(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1));
    m.indices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
    m.nverts.assign(6, 4);
    return m;
}

std::vector<std::unique_ptr<Primitive>> build(const Mesh& m, const SubdivTags& tags,
                                              PrimvarList extra = {}, std::string* err = nullptr) {
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    extra.insert(extra.begin(), points(m.P));
    make_subdivision_mesh(default_attributes(), 3, m.nverts, m.indices, tags, extra, out, &error);
    if (err)
        *err = error;
    else
        EXPECT_EQ(error, "");
    return out;
}

// Checks positions and normals agree wherever two grids' boundary vertices coincide, and that
// every boundary vertex has a partner (a closed surface). Returns the number of matches.
int expect_watertight_and_smooth(const std::vector<Grid>& grids, float normal_dot) {
    struct V {
        Vec3f p, n;
        size_t grid;
    };
    std::vector<V> boundary;
    for (size_t g = 0; g < grids.size(); ++g)
        for (int j = 0; j < grids[g].nv; ++j)
            for (int i = 0; i < grids[g].nu; ++i)
                if (i == 0 || j == 0 || i == grids[g].nu - 1 || j == grids[g].nv - 1) {
                    const int k = grids[g].index(i, j);
                    boundary.push_back({grids[g].P[k], grids[g].N[k], g});
                }
    int matched = 0;
    for (const V& a : boundary) {
        float best = 1e9f;
        const V* partner = nullptr;
        for (const V& b : boundary)
            if (b.grid != a.grid && glm::length(b.p - a.p) < best) {
                best = glm::length(b.p - a.p);
                partner = &b;
            }
        EXPECT_LT(best, 1e-5f) << "unmatched boundary vertex";
        if (partner && best < 1e-5f) {
            EXPECT_GT(glm::dot(a.n, partner->n), normal_dot);
            ++matched;
        }
    }
    return matched;
}

TEST(Subdiv, CubeLimitSurfaceIsInsideTheCageSmoothAndOutward) {
    const auto prims = build(cube(), SubdivTags());
    ASSERT_EQ(prims.size(), 6u);
    std::vector<Grid> grids;
    for (const auto& p : prims) grids.push_back(dice(*p, 12, 12));
    for (const Grid& g : grids)
        for (int k = 0; k < g.vertex_count(); ++k) {
            const float m = max_component(glm::abs(g.P[k]));
            EXPECT_LT(m, 1.0f);   // strictly inside the cage
            EXPECT_GT(m, 0.45f);  // and not collapsed
            EXPECT_NEAR(glm::length(g.N[k]), 1.0f, 1e-5f);
            EXPECT_GT(glm::dot(g.N[k], glm::normalize(g.P[k])), 0.5f);  // outward
        }
    // Limit of a valence-3 corner: (n^2 v + 4 sum(edge neighbours) + sum(face opposites)) /
    // (n (n + 5)) = (9 + 4 - 1) / 24 = 1/2 of the cage corner.
    for (const Grid& g : grids)
        for (int k : {g.index(0, 0), g.index(g.nu - 1, 0), g.index(0, g.nv - 1),
                      g.index(g.nu - 1, g.nv - 1)})
            EXPECT_LT(glm::length(glm::abs(g.P[k]) - Vec3f(0.5f)), 1e-5f);
    // A face centre is the limit of a regular vertex after one step: (16 F + 4 sum(edge points)
    // + sum(corner vertex points)) / 36 with F = 1, edge points 3/4 and corner points 5/9
    // along the face's axis: (16 + 12 + 20/9) / 36 = 68/81.
    for (const Grid& g : grids) {
        const Vec3f c = g.P[g.index(6, 6)];
        EXPECT_NEAR(max_component(glm::abs(c)), 68.0f / 81.0f, 1e-5f);
    }
    // G1 across face boundaries (including the extraordinary corners), and watertight.
    EXPECT_EQ(expect_watertight_and_smooth(grids, 0.9999f), 6 * 4 * 12);
}

TEST(Subdiv, InfinitelySharpCreasesReproduceTheCage) {
    // RIB tags: the 12 edges as 6 crease chains (bottom loop, top loop, 4 verticals) with
    // sharpness 10 (infinite), and the 8 corners.
    const std::vector<std::string> tags2 = {"crease", "crease", "crease", "crease",
                                            "crease", "crease", "corner"};
    const std::vector<int> nargs2 = {5, 1, 5, 1, 2, 1, 2, 1, 2, 1, 2, 1, 8, 1};
    const std::vector<int> ints2 = {0, 1, 3, 2, 0, 4, 5, 7, 6, 4, 0, 4, 1, 5, 3, 7, 2, 6,
                                    0, 1, 2, 3, 4, 5, 6, 7};
    SubdivTags t;
    std::string error;
    ASSERT_TRUE(parse_subdiv_tags(tags2, nargs2, ints2, {10, 10, 10, 10, 10, 10, 10}, t, &error,
                                  nullptr))
        << error;
    EXPECT_EQ(t.creases.size(), 6u);
    EXPECT_EQ(t.corners.size(), 8u);
    const auto prims = build(cube(), t);
    ASSERT_EQ(prims.size(), 6u);
    for (const auto& p : prims) {
        const Grid g = dice(*p, 8, 8);
        for (int k = 0; k < g.vertex_count(); ++k)
            EXPECT_NEAR(max_component(glm::abs(g.P[k])), 1.0f, 1e-5f);  // on the cage faces
        // The v = 0 edge lies on a cage edge: two coordinates are +-1.
        for (int i = 0; i < g.nu; ++i) {
            const Vec3f a = glm::abs(g.P[g.index(i, 0)]);
            const int on = (std::abs(a.x - 1) < 1e-5f) + (std::abs(a.y - 1) < 1e-5f) +
                           (std::abs(a.z - 1) < 1e-5f);
            EXPECT_GE(on, 2);
        }
        // Uniform spacing along the crease: a straight edge between the two corners.
        const Vec3f e0 = g.P[g.index(0, 0)], e1 = g.P[g.index(8, 0)];
        EXPECT_NEAR(glm::length(e1 - e0), 2.0f, 1e-5f);
        EXPECT_NEAR(test::grid_area(dice(*p, 16, 16)), 4.0, 1e-4);
    }
    // A semi-sharp crease lies between the smooth and the sharp surfaces.
    SubdivTags semi;
    semi.creases.push_back({{0, 1}, 1.0f});
    const auto soft = build(cube(), SubdivTags());
    const auto mid = build(cube(), semi);
    // Distance from the creased cage edge's midpoint to the nearest diced limit point.
    auto nearest = [](const std::vector<std::unique_ptr<Primitive>>& ps, Vec3f q) {
        float best = 1e9f;
        for (const auto& p : ps) {
            const Grid g = dice(*p, 32, 32);
            for (const Vec3f& x : g.P) best = std::min(best, glm::length(x - q));
        }
        return best;
    };
    const float d_soft = nearest(soft, Vec3f(0, -1, -1));
    const float d_mid = nearest(mid, Vec3f(0, -1, -1));
    EXPECT_LT(d_mid, d_soft * 0.8f);
    EXPECT_GT(d_mid, 0.01f);
}

TEST(Subdiv, HolesRemoveFacesAndLeaveOthersUnchanged) {
    SubdivTags t;
    t.holes = {0, 3};
    const auto holed = build(cube(), t);
    const auto full = build(cube(), SubdivTags());
    ASSERT_EQ(holed.size(), 4u);
    // The remaining faces are the same limit surface as without holes (faces 1, 2, 4, 5).
    const int faces[] = {1, 2, 4, 5};
    for (int i = 0; i < 4; ++i) {
        const Grid a = dice(*holed[i], 6, 6), b = dice(*full[faces[i]], 6, 6);
        for (int k = 0; k < a.vertex_count(); ++k) EXPECT_LT(glm::length(a.P[k] - b.P[k]), 1e-6f);
    }
    SubdivTags bad;
    bad.holes = {42, -1};  // out of range: ignored
    EXPECT_EQ(build(cube(), bad).size(), 6u);
}

Mesh grid_mesh(int n) {
    Mesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) m.P.push_back(Vec3f(i, j, 0.2f * ((i + j) % 2)));
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const int a = j * (n + 1) + i;
            m.indices.insert(m.indices.end(), {a, a + 1, a + n + 2, a + n + 1});
            m.nverts.push_back(4);
        }
    return m;
}

TEST(Subdiv, BoundaryInterpolation) {
    const Mesh m = grid_mesh(3);
    EXPECT_EQ(build(m, SubdivTags()).size(), 1u);  // only the interior face has a limit
    SubdivTags t;
    std::string error;
    ASSERT_TRUE(parse_subdiv_tags({"interpolateboundary"}, {0, 0}, {}, {}, t, &error, nullptr));
    EXPECT_EQ(t.boundary, SubdivTags::Boundary::edge_and_corner);
    const auto prims = build(m, t);
    ASSERT_EQ(prims.size(), 9u);
    // Edge-and-corner: the limit passes through the cage's corner vertices.
    const Grid g = dice(*prims[0], 4, 4);
    EXPECT_LT(glm::length(g.P[0] - m.P[0]), 1e-5f);
    const Grid h = dice(*prims[8], 4, 4);
    EXPECT_LT(glm::length(h.P[h.index(4, 4)] - m.P[15]), 1e-5f);
}

TEST(Subdiv, NonQuadFacesBecomeSubFacePieces) {
    // A closed pyramid: square base, four triangles; plus a pentagon-capped prism elsewhere.
    Mesh m;
    m.P = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, {0, 0, 1.5f}};
    m.nverts = {4, 3, 3, 3, 3};
    m.indices = {0, 3, 2, 1, 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4};
    const auto prims = build(m, SubdivTags());
    ASSERT_EQ(prims.size(), 1u + 4u * 3u);
    std::vector<Grid> grids;
    // The quad's edges are diced at twice the rate of the half-edges of the triangles' sub-faces
    // so that boundary vertices coincide.
    for (size_t i = 0; i < prims.size(); ++i) {
        grids.push_back(dice(*prims[i], i == 0 ? 16 : 8, i == 0 ? 16 : 8));
        EXPECT_EQ(test::vertices_outside_bound(*prims[i], 16), 0);
    }
    for (const Grid& g : grids)
        for (int k = 0; k < g.vertex_count(); ++k) {
            EXPECT_TRUE(is_finite(g.P[k]) && is_finite(g.N[k]));
            EXPECT_GT(g.P[k].z, 0.0f);
            EXPECT_LT(g.P[k].z, 1.5f);
            EXPECT_GT(glm::dot(g.N[k], g.P[k] - Vec3f(0, 0, 0.5f)), 0.0f);  // outward
        }
    expect_watertight_and_smooth(grids, 0.999f);
}

TEST(Subdiv, PrimvarClasses) {
    const Mesh m = cube();
    PrimvarList pv;
    PrimvarData px{"px", Interp::vertex, 1, {}}, vx{"vx", Interp::varying, 1, {}};
    for (const Vec3f& p : m.P) {
        px.values.push_back(p.x);
        vx.values.push_back(p.x);
    }
    pv.push_back(px);
    pv.push_back(vx);
    PrimvarData cs{"Cs", Interp::uniform, 3, {}};
    for (int f = 0; f < 6; ++f) cs.values.insert(cs.values.end(), {f / 5.0f, 1, 0});
    pv.push_back(cs);
    std::vector<float> fv;
    for (int i = 0; i < 24; ++i) fv.push_back(float(i));
    pv.push_back({"fv", Interp::facevarying, 1, fv});
    const auto prims = build(m, SubdivTags(), pv);
    ASSERT_EQ(prims.size(), 6u);
    for (int f = 0; f < 6; ++f) {
        const Grid g = dice(*prims[f], 4, 4);
        const GridPrimvar *gp = g.find_primvar("px"), *gv = g.find_primvar("vx"),
                          *gf = g.find_primvar("fv");
        ASSERT_TRUE(gp && gv && gf);
        for (int k = 0; k < g.vertex_count(); ++k) {
            EXPECT_NEAR(gp->values[k], g.P[k].x, 1e-5f);  // vertex: the limit surface
            EXPECT_EQ(g.Cs[k], Color3f(f / 5.0f, 1, 0));   // uniform: per face
            EXPECT_GE(gf->values[k], 4.0f * f - 1e-5f);    // facevarying: this face's values
            EXPECT_LE(gf->values[k], 4.0f * f + 3 + 1e-5f);
        }
        // Varying is linear over the face: the cage values at the corners, the mean inside.
        const int c0 = m.indices[4 * f];
        EXPECT_NEAR(gv->values[g.index(0, 0)], m.P[c0].x, 1e-5f);
        float mean = 0;
        for (int c = 0; c < 4; ++c) mean += 0.25f * m.P[m.indices[4 * f + c]].x;
        EXPECT_NEAR(gv->values[g.index(2, 2)], mean, 1e-5f);
        EXPECT_NEAR(gf->values[g.index(0, 0)], 4.0f * f, 1e-5f);
    }
}

TEST(Subdiv, BoundsContainDicedVerticesUnderRandomTransforms) {
    Pcg32 rng(21);
    for (int i = 0; i < 6; ++i) {
        const Mat4f xf = test::random_transform(rng, i);
        Mesh m = i % 2 ? cube() : grid_mesh(3);
        for (Vec3f& p : m.P) p = transform_point(xf, p + 0.3f * Vec3f(rng.next_float(), rng.next_float(), rng.next_float()));
        SubdivTags t;
        t.boundary = SubdivTags::Boundary::edge_and_corner;
        if (i == 3) t.creases.push_back({{0, 1, 3}, 2.5f});
        for (const auto& p : build(m, t)) test::expect_bounds_conservative(*p, 400 + i, "subdiv");
    }
}

TEST(Subdiv, InvalidAndDegenerateInput) {
    std::string error;
    Mesh m = cube();
    m.indices[5] = 99;
    EXPECT_TRUE(build(m, SubdivTags(), {}, &error).empty());
    EXPECT_EQ(error, "SubdivisionMesh: vertex index 99 out of range [0, 8)");
    m = cube();
    m.nverts[0] = 2;
    m.indices.erase(m.indices.begin(), m.indices.begin() + 2);
    EXPECT_TRUE(build(m, SubdivTags(), {}, &error).empty());
    EXPECT_EQ(error, "SubdivisionMesh: a face has 2 vertices (at least 3 needed)");
    m = cube();
    m.nverts.pop_back();
    EXPECT_TRUE(build(m, SubdivTags(), {}, &error).empty());
    EXPECT_EQ(error, "SubdivisionMesh: 20 face vertices declared but 24 indices given");
    SubdivTags t;
    EXPECT_FALSE(parse_subdiv_tags({"crease"}, {2}, {0, 1}, {10}, t, &error, nullptr));
    EXPECT_EQ(error, "SubdivisionMesh: 1 tags need 2 or 3 nargs, got 1");
    EXPECT_FALSE(parse_subdiv_tags({"crease"}, {3, 1}, {0, 1}, {10}, t, &error, nullptr));
    std::vector<std::string> warnings;
    EXPECT_TRUE(parse_subdiv_tags({"stitch", "hole"}, {1, 0, 1, 0}, {7, 2}, {}, t, &error,
                                  &warnings));
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_EQ(warnings[0], "SubdivisionMesh: tag \"stitch\" is not supported; ignored");
    EXPECT_EQ(t.holes, std::vector<int>{2});
    // A NaN point removes the faces whose limit it influences, and nothing else is NaN.
    m = cube();
    m.P[7] = Vec3f(NAN);
    const auto some = build(m, SubdivTags(), {}, &error);
    EXPECT_TRUE(some.empty());  // on a cube every vertex influences every face
    EXPECT_NE(error.find("non-finite"), std::string::npos);
    Mesh big = grid_mesh(5);
    SubdivTags ib;
    ib.boundary = SubdivTags::Boundary::edge_and_corner;
    big.P[0] = Vec3f(NAN);
    const auto rest = build(big, ib, {}, &error);
    EXPECT_GT(rest.size(), 20u);
    EXPECT_LT(rest.size(), 25u);
    for (const auto& p : rest) EXPECT_EQ(test::vertices_outside_bound(*p, 4), 0);
    // Non-manifold: three quads sharing one edge, and a vertex shared by two separate fans.
    Mesh nm;
    nm.P = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 0, 1}, {-1, 0, 0}, {-1, 0, 1}, {0, 1, 0}, {0, 1, 1}};
    nm.nverts = {4, 4, 4};
    nm.indices = {0, 2, 3, 1, 0, 1, 5, 4, 0, 6, 7, 1};
    const auto nmp = build(nm, ib, {}, &error);
    EXPECT_FALSE(nmp.empty());
    for (const auto& p : nmp) {
        const Grid g = dice(*p, 6, 6);
        for (int k = 0; k < g.vertex_count(); ++k) EXPECT_TRUE(is_finite(g.P[k]) && is_finite(g.N[k]));
    }
    // A collapsed mesh (all points equal) neither crashes nor yields NaN.
    Mesh flat = cube();
    for (Vec3f& p : flat.P) p = Vec3f(1, 2, 3);
    for (const auto& p : build(flat, SubdivTags(), {}, &error)) {
        const Grid g = dice(*p, 3, 3);
        for (int k = 0; k < g.vertex_count(); ++k) EXPECT_TRUE(is_finite(g.P[k]) && is_finite(g.N[k]));
    }
}

}  // namespace
}  // namespace tress
