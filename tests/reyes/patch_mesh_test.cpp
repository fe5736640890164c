// PatchMesh (reyes/patch_mesh.h): a mesh renders bit-identically to the Patch requests it is
// made of (bilinear, bicubic, several patches, periodic wraps against their unrolled meshes),
// a periodic ring covers its analytic area, uniform and varying values land on their patches and
// corners, and malformed requests give located errors.
#include "reyes/patch_mesh.h"

#include <fmt/format.h>

#include <cmath>
#include <functional>

#include "reyes/util/math.h"
#include "support/render_helpers.h"

namespace tress::test {
namespace {

constexpr double k_pixels_per_unit = 100.0;  // ortho_header(200, ...) over [-1, 1]^2

std::shared_ptr<const Attributes> default_attributes_for_test() {
    return std::make_shared<Attributes>();
}

std::string floats(const std::vector<float>& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i ? " " : "", v[i]);
    return s + "]";
}

// A curved nu x nv control net over [-0.9, 0.9]^2 (u fastest), values that print exactly.
std::vector<float> curved_net(int nu, int nv) {
    std::vector<float> p;
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const float x = -0.9f + 1.8f * i / float(nu - 1), y = -0.9f + 1.8f * j / float(nv - 1);
            p.insert(p.end(),
                     {x + 0.05f * std::sin(3.0f * y), y, 0.4f * std::sin(1.3f * i + 0.7f * j)});
        }
    return p;
}

// A colour per element, distinct and in [0, 1].
std::vector<float> colours(int n) {
    std::vector<float> c;
    for (int k = 0; k < n; ++k)
        c.insert(c.end(), {float(k % 3) / 2.0f, float((k / 3) % 3) / 2.0f, float(k % 5) / 4.0f});
    return c;
}

// The 16 (or 4) control points of patch (i, j) of a nu-wide net, patch points start at
// (i*step, j*step).
std::vector<float> sub_net(const std::vector<float>& net, int nu, int i0, int j0, int order,
                           int components = 3) {
    std::vector<float> out;
    for (int b = 0; b < order; ++b)
        for (int a = 0; a < order; ++a)
            for (int c = 0; c < components; ++c)
                out.push_back(net[size_t((j0 + b) * nu + i0 + a) * components + c]);
    return out;
}

std::string scene(const std::string& geometry, int res = 64, const std::string& attrs = "") {
    return ortho_header(res, 2) + "WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n" + attrs +
           "Rotate 25 1 0.5 0\n" + geometry + "WorldEnd\n";
}

void expect_same_image(const std::string& a, const std::string& b) {
    const Image ia = render_rib(a), ib = render_rib(b);
    EXPECT_GT(channel_sum(ia, 3), 100.0) << "the geometry must be in view";
    EXPECT_TRUE(identical(ia, ib));
}

TEST(PatchMesh, OneBilinearPatchEqualsPatch) {
    const std::string p = "\"P\" [-0.8 -0.7 0 0.7 -0.8 0.3 -0.6 0.8 -0.2 0.9 0.6 0.1] \"Cs\" " +
                          floats(colours(4)) + "\n";
    expect_same_image(scene("Patch \"bilinear\" " + p),
                      scene("PatchMesh \"bilinear\" 2 \"nonperiodic\" 2 \"nonperiodic\" " + p));
}

TEST(PatchMesh, OneBicubicPatchEqualsPatchInTheCurrentBasis) {
    for (const char* b :
         {"Basis \"bezier\" 3 \"bezier\" 3\n", "Basis \"catmull-rom\" 1 \"b-spline\" 1\n"}) {
        const std::string p = "\"P\" " + floats(curved_net(4, 4)) + " \"vertex color Cs\" " +
                              floats(colours(16)) + "\n";
        expect_same_image(
            scene("Patch \"bicubic\" " + p, 64, b),
            scene("PatchMesh \"bicubic\" 4 \"nonperiodic\" 4 \"nonperiodic\" " + p, 64, b));
    }
}

