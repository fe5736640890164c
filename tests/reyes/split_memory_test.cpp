// What the split stage and the scene description report about their memory (docs/design.md
// "Memory"): `memory/curve data` is exactly the converted control values and per-curve arrays of
// every Curves request (the scene description's share, against which the growth of the render's
// peak with the strand count is judged), and a render reports the split stage's records.
#include "support/render_helpers.h"

#include "reyes/curve_data.h"
#include "reyes/split.h"
#include "reyes/util/stats.h"

#include <gtest/gtest.h>

namespace tress::test {
namespace {

// n cubic Bezier curves of `segments` segments (3 * segments + 1 CVs), varying width, and a
// vertex colour when `colour` (3 more floats per control value).
CurvesDesc bezier_curves(int n, int segments, bool colour) {
    CurvesDesc d;
    d.cubic = true;
    d.basis = *named_basis("bezier");
    PrimvarData cs;
    cs.name = "Cs", cs.components = 3, cs.interp = Interp::vertex;
    for (int c = 0; c < n; ++c) {
        const int cvs = 3 * segments + 1;
        d.nvertices.push_back(cvs);
        for (int k = 0; k < cvs; ++k) {
            d.P.emplace_back(0.1f * c, 0.05f * k, 5.0f + 0.01f * k);
            cs.values.insert(cs.values.end(), {0.5f, 0.25f, 0.125f});
        }
        for (int k = 0; k <= segments; ++k) d.width.push_back(0.01f);
    }
    d.width_varying = true;
    if (colour) d.primvars = {cs};
    return d;
}

int64_t counted_bytes(const CurvesDesc& d) {
    stats::reset();
    std::string err;
    const auto data = CurveData::build(d, &err);
    EXPECT_TRUE(data) << err;
    return stats::snapshot().at("memory/curve data").value;
}

TEST(SplitMemory, CurveDataCountsExactlyItsControlsAndPerCurveArrays) {
    // 10 curves of 7 segments, P and width: 70 segments x 4 control values x 4 floats, plus
    // the first segment of each curve and one past the end, a bound per curve, and (more than
    // k_spatial_min_curves curves: Morton order) the request index of each stored curve.
    const int64_t plain = counted_bytes(bezier_curves(10, 7, false));
    EXPECT_EQ(plain, 70 * 4 * 4 * 4 + 11 * 4 + 10 * int64_t(sizeof(Bounds3f)) + 10 * 4);
    // A vertex colour adds 3 floats to every control value.
    const int64_t coloured = counted_bytes(bezier_curves(10, 7, true));
    EXPECT_EQ(coloured - plain, 70 * 4 * 3 * 4);
    // Three curves keep the request order: no index array.
    const int64_t few = counted_bytes(bezier_curves(3, 2, false));
    EXPECT_EQ(few, 6 * 4 * 4 * 4 + 4 * 4 + 3 * int64_t(sizeof(Bounds3f)));
}

TEST(SplitMemory, ARenderReportsTheRecordsOfTheLeavesInFlight) {
    // Strands stacked from top to bottom: the split stage's bytes are at least the leaf and
    // entry records of the leaves in flight at its peak band, and far below one record per
    // leaf of the frame.
    constexpr int n = 256;
    const std::string rib = stacked_strands_rib(n);
    stats::reset();
    render_rib(rib, 1);
    const auto st = stats::snapshot();
    const int64_t leaves = st.at("geometry/diceable pieces").value;
    const int64_t in_flight = st.at("memory/peak leaves and waiting pieces in flight").value;
    const int64_t bytes = st.at("memory/peak leaves, pieces and bucket lists").value;
    EXPECT_GE(leaves, 4 * n);
    EXPECT_GT(in_flight, 0);
    EXPECT_GE(bytes, in_flight * int64_t(sizeof(Piece)));
    // One thread: at most one partly filled block of leaves per band ahead (16 bands).
    const int64_t blocks = 16 * int64_t(LeafBlocks::k_block * sizeof(Leaf));
    EXPECT_LE(bytes, in_flight * int64_t(sizeof(Leaf) + 2 * sizeof(BucketEntry) + 16 * 4) +
                         blocks);
    EXPECT_LT(bytes, leaves * int64_t(sizeof(Leaf) + sizeof(BucketEntry)) + blocks);
}

}  // namespace
}  // namespace tress::test
