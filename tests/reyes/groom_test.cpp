// Tests of procedural hair (reyes/groom.*): CV and width counts follow the basis rules, roots lie
// on the sphere cap (uniform by area, chi-square) or on a scalp mesh (area-proportional), strands
// are deterministic per (seed, index) and independent of threads, widths taper, the styles have
// their shapes, and the output parses with our RIB reader with the right primitive counts.
#include "reyes/groom.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "reyes/rib/reader.h"
#include "support/chi2.h"

namespace tress {
namespace {

namespace fs = std::filesystem;

constexpr GroomBasis k_bases[] = {GroomBasis::bezier, GroomBasis::b_spline, GroomBasis::catmull_rom,
                                  GroomBasis::linear};

GroomOptions small_groom(int strands = 50) {
    GroomOptions o;
    o.strands = strands;
    o.curves_per_request = 16;
    return o;
}

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

class GroomFiles : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        m_dir = fs::temp_directory_path() /
                fmt::format("tress_groom_test_{}_{}", getpid(), info->name());
        fs::create_directories(m_dir);
    }
    void TearDown() override { fs::remove_all(m_dir); }
    std::string file(const std::string& name) const { return (m_dir / name).string(); }
    fs::path m_dir;
};

TEST(Groom, CvAndWidthCountsFollowTheBasis) {
    for (int k = 1; k <= 6; ++k) {
        EXPECT_EQ(groom_cv_count(GroomBasis::bezier, k), 3 * k + 1);
        EXPECT_EQ(groom_cv_count(GroomBasis::b_spline, k), k + 3);
        EXPECT_EQ(groom_cv_count(GroomBasis::catmull_rom, k), k + 3);
        EXPECT_EQ(groom_cv_count(GroomBasis::linear, k), k + 1);
        for (GroomBasis basis : k_bases) {
            GroomOptions o = small_groom();
            o.basis = basis;
            o.segments = k;
            const GroomRoots roots(o);
            const Strand s = make_strand(o, roots, 7);
            EXPECT_EQ(static_cast<int>(s.cvs.size()), groom_cv_count(basis, k));
            EXPECT_EQ(static_cast<int>(s.widths.size()), groom_varying_count(basis, k));
        }
    }
}

TEST(Groom, CurvesStartOnTheSphereCap) {
    for (GroomBasis basis : k_bases) {
        GroomOptions o = small_groom(500);
        o.basis = basis;
        o.sphere_radius = 2.5f;
        o.cap_angle_deg = 50.0f;
        o.style = GroomStyle::curly;
        const GroomRoots roots(o);
        for (int i = 0; i < o.strands; ++i) {
            const Strand s = make_strand(o, roots, i);
            const Vec3f root = groom_curve_start(basis, s.cvs);
            ASSERT_NEAR(glm::length(root), 2.5f, 2e-5f) << i;
            ASSERT_GE(root.y, 2.5f * std::cos(radians(50.0f)) - 1e-5f) << i;
            // The strand leaves the scalp outwards.
            ASSERT_GT(glm::length(s.cvs.back()), 2.5f) << i;
        }
    }
}

TEST(Groom, SphereRootsAreUniformByArea) {
    GroomOptions o;
    o.cap_angle_deg = 70.0f;
    const GroomRoots roots(o);
    const double cos_cap = std::cos(radians(70.0f));
    // Bin directions with the cap axis (+y) moved to +z, where the chi-square harness bins.
    test::Chi2Options chi;
    chi.samples = 200'000;
    chi.cos_bins = 25;
    chi.phi_bins = 50;
    const auto result = test::chi2_sphere(
        [&](Vec2f u) -> std::optional<Vec3f> {
            const Vec3f n = roots.sample(u.x, u.y, 0.5f).position;
            return Vec3f(n.x, -n.z, n.y);
        },
        [&](const Vec3f& w) { return w.z >= cos_cap ? 1.0 / (2.0 * M_PI * (1.0 - cos_cap)) : 0.0; },
        chi);
    EXPECT_TRUE(result.passed) << result.message;
}