TEST(PatchMesh, TwoByTwoBezierMeshEqualsItsFourPatches) {
    // 7 x 7 points, bezier step 3: patch (i, j) uses points 3i..3i+3 x 3j..3j+3, and its vertex
    // colours the same; its varying colours are corners (i..i+1, j..j+1) of a 3 x 3 grid.
    const std::vector<float> net = curved_net(7, 7), vertex_cs = colours(49),
                             varying_cs = colours(9);
    for (bool vertex : {true, false}) {
        std::string patches;
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) {
                const std::vector<float> cs = vertex ? sub_net(vertex_cs, 7, 3 * i, 3 * j, 4)
                                                     : sub_net(varying_cs, 3, i, j, 2);
                patches += "Patch \"bicubic\" \"P\" " + floats(sub_net(net, 7, 3 * i, 3 * j, 4)) +
                           (vertex ? " \"vertex color Cs\" " : " \"varying color Cs\" ") +
                           floats(cs) + "\n";
            }
        const std::string mesh =
            "PatchMesh \"bicubic\" 7 \"nonperiodic\" 7 \"nonperiodic\" \"P\" " + floats(net) +
            (vertex ? " \"vertex color Cs\" " : " \"varying color Cs\" ") +
            floats(vertex ? vertex_cs : varying_cs) + "\n";
        SCOPED_TRACE(vertex ? "vertex Cs" : "varying Cs");
        expect_same_image(scene(patches), scene(mesh));
    }
}

TEST(PatchMesh, PeriodicBilinearRingCoversItsArea) {
    // A ring between two regular 12-gons (circumradii 0.35 and 0.85), seen face on: 12 patches
    // only when u wraps round (the nonperiodic mesh of the same points has 11 and misses 1/12).
    constexpr int n = 12;
    constexpr double r0 = 0.35, r1 = 0.85;
    std::vector<float> p;
    for (double r : {r0, r1})
        for (int i = 0; i < n; ++i) {
            const double phi = 2.0 * k_pi * i / n;
            p.insert(p.end(), {float(r * std::cos(phi)) + 0.013f, float(r * std::sin(phi)), 0.0f});
        }
    const std::string rib = ortho_header(200, 4) +
                            "WorldBegin\nSurface \"constant\"\n"
                            "Translate 0 0 5\nPatchMesh \"bilinear\" 12 \"periodic\" 2 "
                            "\"nonperiodic\" \"P\" " +
                            floats(p) + "\nWorldEnd\n";
    const double expected =
        0.5 * n * std::sin(2.0 * k_pi / n) * (r1 * r1 - r0 * r0) * sqr(k_pixels_per_unit);
    EXPECT_NEAR(channel_sum(render_rib(rib), 3), expected, 0.005 * expected);
}

TEST(PatchMesh, PeriodicBsplineTorusEqualsItsUnrolledMesh) {
    // A torus of 8 x 6 b-spline control points, periodic both ways, against the nonperiodic mesh
    // of 11 x 9 points that repeats the first 3 columns and rows: the same 48 patches, the same
    // vertex colours, and varying colours at the 9 x 7 corners wrapped from the 8 x 6 of the
    // periodic mesh.
    constexpr int nu = 8, nv = 6;
    std::vector<float> p, pu, cs = colours(nu * nv), csu, vary = colours(nu * nv), varyu;
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const float phi = 2.0f * float(k_pi) * i / nu, theta = 2.0f * float(k_pi) * j / nv;
            const float rho = 0.6f + 0.25f * std::cos(theta);
            p.insert(p.end(), {rho * std::cos(phi), rho * std::sin(phi), 0.25f * std::sin(theta)});
        }
    auto unroll = [](const std::vector<float>& in, int w, int h, int uw, int uh) {
        std::vector<float> out;
        for (int j = 0; j < uh; ++j)
            for (int i = 0; i < uw; ++i)
                for (int c = 0; c < 3; ++c) out.push_back(in[size_t((j % h) * w + i % w) * 3 + c]);
        return out;
    };
    pu = unroll(p, nu, nv, nu + 3, nv + 3);
    csu = unroll(cs, nu, nv, nu + 3, nv + 3);
    varyu = unroll(vary, nu, nv, nu + 1, nv + 1);
    const std::string basis = "Basis \"b-spline\" 1 \"b-spline\" 1\n";
    for (bool vertex : {true, false}) {
        const char* cls = vertex ? " \"vertex color Cs\" " : " \"varying color Cs\" ";
        const std::string periodic = "PatchMesh \"bicubic\" 8 \"periodic\" 6 \"periodic\" \"P\" " +
                                     floats(p) + cls + floats(vertex ? cs : vary) + "\n";
        const std::string unrolled =
            "PatchMesh \"bicubic\" 11 \"nonperiodic\" 9 \"nonperiodic\" "
            "\"P\" " +
            floats(pu) + cls + floats(vertex ? csu : varyu) + "\n";
        SCOPED_TRACE(vertex ? "vertex Cs" : "varying Cs");
        expect_same_image(scene(periodic, 64, basis), scene(unrolled, 64, basis));
    }
}

