// Polygons: triangulation of convex, concave and holed polygons covers exactly the polygon
// (area and point coverage), winding follows the input, primvar classes, degenerate input.
#include "reyes/patches.h"
#include "reyes/polygons.h"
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

std::vector<int> iota_indices(int n) {
    std::vector<int> v(n);
    for (int i = 0; i < n; ++i) v[i] = i;
    return v;
}

// Number of triangles of the 2-D triangulation covering q.
int coverage(const std::vector<Vec2f>& pts, const std::vector<std::array<int, 3>>& tris, Vec2f q) {
    int n = 0;
    for (const auto& t : tris) {
        const Vec2f a = pts[t[0]], b = pts[t[1]], c = pts[t[2]];
        auto side = [](Vec2f p0, Vec2f p1, Vec2f p) {
            return (p1.x - p0.x) * (p.y - p0.y) - (p1.y - p0.y) * (p.x - p0.x);
        };
        const float s0 = side(a, b, q), s1 = side(b, c, q), s2 = side(c, a, q);
        if ((s0 > 0 && s1 > 0 && s2 > 0) || (s0 < 0 && s1 < 0 && s2 < 0)) ++n;
    }
    return n;
}

bool point_in_loop(const std::vector<Vec2f>& loop, Vec2f q) {
    bool in = false;
    for (size_t i = 0, j = loop.size() - 1; i < loop.size(); j = i++)
        if ((loop[i].y > q.y) != (loop[j].y > q.y) &&
            q.x < (loop[j].x - loop[i].x) * (q.y - loop[i].y) / (loop[j].y - loop[i].y) + loop[i].x)
            in = !in;
    return in;
}

double loop_area(const std::vector<Vec2f>& l) {
    double a = 0;
    for (size_t i = 0; i < l.size(); ++i) {
        const Vec2f p = l[i], q = l[(i + 1) % l.size()];
        a += double(p.x) * q.y - double(q.x) * p.y;
    }
    return std::abs(a) / 2;
}

// Checks that the triangulation covers every interior point once and no exterior/hole point.
void expect_exact_cover(const std::vector<std::vector<Vec2f>>& loops, uint64_t seed) {
    std::vector<std::array<int, 3>> tris;
    ASSERT_TRUE(triangulate_polygon(loops, tris));
    std::vector<Vec2f> pts;
    for (const auto& l : loops) pts.insert(pts.end(), l.begin(), l.end());
    double area = 0;
    for (const auto& t : tris) {
        const Vec2f a = pts[t[0]], b = pts[t[1]], c = pts[t[2]];
        area += 0.5 * std::abs(double(b.x - a.x) * (c.y - a.y) - double(b.y - a.y) * (c.x - a.x));
    }
    double expected = loop_area(loops[0]);
    for (size_t h = 1; h < loops.size(); ++h) expected -= loop_area(loops[h]);
    EXPECT_NEAR(area, expected, 1e-5 * expected);
    Bounds2f box;
    for (const Vec2f& p : loops[0]) box.extend(p);
    Pcg32 rng(seed);
    for (int i = 0; i < 4000; ++i) {
        const Vec2f q = glm::mix(box.min, box.max, Vec2f(rng.next_float(), rng.next_float()));
        bool in = point_in_loop(loops[0], q);
        for (size_t h = 1; h < loops.size(); ++h) in = in && !point_in_loop(loops[h], q);
        EXPECT_EQ(coverage(pts, tris, q), in ? 1 : 0) << q.x << "," << q.y;
    }
}

TEST(Polygons, ConcavePolygonsAreCoveredExactly) {
    // An L shape, a star, a comb with many reflex vertices, given clockwise and counter-clockwise.
    std::vector<Vec2f> l = {{0, 0}, {3, 0}, {3, 1}, {1, 1}, {1, 3}, {0, 3}};
    expect_exact_cover({l}, 1);
    std::reverse(l.begin(), l.end());
    expect_exact_cover({l}, 2);
    std::vector<Vec2f> star;
    for (int i = 0; i < 14; ++i) {
        const float a = i * k_two_pi / 14, r = i % 2 ? 0.4f : 1.0f;
        star.push_back({r * std::cos(a), r * std::sin(a)});
    }
    expect_exact_cover({star}, 3);
    std::vector<Vec2f> comb = {{0, 0}, {10, 0}, {10, 3}};
    for (int i = 9; i >= 0; --i) {
        comb.push_back({i + 0.75f, 3});
        comb.push_back({i + 0.5f, 1});
        comb.push_back({i + 0.25f, 3});
    }
    comb.push_back({0, 3});
    expect_exact_cover({comb}, 4);
}

