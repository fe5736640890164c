// Storage-class counts per primitive (RISpec 3.2; research/reyes_rib.md section 2.2) and the
// checker's located messages. Each expected count below is worked out by hand from the rules.
#include "reyes/rib/primvar_counts.h"

#include <gtest/gtest.h>

#include "rib_test_util.h"

namespace tress::rib {
namespace {

using test::Recorder;

// Parses exactly one request.
Request one(std::string_view text) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    EXPECT_TRUE(reader.read_string(text, "c.rib", rec))
        << testing::PrintToString(test::messages(d));
    EXPECT_EQ(rec.requests.size(), 1u);
    return rec.requests.empty() ? Request{} : rec.requests[0];
}

PrimvarCounts counts(std::string_view text, BasisSteps steps = {}) {
    test::Quiet d;
    const std::optional<PrimvarCounts> c = primvar_counts(one(text), steps, d);
    EXPECT_TRUE(c.has_value()) << text << testing::PrintToString(test::messages(d));
    return c.value_or(PrimvarCounts{});
}

std::vector<std::string> check(std::string_view text, BasisSteps steps = {}) {
    test::Quiet d;
    const bool ok = check_primvar_counts(one(text), steps, d);
    EXPECT_EQ(ok, d.error_count() == 0);
    return test::messages(d);
}

// "c.rib:1:<column of needle>", so expected locations are not counted by hand.
std::string at(const std::string& text, std::string_view needle) {
    const size_t pos = text.find(needle);
    EXPECT_NE(pos, std::string::npos) << needle;
    return fmt::format("c.rib:1:{}: ", pos + 1);
}

std::string points(int n) {
    std::string s = "\"P\" [";
    for (int i = 0; i < 3 * n; ++i) s += " 0";
    return s + "]";
}

TEST(PrimvarCounts, LinearCurves) {
    // Nonperiodic: nsegs = nverts - 1, varying = nsegs + 1. Periodic: nsegs = nverts = varying.
    PrimvarCounts c = counts("Curves \"linear\" [3 2] \"nonperiodic\" " + points(5));
    EXPECT_EQ(c.uniform, 2u);
    EXPECT_EQ(c.varying, 5u);
    EXPECT_EQ(c.vertex, 5u);
    EXPECT_EQ(c.constant, 1u);
    c = counts("Curves \"linear\" [3 4] \"periodic\" " + points(7));
    EXPECT_EQ(c.varying, 7u);
    EXPECT_EQ(c.vertex, 7u);
}

TEST(PrimvarCounts, CubicBezierStep3) {
    // nsegs = (nverts - 4) / 3 + 1: 4 -> 1 segment (2 varying), 7 -> 2 (3), 10 -> 3 (4).
    PrimvarCounts c = counts("Curves \"cubic\" [4 7 10] \"nonperiodic\" " + points(21), {3, 3});
    EXPECT_EQ(c.uniform, 3u);
    EXPECT_EQ(c.varying, 2u + 3u + 4u);
    EXPECT_EQ(c.vertex, 21u);
    // Periodic: nsegs = nverts / 3, varying = nsegs.
    c = counts("Curves \"cubic\" [6 3] \"periodic\" " + points(9), {3, 3});
    EXPECT_EQ(c.varying, 2u + 1u);
}

TEST(PrimvarCounts, CubicBsplineStep1) {
    // nsegs = nverts - 3: 4 -> 1 (2 varying), 6 -> 3 (4). Periodic: nsegs = nverts.
    PrimvarCounts c = counts("Curves \"cubic\" [4 6] \"nonperiodic\" " + points(10), {1, 1});
    EXPECT_EQ(c.varying, 6u);
    c = counts("Curves \"cubic\" [4 5] \"periodic\" " + points(9), {1, 1});
    EXPECT_EQ(c.varying, 9u);
    // The u step does not matter for curves.
    EXPECT_EQ(counts("Curves \"cubic\" [4 6] \"nonperiodic\" " + points(10), {3, 1}).varying, 6u);
}

TEST(PrimvarCounts, CurvesMessages) {
    // Two curves of 4 and 7 bezier CVs: 5 varying widths, not 4; uniform ids 2, not 3.
    std::string rib = "Curves \"cubic\" [4 7] \"nonperiodic\" ";
    rib += points(11);
    rib +=
        " \"width\" [1 1 1 1] \"uniform float id\" [1 2 3] \"constantwidth\" 0.1 \"vertex color "
        "Cs\" [";
    for (int i = 0; i < 33; ++i) rib += " 1";
    rib += "]";
    EXPECT_EQ(check(rib, {3, 3}),
              (std::vector<std::string>{
                  at(rib, "\"width\"") + "error: parameter \"width\" (varying float) has 4 values, "
                                         "expected 5 (5 varying elements of 1) [Curves]",
                  at(rib, "\"uniform float id\"") +
                      "error: parameter \"id\" (uniform float) has 3 values, expected 2 (2 "
                      "uniform elements of 1) [Curves]"}));
    EXPECT_EQ(check("Curves \"cubic\" [4 5] \"nonperiodic\" " + points(9), {3, 3}),
              std::vector<std::string>{
                  "c.rib:1:16: error: curve 1 has 5 vertices; a nonperiodic cubic curve with v "
                  "step 3 needs 4 + 3k [Curves]"});
    EXPECT_TRUE(check("Curves \"cubic\" [4 5] \"nonperiodic\" " + points(9), {3, 1}).empty());
    EXPECT_EQ(check("Curves \"cubic\" [4] \"periodic\" " + points(4), {3, 3}),
              std::vector<std::string>{
                  "c.rib:1:16: error: curve 0 has 4 vertices; a periodic cubic curve with v step 3 "
                  "needs a multiple of 3 (at least 3) [Curves]"});
    EXPECT_EQ(check("Curves \"linear\" [1] \"nonperiodic\" " + points(1)),
              std::vector<std::string>{
                  "c.rib:1:17: error: curve 0 has 1 vertices; a nonperiodic linear curve needs at "
                  "least 2 [Curves]"});
    EXPECT_EQ(
        check("Curves \"quadratic\" [4] \"sideways\" " + points(4)),
        (std::vector<std::string>{
            "c.rib:1:8: error: expected \"linear\" or \"cubic\", found \"quadratic\" [Curves]",
            "c.rib:1:24: error: expected \"nonperiodic\" or \"periodic\", found \"sideways\" "
            "[Curves]"}));
    EXPECT_EQ(check("Curves \"linear\" [2] \"nonperiodic\" \"width\" [1 1]"),
              std::vector<std::string>{"c.rib:1:1: error: missing \"P\" (or \"Pw\") [Curves]"});
}

TEST(PrimvarCounts, Polygons) {
    PrimvarCounts c = counts("Polygon " + points(4));
    EXPECT_EQ(c.uniform, 1u);
    EXPECT_EQ(c.varying, 4u);
    EXPECT_EQ(c.facevarying, 4u);
    const std::string poly =
        "Polygon " + points(4) + " \"Cs\" [1 0 0 1 0 0 1 0 0] \"N\" [0 0 1 0 0 1 0 0 1 0 0 1]";
    EXPECT_EQ(check(poly), std::vector<std::string>{
                               at(poly, "\"Cs\"") +
                               "error: parameter \"Cs\" (varying color) has 9 values, expected 12 "
                               "(4 varying elements of 3) [Polygon]"});
    EXPECT_EQ(check("Polygon \"P\" [0 0 0 1 1 1]"),
              std::vector<std::string>{
                  "c.rib:1:1: error: a polygon needs at least 3 vertices, given 2 [Polygon]"});
    c = counts("GeneralPolygon [4 3] " + points(7));
    EXPECT_EQ(c.varying, 7u);
    EXPECT_EQ(c.uniform, 1u);
}

TEST(PrimvarCounts, PointsPolygons) {
    // Two triangles sharing an edge over 4 points: 2 faces, 4 points, 6 face corners.
    PrimvarCounts c = counts("PointsPolygons [3 3] [0 1 2 2 1 3] " + points(4));
    EXPECT_EQ(c.uniform, 2u);
    EXPECT_EQ(c.varying, 4u);
    EXPECT_EQ(c.vertex, 4u);
    EXPECT_EQ(c.facevarying, 6u);
    EXPECT_EQ(c.facevertex, 6u);
    EXPECT_TRUE(check("PointsPolygons [3 3] [0 1 2 2 1 3] " + points(4) +
                      " \"facevarying float[2] st\" [0 0 1 0 0 1 0 1 1 0 1 1] \"uniform color Cs\" "
                      "[1 0 0 0 1 0]")
                    .empty());
    EXPECT_EQ(check("PointsPolygons [3 3] [0 1 2 2 1] " + points(4)),
              std::vector<std::string>{
                  "c.rib:1:22: error: the faces use 6 vertex indices but 5 are given "
                  "[PointsPolygons]"});
    // An index past the end of P: P is too short for the points the faces use.
    EXPECT_EQ(check("PointsPolygons [3] [0 1 5] " + points(3)),
              std::vector<std::string>{
                  "c.rib:1:28: error: parameter \"P\" (vertex point) has 9 values, expected 18 (6 "
                  "vertex elements of 3) [PointsPolygons]"});
    EXPECT_EQ(check("PointsPolygons [3 2] [0 1 2 0 1] " + points(3)),
              std::vector<std::string>{
                  "c.rib:1:16: error: nvertices holds 2 at position 1; the least allowed is 3 "
                  "[PointsPolygons]"});
    c = counts("PointsGeneralPolygons [2 1] [4 3 3] [0 1 2 3 4 5 6 0 1 2] " + points(7));
    EXPECT_EQ(c.uniform, 2u);
    EXPECT_EQ(c.vertex, 7u);
    EXPECT_EQ(c.facevarying, 10u);
}

TEST(PrimvarCounts, SubdivisionMesh) {
    PrimvarCounts c =
        counts("SubdivisionMesh \"catmull-clark\" [4 4] [0 1 4 3 1 2 5 4] " + points(6));
    EXPECT_EQ(c.uniform, 2u);
    EXPECT_EQ(c.vertex, 6u);
    EXPECT_EQ(c.facevarying, 8u);
    EXPECT_TRUE(check("SubdivisionMesh \"catmull-clark\" [4] [0 1 2 3] [\"crease\" "
                      "\"interpolateboundary\"] [2 1 0 0] [0 1] [10] " +
                      points(4))
                    .empty());
    EXPECT_EQ(
        check("SubdivisionMesh \"catmull-clark\" [4] [0 1 2 3] [\"crease\"] [2 1] [0] [] " +
              points(4)),
        (std::vector<std::string>{
            "c.rib:1:64: error: nargs call for 2 integer arguments, given 1 [SubdivisionMesh]",
            "c.rib:1:68: error: nargs call for 1 float arguments, given 0 [SubdivisionMesh]"}));
    EXPECT_EQ(check("SubdivisionMesh \"loop\" [3] [0 1 2] [\"corner\"] [1] [0] [] " + points(3)),
              std::vector<std::string>{
                  "c.rib:1:47: error: 1 tags need 2 nargs values, given 1 [SubdivisionMesh]"});
    EXPECT_EQ(check("SubdivisionMesh \"loop\" [3] [0 1 2] [\"corner\"] " + points(3)),
              std::vector<std::string>{
                  "c.rib:1:36: error: tags need the nargs, intargs and floatargs arrays after them "
                  "[SubdivisionMesh]"});
    const std::string mesh =
        "SubdivisionMesh \"loop\" [3] [0 1 2] " + points(3) + " \"Cs\" [1 1 1]";
    EXPECT_EQ(check(mesh),
              std::vector<std::string>{
                  at(mesh, "\"Cs\"") +
                  "error: parameter \"Cs\" (varying color) has 3 values, expected 9 (3 "
                  "varying elements of 3) [SubdivisionMesh]"});
}

TEST(PrimvarCounts, Patches) {
    PrimvarCounts c = counts("Patch \"bilinear\" " + points(4));
    EXPECT_EQ(c.vertex, 4u);
    EXPECT_EQ(c.varying, 4u);
    c = counts("Patch \"bicubic\" " + points(16));
    EXPECT_EQ(c.vertex, 16u);
    EXPECT_EQ(c.varying, 4u);
    EXPECT_EQ(
        check("Patch \"bicubic\" " + points(4)),
        std::vector<std::string>{
            "c.rib:1:17: error: parameter \"P\" (vertex point) has 12 values, expected 48 (16 "
            "vertex elements of 3) [Patch]"});
    // Bicubic patch mesh 7 x 4 with bezier steps: 2 x 1 patches, 3 x 2 varying corners.
    c = counts("PatchMesh \"bicubic\" 7 \"nonperiodic\" 4 \"nonperiodic\" " + points(28), {3, 3});
    EXPECT_EQ(c.uniform, 2u);
    EXPECT_EQ(c.varying, 6u);
    EXPECT_EQ(c.vertex, 28u);
    // Periodic in u with b-spline steps: 5 patches around, 2 along; varying 5 x 3.
    c = counts("PatchMesh \"bicubic\" 5 \"periodic\" 5 \"nonperiodic\" " + points(25), {1, 1});
    EXPECT_EQ(c.uniform, 10u);
    EXPECT_EQ(c.varying, 15u);
    // Bilinear 3 x 2: 2 x 1 patches, varying = vertex = 6.
    c = counts("PatchMesh \"bilinear\" 3 \"nonperiodic\" 2 \"nonperiodic\" " + points(6));
    EXPECT_EQ(c.uniform, 2u);
    EXPECT_EQ(c.varying, 6u);
    EXPECT_EQ(
        check("PatchMesh \"bicubic\" 5 \"nonperiodic\" 4 \"nonperiodic\" " + points(20), {3, 3}),
        std::vector<std::string>{
            "c.rib:1:1: error: nu = 5 does not fit a nonperiodic bicubic patch mesh with u step "
            "3 [PatchMesh]"});
    // NuPatch 4 x 4, order 4: one patch (uniform 1), varying 2 x 2.
    c = counts("NuPatch 4 4 [0 0 0 0 1 1 1 1] 0 1 4 4 [0 0 0 0 1 1 1 1] 0 1 " + points(16));
    EXPECT_EQ(c.uniform, 1u);
    EXPECT_EQ(c.varying, 4u);
    EXPECT_EQ(c.vertex, 16u);
    EXPECT_EQ(check("NuPatch 4 4 [0 0 0 0 1 1 1] 0 1 4 4 [0 0 0 0 1 1 1 1] 0 1 " + points(16)),
              std::vector<std::string>{
                  "c.rib:1:13: error: uknot needs nu + uorder = 8 values, given 7 [NuPatch]"});
}

TEST(PrimvarCounts, QuadricsAndPoints) {
    for (const char* q :
         {"Sphere 1 -1 1 360", "Cone 1 1 360", "Cylinder 1 0 1 360", "Disk 0 1 360",
          "Paraboloid 1 0 1 360", "Hyperboloid 1 0 0 1 1 1 360", "Torus 1 0.25 0 360 360"}) {
        const PrimvarCounts c = counts(q);
        EXPECT_EQ(c.uniform, 1u) << q;
        EXPECT_EQ(c.varying, 4u) << q;
        EXPECT_EQ(c.vertex, 4u) << q;
        EXPECT_TRUE(check(std::string(q) + " \"Cs\" [1 0 0 0 1 0 0 0 1 1 1 1] \"Kd\" 0.5").empty());
    }
    EXPECT_EQ(
        check("Sphere 1 -1 1 360 \"Cs\" [1 0 0]"),
        std::vector<std::string>{
            "c.rib:1:19: error: parameter \"Cs\" (varying color) has 3 values, expected 12 (4 "
            "varying elements of 3) [Sphere]"});
    const PrimvarCounts c = counts("Points " + points(5));
    EXPECT_EQ(c.varying, 5u);
    EXPECT_EQ(c.uniform, 1u);
    const std::string pts =
        "Points " + points(5) + " \"width\" [1 1 1 1 1] \"constantwidth\" [1 2]";
    EXPECT_EQ(check(pts), std::vector<std::string>{
                              at(pts, "\"constantwidth\"") +
                              "error: parameter \"constantwidth\" (constant float) has 2 values, "
                              "expected 1 (1 constant element of 1) [Points]"});
}

TEST(PrimvarCounts, NonPrimitivesAreNotChecked) {
    EXPECT_FALSE(is_primitive_request("Surface"));
    EXPECT_TRUE(is_primitive_request("Curves"));
    EXPECT_TRUE(check("Surface \"plastic\" \"Kd\" [1 2 3 4]").empty());
}

}  // namespace
}  // namespace tress::rib