TEST(PatchMesh, HeightsPzPlaceTheNetOnTheUnitSquare) {
    // "Pz" alone: point (i, j) of an nu x nv net sits at (i / (nu - 1), j / (nv - 1), z).
    for (const auto& [request, nu, nv] :
         {std::tuple{std::string("PatchMesh \"bicubic\" 7 \"nonperiodic\" 4 \"nonperiodic\""), 7,
                     4},
          std::tuple{std::string("Patch \"bilinear\""), 2, 2}}) {
        std::vector<float> z, p;
        for (int j = 0; j < nv; ++j)
            for (int i = 0; i < nu; ++i) {
                z.push_back(0.3f * std::sin(1.1f * i + 0.6f * j));
                p.insert(p.end(), {float(i) / float(nu - 1), float(j) / float(nv - 1), z.back()});
            }
        const std::string at = "Translate -0.5 -0.5 0\n";
        SCOPED_TRACE(request);
        expect_same_image(scene(at + request + " \"P\" " + floats(p) + "\n"),
                          scene(at + request + " \"Pz\" " + floats(z) + "\n"));
    }
}

TEST(PatchMesh, LayoutWrapsPeriodicIndices) {
    PatchMeshDesc d;
    d.bicubic = true;
    d.nu = 5, d.nv = 4;
    d.uperiodic = true;
    d.ubasis = d.vbasis = *named_basis("b-spline");
    ASSERT_EQ(patch_mesh_faces(true, 5, 1, true), 5);
    ASSERT_EQ(patch_mesh_faces(true, 4, 1, false), 1);
    const VariableLayout last = patch_mesh_layout(d, 4, 0);
    EXPECT_EQ(last.uniform, 4);
    EXPECT_EQ(last.vertex[0], 4);
    EXPECT_EQ(last.vertex[1], 0);  // wrapped
    EXPECT_EQ(last.vertex[3], 2);
    EXPECT_EQ(last.vertex[15], 3 * 5 + 2);
    // Varying: 5 corners along u (periodic), 2 along v.
    EXPECT_EQ(last.varying, (std::array<int, 4>{4, 0, 9, 5}));
    // Counts that do not fit.
    EXPECT_FALSE(patch_mesh_faces(true, 3, 3, false));
    EXPECT_FALSE(patch_mesh_faces(true, 6, 3, false));
    EXPECT_FALSE(patch_mesh_faces(true, 7, 3, true));
    EXPECT_FALSE(patch_mesh_faces(false, 1, 3, false));
    EXPECT_EQ(patch_mesh_faces(true, 10, 3, false), 3);
    EXPECT_EQ(patch_mesh_faces(false, 3, 3, true), 3);
}

TEST(PatchMesh, FactoryRejectsShapesThatDoNotFit) {
    // The parser checks these first; the factory does not trust its caller.
    PatchMeshDesc d;
    d.bicubic = true;
    d.nu = 5, d.nv = 4;
    d.ubasis = d.vbasis = *named_basis("bezier");
    PrimvarList pv = {{"P", Interp::vertex, 3, std::vector<float>(60, 0.5f)}};
    std::vector<std::unique_ptr<Primitive>> out;
    std::string error;
    uint64_t id = 1;
    auto ids = [&] { return id++; };
    EXPECT_FALSE(make_patch_mesh(default_attributes_for_test(), d, pv, ids, out, &error));
    EXPECT_EQ(error, "nu = 5 does not fit a nonperiodic bicubic patch mesh with u step 3");
    d.nu = 4;
    EXPECT_FALSE(make_patch_mesh(default_attributes_for_test(), d, pv, ids, out, &error));
    EXPECT_EQ(error, "PatchMesh \"bicubic\" 4 x 4 needs 16 vertex points P, got 20");
    EXPECT_TRUE(out.empty());
    pv[0].values.resize(48);
    EXPECT_TRUE(make_patch_mesh(default_attributes_for_test(), d, pv, ids, out, &error));
    EXPECT_EQ(out.size(), 1u);
}

