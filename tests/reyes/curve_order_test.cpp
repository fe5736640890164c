// Spatial order of curves (reyes/curves.h): a request of many curves is stored along a Morton
// curve with the same converted data per curve, splitting it reaches the same leaves (ids and
// controls) as request order, span bounds contain their pieces, and a shuffled groom is split
// band by band as compactly as a sorted one. Also the hider's band bounds (reyes/shade.h): they
// never skip a micropolygon that covers a sample, NaN vertices included.
#include "support/render_helpers.h"

#include "reyes/curves.h"
#include "reyes/hider.h"
#include "reyes/shade.h"
#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"
#include "reyes/util/stats.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <numeric>

namespace tress::test {
namespace {

// n b-spline strands of 7 CVs (4 segments), roots scattered over a square in request order,
// varying width, a uniform colour and a vertex float per curve.
CurvesDesc scattered_strands(int n, uint64_t seed) {
    CurvesDesc d;
    d.cubic = true;
    d.basis = *named_basis("b-spline");
    Pcg32 rng(seed);
    PrimvarData cs, extra;
    cs.name = "Cs", cs.components = 3, cs.interp = Interp::uniform;
    extra.name = "user", extra.components = 1, extra.interp = Interp::vertex;
    for (int c = 0; c < n; ++c) {
        d.nvertices.push_back(7);
        const Vec3f root(4.0f * rng.next_float() - 2.0f, 4.0f * rng.next_float() - 2.0f, 5.0f);
        for (int k = 0; k < 7; ++k) {
            d.P.push_back(root + Vec3f(0.02f * k, -0.05f * k, 0.01f * k * k));
            extra.values.push_back(float(c) + 0.1f * k);
        }
        for (int k = 0; k < 5; ++k) d.width.push_back(0.01f - 0.001f * k);
        cs.values.insert(cs.values.end(), {float(c) / n, 0.5f, 1.0f - float(c) / n});
    }
    d.width_varying = true;
    d.primvars = {cs, extra};
    return d;
}

// The request's curve c alone.
CurvesDesc single_curve(const CurvesDesc& d, int c) {
    CurvesDesc one = d;
    one.nvertices = {7};
    one.P.assign(d.P.begin() + 7 * c, d.P.begin() + 7 * (c + 1));
    one.width.assign(d.width.begin() + 5 * c, d.width.begin() + 5 * (c + 1));
    one.primvars[0].values.assign(d.primvars[0].values.begin() + 3 * c,
                                  d.primvars[0].values.begin() + 3 * (c + 1));
    one.primvars[1].values.assign(d.primvars[1].values.begin() + 7 * c,
                                  d.primvars[1].values.begin() + 7 * (c + 1));
    return one;
}

TEST(CurveOrder, ManyCurvesAreStoredAlongAMortonCurveWithTheirOwnData) {
    const int n = 300;
    const CurvesDesc d = scattered_strands(n, 5);
    std::string err;
    auto data = CurveData::build(d, &err);
    ASSERT_TRUE(data) << err;
    ASSERT_EQ(data->curve_count(), n);
    std::vector<int> seen;
    for (int k = 0; k < n; ++k) seen.push_back(data->source_curve(k));
    std::vector<int> sorted = seen;
    std::sort(sorted.begin(), sorted.end());
    std::vector<int> identity(n);
    std::iota(identity.begin(), identity.end(), 0);
    ASSERT_EQ(sorted, identity) << "source_curve must be a permutation";
    EXPECT_NE(seen, identity) << "scattered curves must be reordered";
    // Every stored curve holds exactly the data of its request curve converted alone.
    for (int k = 0; k < n; ++k) {
        const int c = data->source_curve(k);
        auto alone = CurveData::build(single_curve(d, c), &err);
        ASSERT_TRUE(alone) << err;
        ASSERT_EQ(data->segment_count(k), alone->segment_count(0));
        ASSERT_EQ(data->stride(), alone->stride());
        const size_t floats = size_t(alone->segment_count(0)) * 4 * alone->stride();
        ASSERT_EQ(0, std::memcmp(data->controls(data->first_segment(k)), alone->controls(0),
                                 floats * sizeof(float)))
            << "stored curve " << k << " (request curve " << c << ")";
        EXPECT_EQ(data->curve_bound(k).min, alone->curve_bound(0).min);
        EXPECT_EQ(data->curve_bound(k).max, alone->curve_bound(0).max);
    }
    // Neighbours in storage are neighbours in space: the path through the curves' centres is far
    // shorter in stored order than in request order (random: ~n * 1.5; Morton: ~n * 0.2).
    auto path = [&](auto curve_at) {
        double length = 0.0;
        for (int k = 1; k < n; ++k)
            length += glm::length(data->curve_bound(curve_at(k)).centre() -
                                  data->curve_bound(curve_at(k - 1)).centre());
        return length;
    };
    std::vector<int> stored_of(n);
    for (int k = 0; k < n; ++k) stored_of[data->source_curve(k)] = k;
    const double stored = path([](int k) { return k; });
    const double request = path([&](int k) { return stored_of[k]; });
    EXPECT_LT(stored * 3.0, request) << stored << " vs " << request;
}

TEST(CurveOrder, FewCurvesKeepTheRequestOrder) {
    const CurvesDesc d = scattered_strands(CurveData::k_spatial_min_curves, 9);
    std::string err;
    auto data = CurveData::build(d, &err);
    ASSERT_TRUE(data) << err;
    for (int k = 0; k < data->curve_count(); ++k) EXPECT_EQ(data->source_curve(k), k);
}

// Splits `p` down to CurveSegment leaves, checking that every child's bound lies in its parent's.
void split_to_segments(const Primitive& p, const DiceContext& ctx,
                       std::vector<std::unique_ptr<Primitive>>& keep,
                       std::vector<const CurveSegment*>& leaves, int& spans) {
    std::vector<std::unique_ptr<Primitive>> children;
    p.split(ctx, children);
    ASSERT_FALSE(children.empty());
    const Bounds3f parent = p.bound();
    for (auto& child : children) {
        const Bounds3f b = child->bound();
        for (int a = 0; a < 3; ++a) {
            ASSERT_GE(b.min[a], parent.min[a] - 1e-6f);
            ASSERT_LE(b.max[a], parent.max[a] + 1e-6f);
        }
        if (const auto* seg = dynamic_cast<const CurveSegment*>(child.get())) {
            leaves.push_back(seg);
        } else {
            spans += dynamic_cast<const CurveSpan*>(child.get()) != nullptr;
            split_to_segments(*child, ctx, keep, leaves, spans);
        }
        keep.push_back(std::move(child));
    }
}

TEST(CurveOrder, SplittingReachesTheSameSegmentsWithRequestOrderIds) {
    const int n = 40;
    const CurvesDesc d = scattered_strands(n, 13);
    std::string err;
    auto data = CurveData::build(d, &err);
    ASSERT_TRUE(data) << err;
    auto attrs = std::make_shared<Attributes>();
    constexpr uint64_t k_request = 77;
    const CurvesPrimitive whole(attrs, k_request, data, 0, n);
    CameraDesc cd;
    const Camera camera(cd);
    const DiceContext ctx{&camera, 256};
    std::vector<std::unique_ptr<Primitive>> keep;
    std::vector<const CurveSegment*> leaves;
    int spans = 0;
    split_to_segments(whole, ctx, keep, leaves, spans);
    EXPECT_GT(spans, n);  // each 4-segment curve halves through spans
    // One leaf per (request curve, segment), each with the id of that pair and its controls.
    ASSERT_EQ(leaves.size(), size_t(n) * 4);
    std::map<uint64_t, const CurveSegment*> by_id;
    for (const CurveSegment* s : leaves) by_id[s->id()] = s;
    ASSERT_EQ(by_id.size(), leaves.size()) << "ids must be unique";
    const int st = data->stride();
    std::vector<float> q(4 * size_t(st));
    for (int c = 0; c < n; ++c) {
        auto alone = CurveData::build(single_curve(d, c), &err);
        for (int s = 0; s < 4; ++s) {
            const auto it = by_id.find(hash_combine({k_request, uint64_t(c), uint64_t(s)}));
            ASSERT_NE(it, by_id.end()) << "curve " << c << " segment " << s;
            it->second->sub_controls(q.data());
            EXPECT_EQ(0, std::memcmp(q.data(), alone->controls(s), q.size() * sizeof(float)));
        }
    }
}

// `n` horizontal strands stacked top to bottom, in the order given by `order`.
std::string stacked_strands(const std::vector<int>& order) {
    const int n = static_cast<int>(order.size());
    std::string rib = ortho_header(128, 2) +
                      "Option \"limits\" \"bucketsize\" [16 8]\nWorldBegin\n"
                      "Surface \"constant\"\nTranslate 0 0 5\nCurves \"linear\" [";
    for (int i = 0; i < n; ++i) rib += "5 ";
    rib += "] \"nonperiodic\" \"P\" [";
    for (int i : order) {
        const float y = -0.95f + 1.9f * i / (n - 1);
        for (int k = 0; k < 5; ++k) rib += fmt::format("{} {} 0 ", -0.5f + 0.25f * k, y);
    }
    rib += "] \"constantwidth\" 0.01\nWorldEnd\n";
    return rib;
}

TEST(CurveOrder, ShuffledStrandsAreSplitBandByBandLikeSortedOnes) {
    // In request order, a range of shuffled strands spans the whole image; stored in spatial order
    // the pieces below the current band wait unsplit, so few are held at once either way.
    constexpr int n = 128;
    std::vector<int> sorted(n);
    std::iota(sorted.begin(), sorted.end(), 0);
    std::vector<int> shuffled = sorted;
    Pcg32 rng(21);
    for (int i = n - 1; i > 0; --i) std::swap(shuffled[i], shuffled[rng.next_u32() % (i + 1)]);
    std::map<std::string, int64_t> peak, leaves;
    double alpha[2];
    for (int pass = 0; pass < 2; ++pass) {
        stats::reset();
        const Image img = render_rib(stacked_strands(pass ? shuffled : sorted), 2);
        const auto st = stats::snapshot();
        const std::string name = pass ? "shuffled" : "sorted";
        leaves[name] = st.at("geometry/diceable pieces").value;
        peak[name] = st.at("memory/peak leaves and waiting pieces in flight").value;
        alpha[pass] = channel_sum(img, 3);
    }
    EXPECT_EQ(leaves["shuffled"], leaves["sorted"]);
    EXPECT_GE(leaves["shuffled"], 4 * n);
    EXPECT_LT(peak["sorted"] * 4, leaves["sorted"]) << peak["sorted"];
    // As compact as the sorted groom, up to a few ranges of the Morton order (51 both; 96 for the
    // shuffled groom split in request order, every strand waiting as its own piece).
    EXPECT_LE(peak["shuffled"], peak["sorted"] + 8) << peak["shuffled"] << " vs " << peak["sorted"];
    // Every strand is there in both: 1 x 0.01 units = 64 x 0.64 pixels each.
    EXPECT_NEAR(alpha[0], n * 64 * 0.64, 0.01 * n * 64 * 0.64);
    EXPECT_NEAR(alpha[1], alpha[0], 1e-3 * alpha[0]);
}

TEST(HiderBands, BandBoundsNeverSkipACoveringMicropolygon) {
    // A wavy ribbon 2 x 41 vertices crossing many buckets, one vertex NaN and one infinite:
    // sampling with band bounds gives exactly the samples of sampling every micropolygon.
    ShadedGrid g;
    g.nu = 2, g.nv = 41;
    for (int j = 0; j < g.nv; ++j) {
        const float y = 1.0f + 1.45f * j, x = 20.0f + 12.0f * std::sin(0.3f * j);
        g.raster.push_back(Vec3f(x, y, 5.0f + 0.01f * j));
        g.raster.push_back(Vec3f(x + 1.7f, y + 0.2f, 5.0f + 0.01f * j));
        g.Ci.push_back(Color3f(float(j) / g.nv, 0.3f, 0.1f));
        g.Ci.push_back(Color3f(0.2f, float(j) / g.nv, 0.7f));
    }
    g.raster[2 * 13].x = std::nanf("");
    g.raster[2 * 30 + 1].y = k_infinity;
    compute_band_bounds(g);
    ASSERT_EQ(g.band_bounds.size(), size_t(5));
    ShadedGrid plain = g;
    plain.band_bounds.clear();
    HiderSettings hs;
    hs.samples_x = hs.samples_y = 3;
    int64_t covered = 0;
    for (int by = 0; by < 64; by += 7)
        for (int bx = 0; bx < 40; bx += 9) {
            BucketHider a(hs, bx, by, bx + 9, by + 7), b(hs, bx, by, bx + 9, by + 7);
            a.sample(g, 1);
            b.sample(plain, 1);
            a.resolve();
            b.resolve();
            for (int py = by; py < by + 7; ++py)
                for (int px = bx; px < bx + 9; ++px)
                    for (int s = 0; s < 9; ++s) {
                        ASSERT_EQ(0, std::memcmp(a.sample_value(px, py, s),
                                                 b.sample_value(px, py, s), 4 * sizeof(float)))
                            << px << "," << py << " sample " << s;
                        covered += a.sample_value(px, py, s)[3] > 0.0f;
                    }
        }
    EXPECT_GT(covered, 500);  // the ribbon was sampled
}

}  // namespace
}  // namespace tress::test