TEST(Polygons, HolesAreBridgedAndLeftUncovered) {
    const std::vector<Vec2f> outer = {{0, 0}, {10, 0}, {10, 6}, {0, 6}};
    const std::vector<Vec2f> h1 = {{1, 1}, {3, 1}, {3, 5}, {1, 5}};
    const std::vector<Vec2f> h2 = {{5, 2}, {6, 4}, {8, 2}};     // counter-clockwise too
    const std::vector<Vec2f> h3 = {{9, 5}, {9.5f, 5}, {9.5f, 5.5f}, {9, 5.5f}};
    expect_exact_cover({outer, h1}, 5);
    expect_exact_cover({outer, h1, h2, h3}, 6);
    // A hole inside a concave outer loop, whose rightward ray hits a reflex notch first.
    const std::vector<Vec2f> notch = {{0, 0}, {10, 0}, {10, 10}, {4, 5.5f}, {0, 10}};
    const std::vector<Vec2f> h4 = {{1, 2}, {2, 2}, {2, 5}, {1, 5}};
    expect_exact_cover({notch, h4}, 7);
}

TEST(Polygons, GeneralPolygonAreaAndWindingIn3D) {
    // GeneralPolygon in a tilted plane: a square with a square hole, area 16 - 4.
    const Mat4f m = glm::rotate(glm::translate(Mat4f(1.0f), Vec3f(1, 2, 8)), 0.7f,
                                glm::normalize(Vec3f(1, 2, 3)));
    std::vector<Vec3f> p = {{0, 0, 0}, {0, 4, 0}, {4, 4, 0}, {4, 0, 0},  // clockwise from +z
                            {1, 1, 0}, {3, 1, 0}, {3, 3, 0}, {1, 3, 0}};
    for (Vec3f& q : p) q = transform_point(m, q);
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    make_polygons(default_attributes(), 7, {2}, {4, 4}, iota_indices(8), {points(p)}, out, &error);
    EXPECT_EQ(error, "");
    ASSERT_FALSE(out.empty());
    EXPECT_NEAR(test::total_area(out, 8), 12.0, 1e-4);
    // Clockwise seen from +z (object space), so every normal is the mapped -z.
    const Vec3f expected = glm::normalize(transform_vector(m, Vec3f(0, 0, -1)));
    for (const auto& prim : out) {
        const Grid g = dice(*prim, 3, 3);
        for (const Vec3f& n : g.N) EXPECT_GT(glm::dot(n, expected), 0.9999f);
        EXPECT_EQ(test::vertices_outside_bound(*prim, 16), 0);
    }
    // Ids are distinct and stable.
    std::vector<std::unique_ptr<Primitive>> again;
    make_polygons(default_attributes(), 7, {2}, {4, 4}, iota_indices(8), {points(p)}, again,
                  &error);
    ASSERT_EQ(again.size(), out.size());
    for (size_t i = 0; i < out.size(); ++i) {
        EXPECT_EQ(again[i]->id(), out[i]->id());
        if (i) {
            EXPECT_NE(out[i]->id(), out[0]->id());
        }
    }
}

TEST(Polygons, ConvexQuadIsOneBilinearPieceAndPrimvarClassesApply) {
    // PointsPolygons: two quads sharing an edge, and a triangle.
    const std::vector<Vec3f> p = {{0, 0, 5}, {1, 0, 5}, {2, 0, 5}, {0, 1, 5},
                                  {1, 1, 5}, {2, 1, 5}, {1, 2, 5}};
    const std::vector<int> idx = {0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 6};
    PrimvarList pv = {points(p)};
    pv.push_back({"Cs", Interp::uniform, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1}});
    pv.push_back({"s", Interp::vertex, 1, {0, 1, 2, 0, 1, 2, 1}});            // = x
    pv.push_back({"t", Interp::varying, 1, {0, 0, 0, 1, 1, 1, 2}});           // = y
    std::vector<float> fv;
    for (int i = 0; i < 11; ++i) fv.push_back(float(i));
    pv.push_back({"fv", Interp::facevarying, 1, fv});
    pv.push_back({"k", Interp::constant, 1, {42}});
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    make_polygons(default_attributes(), 1, {1, 1, 1}, {4, 4, 3}, idx, pv, out, &error);
    EXPECT_EQ(error, "");
    ASSERT_EQ(out.size(), 3u);  // two quads as one piece each, one triangle
    const Color3f colours[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int f = 0; f < 3; ++f) {
        const Grid g = dice(*out[f], 4, 4);
        const GridPrimvar *s = g.find_primvar("s"), *t = g.find_primvar("t");
        const GridPrimvar *fvp = g.find_primvar("fv"), *k = g.find_primvar("k");
        ASSERT_TRUE(s && t && fvp && k);
        for (int i = 0; i < g.vertex_count(); ++i) {
            EXPECT_EQ(g.Cs[i], colours[f]);
            EXPECT_NEAR(s->values[i], g.P[i].x, 1e-6f);
            EXPECT_NEAR(t->values[i], g.P[i].y, 1e-6f);
            EXPECT_EQ(k->values[i], 42.0f);
            // Facevarying: face-vertex ids of this face only (0..3, 4..7, 8..10).
            const float lo = f * 4.0f, hi = f == 2 ? 10.0f : f * 4.0f + 3.0f;
            EXPECT_GE(fvp->values[i], lo - 1e-5f);
            EXPECT_LE(fvp->values[i], hi + 1e-5f);
        }
        // At each face's first corner (vertex order) facevarying is exactly its first id.
        EXPECT_NEAR(fvp->values[g.index(0, 0)], f * 4.0f, 1e-6f);
    }
    // The shared vertex 1 has facevarying value 1 in face 0 and 4 in face 1.
    const Grid g1 = dice(*out[1], 2, 2);
    EXPECT_EQ(g1.P[g1.index(0, 0)], p[1]);
    EXPECT_EQ(g1.find_primvar("fv")->values[g1.index(0, 0)], 4.0f);
}