TEST(PatchMesh, UniformColoursLandOnTheirPatches) {
    // A flat 2 x 2 bezier mesh over [-2, 2]^2 (7 x 7 evenly spaced points): patch (i, j) covers
    // x in [-2 + 2i, 2i], y in [-2 + 2j, 2j] and takes uniform colour j * 2 + i.
    std::vector<float> p;
    for (int j = 0; j < 7; ++j)
        for (int i = 0; i < 7; ++i)
            p.insert(p.end(), {-2.0f + 4.0f * i / 6, -2.0f + 4.0f * j / 6, 0});
    const std::vector<float> cs = {1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0};
    const std::string rib = ortho_header(32, 2) +
                            "WorldBegin\nSurface \"constant\"\n"
                            "Translate 0 0 5\nPatchMesh \"bicubic\" 7 \"nonperiodic\" 7 "
                            "\"nonperiodic\" \"P\" " +
                            floats(p) + " \"uniform color Cs\" " + floats(cs) + "\nWorldEnd\n";
    const Image img = render_rib(rib);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            if (x == 15 || x == 16 || y == 15 || y == 16) continue;  // the seams
            // Raster y runs down: the bottom half (y >= 16) is v patch row 0.
            const int k = (y >= 16 ? 0 : 2) + (x >= 16 ? 1 : 0);
            for (int c = 0; c < 3; ++c)
                ASSERT_NEAR(img.at(x, y, c), cs[3 * k + c], 1e-5f) << x << "," << y << " c" << c;
        }
}

TEST(PatchMesh, VaryingColoursSitAtThePatchCorners) {
    // A flat 2 x 1 bezier mesh over [-1, 1]^2 (7 x 4 evenly spaced points, so u and v are linear
    // in x and y): its varying red channel is given at the 3 x 2 patch corners and must
    // interpolate bilinearly within each patch.
    std::vector<float> p;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 7; ++i)
            p.insert(p.end(), {-1.0f + 2.0f * i / 6, -1.0f + 2.0f * j / 3, 0});
    const float red[6] = {0.0f, 1.0f, 0.2f, 0.6f, 0.3f, 0.9f};  // corners (i, j), i fastest
    std::vector<float> cs;
    for (float r : red) cs.insert(cs.end(), {r, 0.0f, 0.0f});
    const std::string rib = ortho_header(32, 2) +
                            "WorldBegin\nSurface \"constant\"\n"
                            "ShadingRate 0.25\nTranslate 0 0 5\nPatchMesh \"bicubic\" 7 "
                            "\"nonperiodic\" 4 \"nonperiodic\" \"P\" " +
                            floats(p) + " \"varying color Cs\" " + floats(cs) + "\nWorldEnd\n";
    const Image img = render_rib(rib);
    double worst = 0.0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            const double sx = -1.0 + (x + 0.5) / 16.0, sy = 1.0 - (y + 0.5) / 16.0;
            // Patch i covers x in [i - 1, i]; its local u is x - (i - 1).
            const int i = sx < 0.0 ? 0 : 1;
            const double u = sx - (i - 1.0), v = (sy + 1.0) / 2.0;
            const double want = (1 - v) * ((1 - u) * red[i] + u * red[i + 1]) +
                                v * ((1 - u) * red[3 + i] + u * red[3 + i + 1]);
            worst = std::max(worst, std::abs(img.at(x, y, 0) - want));
        }
    // Swapped or shifted corners are off by 0.1 or more; shading at the micropolygon vertices
    // and flat sampling in between leave well under that.
    EXPECT_LT(worst, 0.02);
}

TEST(PatchMesh, ShadowsLikeItsPatches) {
    // A curved 2 x 2 bezier mesh between a rect light and a matte floor: the same lit image as
    // its four Patch requests (the occlusion scene holds the same diced triangles), and a real
    // shadow (the floor at raster (31, 24) is in its umbra; with the mesh's transmission off it
    // is lit).
    std::vector<float> net;
    for (int j = 0; j < 7; ++j)
        for (int i = 0; i < 7; ++i)
            net.insert(net.end(),
                       {-0.8f + 0.1f * i, -0.3f + 0.1f * j, 0.05f * std::sin(1.3f * i + 0.7f * j)});
    auto rib = [&](const std::string& geometry, const std::string& attrs) {
        return "Format 48 48 1\nScreenWindow -1 1 -1 1\nProjection \"orthographic\"\n"
               "PixelSamples 2 2\nPixelFilter \"box\" 1 1\nWorldBegin\n"
               "AttributeBegin\nTranslate -1.5 0 1\nScale 0.4 0.4 1\nLight \"PxrRectLight\" "
               "\"key\" \"float intensity\" [250] \"int twoSided\" [1] \"int camera\" [0]\n"
               "AttributeEnd\nAttribute \"tress\" \"int lightsamples\" [8] \"int bsdfsamples\" "
               "[8]\nSurface \"matte\" \"Kd\" [1]\n"
               "Polygon \"P\" [-3 -3 5 3 -3 5 3 3 5 -3 3 5]\nAttributeBegin\n" +
               attrs + "Translate 0 0 3.5\n" + geometry + "AttributeEnd\nWorldEnd\n";
    };
    std::string patches;
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i)
            patches += "Patch \"bicubic\" \"P\" " + floats(sub_net(net, 7, 3 * i, 3 * j, 4)) + "\n";
    const std::string mesh =
        "PatchMesh \"bicubic\" 7 \"nonperiodic\" 7 \"nonperiodic\" \"P\" " + floats(net) + "\n";
    const Image with_mesh = render_rib(rib(mesh, ""));
    EXPECT_TRUE(identical(with_mesh, render_rib(rib(patches, ""))));
    const Image unshadowed =
        render_rib(rib(mesh, "Attribute \"visibility\" \"int transmission\" [0]\n"));
    EXPECT_GT(unshadowed.at(31, 24, 0), 0.05f);
    EXPECT_LT(with_mesh.at(31, 24, 0), 0.01f * unshadowed.at(31, 24, 0));
}