TEST(Groom, DeterministicPerSeedAndStrandIndex) {
    GroomOptions o = small_groom(40);
    o.style = GroomStyle::wavy;
    o.color_variation = 0.3f;
    const GroomRoots roots(o);
    EXPECT_EQ(groom_rib(o, roots), groom_rib(o, roots));

    GroomOptions more = o;
    more.strands = 80;
    const Strand a = make_strand(o, roots, 13), b = make_strand(more, GroomRoots(more), 13);
    EXPECT_EQ(a.cvs, b.cvs);  // strand 13 does not depend on the strand count

    GroomOptions other = o;
    other.seed = 2;
    EXPECT_NE(make_strand(other, GroomRoots(other), 13).cvs, a.cvs);
}

TEST_F(GroomFiles, FileIsIdenticalForAnyThreadCountAndEqualsTheSerialText) {
    GroomOptions o = small_groom(3000);
    o.curves_per_request = 50;  // 60 batches, formatted in parallel
    o.style = GroomStyle::curly;
    o.phi_g_variation_deg = 10.0f;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        ASSERT_EQ(write_groom(o, file("one.rib"), false), std::nullopt);
    }
    ASSERT_EQ(write_groom(o, file("many.rib"), false), std::nullopt);
    const std::string one = read_text(file("one.rib"));
    EXPECT_EQ(one, read_text(file("many.rib")));
    EXPECT_EQ(one, groom_rib(o, GroomRoots(o)));
}

TEST(Groom, WidthsTaperFromRootToTip) {
    GroomOptions o = small_groom();
    o.root_width = 0.02f;
    o.tip_width = 0.001f;
    o.segments = 6;
    const Strand s = make_strand(o, GroomRoots(o), 3);
    EXPECT_FLOAT_EQ(s.widths.front(), 0.02f);
    EXPECT_FLOAT_EQ(s.widths.back(), 0.001f);
    for (size_t i = 1; i < s.widths.size(); ++i) EXPECT_LT(s.widths[i], s.widths[i - 1]);
}

/// Length of the polyline through the CVs of a linear strand.
float polyline_length(const std::vector<Vec3f>& p) {
    float l = 0.0f;
    for (size_t i = 1; i < p.size(); ++i) l += glm::length(p[i] - p[i - 1]);
    return l;
}

TEST(Groom, StraightStrandsKeepTheirLengthAndDroop) {
    GroomOptions o = small_groom();
    o.basis = GroomBasis::linear;
    o.segments = 200;
    o.length = 0.8f;
    o.length_variation = 0.0f;
    o.tilt = 0.0f;
    o.gravity = 0.0f;
    const GroomRoots roots(o);
    const Strand up = make_strand(o, roots, 5);
    const Vec3f normal = glm::normalize(up.cvs.front());
    EXPECT_NEAR(glm::distance(up.cvs.back(), up.cvs.front() + 0.8f * normal), 0.0f, 1e-5f);

    o.gravity = 1.0f;  // the tip points straight down
    const Strand droop = make_strand(o, roots, 5);
    EXPECT_EQ(droop.cvs.front(), up.cvs.front());
    EXPECT_NEAR(polyline_length(droop.cvs), 0.8f, 1e-3f);
    const Vec3f tip_dir = glm::normalize(droop.cvs.back() - droop.cvs[droop.cvs.size() - 2]);
    EXPECT_NEAR(tip_dir.y, -1.0f, 1e-3f);
    EXPECT_LT(droop.cvs.back().y, up.cvs.back().y);
}