TEST(Polygons, InvalidAndDegenerateInput) {
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    const std::vector<Vec3f> tri = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
    make_polygons(default_attributes(), 1, {1}, {3}, {0, 1, 5}, {points(tri)}, out, &error);
    EXPECT_EQ(error, "vertex index 5 out of range [0, 3)");
    EXPECT_TRUE(out.empty());
    make_polygons(default_attributes(), 1, {1}, {4}, {0, 1, 2}, {points(tri)}, out, &error);
    EXPECT_EQ(error, "4 loop vertices declared but 3 indices given");
    make_polygons(default_attributes(), 1, {2}, {3}, {0, 1, 2}, {points(tri)}, out, &error);
    EXPECT_EQ(error, "2 loops declared but 1 vertex counts given");
    make_polygons(default_attributes(), 1, {1}, {3}, {0, 1, 2}, {}, out, &error);
    EXPECT_EQ(error, "polygons need a vertex point P");
    EXPECT_TRUE(out.empty());
    // Collapsed polygons (all points on a line, or one point) add nothing, silently.
    const std::vector<Vec3f> line = {{0, 0, 1}, {1, 1, 1}, {2, 2, 1}, {0, 0, 1}};
    make_polygons(default_attributes(), 1, {1, 1}, {4, 3}, {0, 1, 2, 3, 0, 0, 0},
                  {points(line)}, out, &error);
    EXPECT_EQ(error, "");
    EXPECT_TRUE(out.empty());
    // A NaN point skips its polygon only.
    const std::vector<Vec3f> mixed = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {NAN, 0, 1}};
    make_polygons(default_attributes(), 1, {1, 1}, {3, 3}, {0, 1, 2, 1, 3, 2},
                  {points(mixed)}, out, &error);
    EXPECT_EQ(error, "polygon 1 has non-finite points; skipped");
    ASSERT_EQ(out.size(), 1u);
    const Grid g = dice(*out[0], 4, 4);
    for (int k = 0; k < g.vertex_count(); ++k) {
        EXPECT_TRUE(is_finite(g.P[k]));
        EXPECT_NEAR(glm::length(g.N[k]), 1.0f, 1e-5f);  // the triangle apex too
    }
    // Bowtie (self-intersecting) quads and repeated vertices neither crash nor produce NaN.
    out.clear();
    const std::vector<Vec3f> bow = {{0, 0, 1}, {1, 1, 1}, {1, 0, 1}, {0, 1, 1}, {0, 1, 1}};
    make_polygons(default_attributes(), 1, {1}, {5}, {0, 1, 2, 3, 4}, {points(bow)}, out, &error);
    for (const auto& prim : out) {
        const Grid h = dice(*prim, 3, 3);
        for (int k = 0; k < h.vertex_count(); ++k)
            EXPECT_TRUE(is_finite(h.P[k]) && is_finite(h.N[k]));
    }
}

TEST(Polygons, BoundsContainDicedVerticesUnderRandomTransforms) {
    Pcg32 rng(11);
    for (int i = 0; i < 6; ++i) {
        const Mat4f m = test::random_transform(rng, i);
        std::vector<Vec3f> p;
        for (int k = 0; k < 9; ++k) {
            const float a = k * k_two_pi / 9, r = k % 2 ? 0.5f : 1.5f;
            p.push_back(transform_point(m, Vec3f(r * std::cos(a), r * std::sin(a),
                                                 0.3f * (rng.next_float() - 0.5f))));
        }
        std::vector<std::unique_ptr<Primitive>> out;
        std::string error;
        make_polygons(default_attributes(), 1, {1}, {9}, iota_indices(9), {points(p)}, out,
                      &error);
        ASSERT_FALSE(out.empty());
        for (const auto& prim : out) test::expect_bounds_conservative(*prim, 50 + i, "polygon");
    }
}

}  // namespace
}  // namespace tress