TEST(PatchMesh, MalformedRequestsGiveLocatedErrors) {
    const std::string p16 = " \"P\" " + floats(curved_net(4, 4));
    struct Case {
        std::string request, message;
    };
    const Case cases[] = {
        {"PatchMesh \"bicubix\" 4 \"nonperiodic\" 4 \"nonperiodic\"" + p16,
         "t.rib:2:11: error: expected \"bilinear\" or \"bicubic\", found \"bicubix\" [PatchMesh]"},
        {"PatchMesh \"bicubic\" 4 \"wrap\" 4 \"nonperiodic\"" + p16,
         "t.rib:2:23: error: expected \"nonperiodic\" or \"periodic\", found \"wrap\" [PatchMesh]"},
        {"PatchMesh \"bicubic\" 4 \"nonperiodic\" 4 \"periodik\"" + p16,
         "t.rib:2:39: error: expected \"nonperiodic\" or \"periodic\", found \"periodik\" "
         "[PatchMesh]"},
        {"PatchMesh \"bicubic\" 3 \"nonperiodic\" 4 \"nonperiodic\" \"P\" " +
             floats(std::vector<float>(36, 0.5f)),
         "t.rib:2:1: error: nu = 3 does not fit a nonperiodic bicubic patch mesh with u step 3 "
         "[PatchMesh]"},
        {"PatchMesh \"bicubic\" 4 \"nonperiodic\" 6 \"nonperiodic\" \"P\" " +
             floats(std::vector<float>(72, 0.5f)),
         "t.rib:2:1: error: nv = 6 does not fit a nonperiodic bicubic patch mesh with v step 3 "
         "[PatchMesh]"},
        {"PatchMesh \"bicubic\" 4 \"periodic\" 4 \"nonperiodic\"" + p16,
         "t.rib:2:1: error: nu = 4 does not fit a periodic bicubic patch mesh with u step 3 "
         "[PatchMesh]"},
        {"PatchMesh \"bilinear\" 2 \"nonperiodic\" 2 \"nonperiodic\" \"P\" [0 0 0 1 0 0 0 1 0]",
         "t.rib:2:54: error: parameter \"P\" (vertex point) has 9 values, expected 12 (4 vertex "
         "elements of 3) [PatchMesh]"},
        {"PatchMesh \"bilinear\" 2 \"nonperiodic\" 2 \"nonperiodic\" \"P\" [0 0 0 1 0 0 0 1 0 1 1 "
         "0] "
         "\"uniform color Cs\" [1 0 0 0 1 0]",
         "t.rib:2:84: error: parameter \"Cs\" (uniform color) has 6 values, expected 3 (1 uniform "
         "element of 3) [PatchMesh]"},
        // A point that overflows to infinity in render space.
        {"Scale 1e30 1e30 1e30\nPatchMesh \"bilinear\" 2 \"nonperiodic\" 2 \"nonperiodic\" \"P\" "
         "[0 0 0 1 0 0 0 1 0 1 1e20 0]",
         "t.rib:3:54: error: \"P\" has a value that is not finite [PatchMesh]"},
    };
    for (const Case& c : cases) test::expect_load_error(c.request, c.message);
    // A well-formed mesh loads with no diagnostics at all (it is no longer "not supported").
    const test::LoadedRib good = test::load_rib(
        "WorldBegin\nPatchMesh \"bicubic\" 4 \"nonperiodic\" 4 "
        "\"nonperiodic\"" +
        p16 + "\nWorldEnd\n");
    EXPECT_TRUE(good.ok);
    EXPECT_TRUE(good.messages.empty()) << good.messages.front();
}

}  // namespace
}  // namespace tress::test