TEST(Groom, WavesAndCurlsStayWithinTheirAmplitude) {
    GroomOptions o = small_groom();
    o.basis = GroomBasis::linear;
    o.segments = 100;
    o.length_variation = 0.0f;
    o.tilt = 0.0f;
    o.gravity = 0.0f;
    o.amplitude = 0.05f;
    const GroomRoots roots(o);
    for (GroomStyle style : {GroomStyle::wavy, GroomStyle::curly}) {
        o.style = style;
        const Strand s = make_strand(o, roots, 9);
        const Vec3f root = s.cvs.front(), n = glm::normalize(root);
        float largest = 0.0f;
        for (const Vec3f& p : s.cvs) {
            const Vec3f off = (p - root) - glm::dot(p - root, n) * n;  // off the centre line
            largest = std::max(largest, glm::length(off));
        }
        EXPECT_LE(largest, 0.05f * o.length + 1e-5f);
        EXPECT_GT(largest, 0.9f * 0.05f * o.length);  // the full amplitude is reached
        // A curl keeps its radius once ramped in; a planar wave crosses the centre line.
        const Vec3f p = s.cvs[70];
        const float r = glm::length((p - root) - glm::dot(p - root, n) * n);
        if (style == GroomStyle::curly) {
            EXPECT_NEAR(r, 0.05f * o.length, 1e-4f);
        }
    }
}

TEST(Groom, ColourAndPhiGVariationAreUniformPerStrandAndOffByDefault) {
    GroomOptions o = small_groom(200);
    const GroomRoots roots(o);
    const std::string plain = groom_rib(o, roots);
    EXPECT_EQ(plain.find("Cs"), std::string::npos);
    EXPECT_EQ(plain.find("phiG"), std::string::npos);

    o.color_variation = 0.25f;
    o.phi_g_variation_deg = 12.0f;
    const std::string varied = groom_rib(o, roots);
    EXPECT_NE(varied.find("\"uniform color Cs\" ["), std::string::npos);
    EXPECT_NE(varied.find("\"uniform float phiG\" ["), std::string::npos);
    float lo = 2.0f, hi = 0.0f, phi_lo = 100.0f, phi_hi = -100.0f;
    for (int i = 0; i < o.strands; ++i) {
        const Strand s = make_strand(o, roots, i);
        const float f = s.color.x / o.color.x;
        EXPECT_NEAR(s.color.y / o.color.y, f, 1e-5f);  // one factor for all channels
        lo = std::min(lo, f);
        hi = std::max(hi, f);
        phi_lo = std::min(phi_lo, s.phi_g_deg);
        phi_hi = std::max(phi_hi, s.phi_g_deg);
    }
    EXPECT_GE(lo, 0.75f);
    EXPECT_LE(hi, 1.25f);
    EXPECT_LT(lo, 0.8f);  // 200 uniform draws reach near both ends
    EXPECT_GT(hi, 1.2f);
    EXPECT_GE(phi_lo, -12.0f);
    EXPECT_LE(phi_hi, 12.0f);
    EXPECT_LT(phi_lo, -10.0f);
    EXPECT_GT(phi_hi, 10.0f);
}

/// Counts what the RIB reader hands over for Curves requests.
struct CurveCounter : rib::RequestHandler {
    int requests = 0, curves = 0, other = 0;
    size_t p_floats = 0, widths = 0, colours = 0, phis = 0;
    std::vector<int> nvertices;
    void handle(const rib::Request& r) override {
        if (r.name != "Curves") {
            ++other;
            return;
        }
        ++requests;
        const auto& nv = r.args[1].ints;
        curves += static_cast<int>(nv.size());
        nvertices.insert(nvertices.end(), nv.begin(), nv.end());
        if (const rib::Param* p = r.params.find("P")) p_floats += p->floats.size();
        if (const rib::Param* p = r.params.find("width")) widths += p->floats.size();
        if (const rib::Param* p = r.params.find("Cs")) colours += p->floats.size();
        if (const rib::Param* p = r.params.find("phiG")) phis += p->floats.size();
    }
};

TEST_F(GroomFiles, OutputParsesWithTheRibReader) {
    for (GroomBasis basis : k_bases) {
        GroomOptions o = small_groom(101);
        o.basis = basis;
        o.segments = 4;
        o.color_variation = 0.1f;
        o.phi_g_variation_deg = 5.0f;
        o.command = "tress groom -o test.rib";
        const std::string path = file("hair.rib");
        ASSERT_EQ(write_groom(o, path, false), std::nullopt);
        const std::string text = read_text(path);
        EXPECT_EQ(std::count(text.begin(), text.end(), '['),
                  std::count(text.begin(), text.end(), ']'));
        EXPECT_EQ(text.rfind("## tress groom", 0), 0u);
        EXPECT_NE(text.find("## command: tress groom -o test.rib\n"), std::string::npos);

        Diagnostics diagnostics;
        diagnostics.set_print(false);
        rib::Reader reader(diagnostics);
        CurveCounter counter;
        EXPECT_TRUE(reader.read_file(path, counter));
        for (const Diagnostic& d : diagnostics.all()) ADD_FAILURE() << d.str();
        const int ncv = groom_cv_count(basis, 4);
        EXPECT_EQ(counter.requests, 7);  // ceil(101 / 16)
        EXPECT_EQ(counter.curves, 101);
        EXPECT_EQ(counter.nvertices, std::vector<int>(101, ncv));
        EXPECT_EQ(counter.p_floats, size_t(101) * ncv * 3);
        EXPECT_EQ(counter.widths, size_t(101) * 5);
        EXPECT_EQ(counter.colours, size_t(101) * 3);
        EXPECT_EQ(counter.phis, size_t(101));
        // AttributeBegin/End, plus Basis for the cubic bases.
        EXPECT_EQ(counter.other, basis == GroomBasis::linear ? 2 : 3);
    }
}

TEST_F(GroomFiles, GzipOutputHoldsTheSameText) {
    const GroomOptions o = small_groom(64);
    ASSERT_EQ(write_groom(o, file("plain.rib"), false), std::nullopt);
    ASSERT_EQ(write_groom(o, file("hair.rib.gz"), true), std::nullopt);
    gzFile gz = gzopen(file("hair.rib.gz").c_str(), "rb");
    ASSERT_NE(gz, nullptr);
    std::string text;
    char buffer[4096];
    for (int n; (n = gzread(gz, buffer, sizeof buffer)) > 0;) text.append(buffer, n);
    gzclose(gz);
    EXPECT_EQ(text, read_text(file("plain.rib")));
    EXPECT_LT(fs::file_size(file("hair.rib.gz")), text.size() / 2);
}

TEST_F(GroomFiles, ScalpRootsAreOnTheMeshInProportionToArea) {
    // In the plane y = 0: a 2x1 quad (normal +y by its vertex order) and a triangle of area 0.5.
    const std::string scalp = file("scalp.rib");
    std::ofstream(scalp) << "AttributeBegin\n"
                            "PointsPolygons [4] [0 1 2 3] \"P\" [0 0 0  0 0 1  2 0 1  2 0 0]\n"
                            "Polygon \"P\" [3 0 0  3 0 1  4 0 0]\n"
                            "AttributeEnd\n";
    ScalpMesh mesh;
    ASSERT_EQ(load_scalp(scalp, mesh), std::nullopt);
    EXPECT_EQ(mesh.triangles.size(), 9u);
    GroomOptions o = small_groom(4000);
    o.scalp = scalp;
    const GroomRoots roots(o, &mesh);
    int on_quad = 0;
    for (int i = 0; i < o.strands; ++i) {
        const Vec3f r = make_strand(o, roots, i).cvs.front();
        ASSERT_EQ(r.y, 0.0f);
        const bool quad = r.x <= 2.0f;
        if (quad) {
            ASSERT_TRUE(r.x >= 0.0f && r.z >= 0.0f && r.z <= 1.0f);
        } else {
            ASSERT_LE((r.x - 3.0f) + r.z, 1.0f + 1e-6f);
            ASSERT_GE(r.x, 3.0f);
        }
        on_quad += quad;
    }
    // Expected 80% (area 2 of 2.5); binomial sigma is 0.63%, so 4 sigma is 2.5%.
    EXPECT_NEAR(on_quad / double(o.strands), 0.8, 0.025);
    for (float u : {0.1f, 0.9f}) EXPECT_EQ(roots.sample(u, 0.5f, 0.5f).normal.y, 1.0f);
}

TEST_F(GroomFiles, ScalpNormalsPointOutwardsWhateverTheWinding) {
    // A unit cube centred at (5, 0, 0) whose faces are wound both ways.
    const std::string scalp = file("cube.rib");
    std::ofstream(scalp) << "PointsPolygons [4 4 4 4 4 4] [0 1 3 2  4 5 7 6  0 2 6 4  1 5 7 3  "
                            "0 4 5 1  2 3 7 6] \"P\" [4.5 -.5 -.5  4.5 -.5 .5  4.5 .5 -.5  "
                            "4.5 .5 .5  5.5 -.5 -.5  5.5 -.5 .5  5.5 .5 -.5  5.5 .5 .5]\n";
    ScalpMesh mesh;
    ASSERT_EQ(load_scalp(scalp, mesh), std::nullopt);
    GroomOptions o = small_groom(500);
    o.scalp = scalp;
    o.tilt = 0.0f;
    o.gravity = 0.0f;
    const GroomRoots roots(o, &mesh);
    for (int i = 0; i < o.strands; ++i) {
        const Strand s = make_strand(o, roots, i);
        const Vec3f from_centre = s.cvs.front() - Vec3f(5.0f, 0.0f, 0.0f);
        const Vec3f growth = s.cvs[1] - s.cvs[0];
        ASSERT_GT(glm::dot(growth, from_centre), 0.0f) << i;
    }
}

TEST_F(GroomFiles, BadInputsAreClearErrors) {
    GroomOptions o = small_groom();
    o.segments = 0;
    EXPECT_EQ(validate_groom_options(o), "--segments must be >= 1 (got 0)");
    o = small_groom();
    o.color_variation = 1.5f;
    EXPECT_EQ(write_groom(o, file("x.rib"), false),
              "--color-variation must be in [0, 1] (got 1.5)");
    o = small_groom();
    o.length = std::nanf("");
    EXPECT_TRUE(validate_groom_options(o));

    o = small_groom();
    const auto unwritable = write_groom(o, "/nonexistent-tress-dir/hair.rib", false);
    ASSERT_TRUE(unwritable);
    EXPECT_EQ(unwritable->rfind("cannot write '/nonexistent-tress-dir/hair.rib': ", 0), 0u);

    o.scalp = file("missing.rib");
    const auto missing = write_groom(o, file("x.rib"), false);
    ASSERT_TRUE(missing);
    EXPECT_EQ(missing->rfind("cannot read scalp '" + o.scalp + "'", 0), 0u) << *missing;

    const std::string empty = file("empty.rib");
    std::ofstream(empty) << "AttributeBegin\nAttributeEnd\n";
    ScalpMesh mesh;
    EXPECT_EQ(load_scalp(empty, mesh),
              "bad scalp '" + empty + "': no PointsPolygons or Polygon with area");

    const std::string bad = file("bad.rib");
    std::ofstream(bad) << "PointsPolygons [3] [0 1 7] \"P\" [0 0 0  1 0 0  0 0 1]\n";
    const auto bad_index = load_scalp(bad, mesh);
    ASSERT_TRUE(bad_index);
    EXPECT_NE(bad_index->find("bad.rib:1:1: vertex index 7 out of range (0..2)"), std::string::npos)
        << *bad_index;

    const std::string fractional = file("fractional.rib");
    std::ofstream(fractional) << "PointsPolygons [3] [0 1 1.5] \"P\" [0 0 0  1 0 0  0 0 1]\n";
    const auto fraction = load_scalp(fractional, mesh);
    ASSERT_TRUE(fraction);
    EXPECT_NE(fraction->find("must be integers"), std::string::npos) << *fraction;
}

}  // namespace
}  // namespace tress
