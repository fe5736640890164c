// Compact pieces (reyes/primitive.h PieceRef, reyes/curves.h compact()/expand()): every piece a
// curve request splits into -- ranges of curves, spans of segments, segments and halves of
// segments -- describes itself by value, and its root rebuilds from that a primitive equal to it
// (same id, bound, dice rate, children and diced grid, bit for bit), so the render may hold
// pieces and leaves as 40-byte records. Pieces without a root, and other primitives, stay heap
// primitives. PieceStorage destroys what it holds; a PieceHandle (reyes/split.h, the 40-byte
// PieceRef alone) owns, borrows or rebuilds its piece and frees an owned one exactly once.
#include "reyes/curves.h"
#include "reyes/split.h"
#include "reyes/quadrics.h"
#include "reyes/util/hash.h"
#include "reyes/util/sampling.h"

#include <gtest/gtest.h>

#include <cstring>

namespace tress::test {
namespace {

// n b-spline strands of 10 CVs (7 segments) rising towards the camera's view, with varying
// width, a vertex colour and an extra uniform float.
CurvesDesc strands(int n) {
    CurvesDesc d;
    d.cubic = true;
    d.basis = *named_basis("b-spline");
    Pcg32 rng(5);
    PrimvarData cs, extra;
    cs.name = "Cs", cs.components = 3, cs.interp = Interp::vertex;
    extra.name = "user", extra.components = 1, extra.interp = Interp::uniform;
    for (int c = 0; c < n; ++c) {
        d.nvertices.push_back(10);
        const Vec3f root(2.0f * rng.next_float() - 1.0f, 2.0f * rng.next_float() - 1.0f, 4.0f);
        for (int k = 0; k < 10; ++k) {
            d.P.push_back(root + Vec3f(0.03f * k, 0.08f * k, 0.02f * k * k));
            cs.values.insert(cs.values.end(), {0.1f * k, 0.5f, float(c) / n});
        }
        for (int k = 0; k < 8; ++k) d.width.push_back(0.02f - 0.002f * k);
        extra.values.push_back(float(c));
    }
    d.width_varying = true;
    d.primvars = {cs, extra};
    return d;
}

bool same_bounds(const Bounds3f& a, const Bounds3f& b) {
    return std::memcmp(&a, &b, sizeof(Bounds3f)) == 0;
}

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// Checks that `p` has a compact form that `root` rebuilds into an equal primitive, then does the
// same for its children; counts the pieces of each kind checked.
void check_compact(const Primitive& p, const CurvesPrimitive& root, const DiceContext& ctx,
                   int depth, int& checked, int& diced) {
    PieceRef ref;
    ASSERT_TRUE(p.compact(ref));
    ASSERT_EQ(ref.root, &root);
    PieceStorage storage;
    const Primitive& q = root.expand(ref, storage);
    ++checked;
    EXPECT_EQ(q.id(), p.id());
    EXPECT_EQ(&q.attributes(), &p.attributes());
    EXPECT_TRUE(same_bounds(q.bound(), p.bound()));
    EXPECT_EQ(typeid(q), typeid(p));
    const std::optional<Vec2i> rate = p.dice_rate(ctx), rate_q = q.dice_rate(ctx);
    ASSERT_EQ(rate.has_value(), rate_q.has_value());
    if (rate) {
        EXPECT_EQ(*rate, *rate_q);
        Grid a, b;
        p.dice(ctx, *rate, a);
        q.dice(ctx, *rate, b);
        ++diced;
        EXPECT_TRUE(same_bytes(a.P, b.P) && same_bytes(a.N, b.N) && same_bytes(a.T, b.T));
        EXPECT_TRUE(same_bytes(a.u, b.u) && same_bytes(a.v, b.v) && same_bytes(a.width, b.width));
        EXPECT_TRUE(same_bytes(a.Cs, b.Cs) && same_bytes(a.Os, b.Os) && same_bytes(a.id, b.id));
        EXPECT_EQ(a.occluder_key, b.occluder_key);
        EXPECT_EQ(a.grid_id, b.grid_id);
        ASSERT_EQ(a.primvars.size(), b.primvars.size());
        for (size_t i = 0; i < a.primvars.size(); ++i)
            EXPECT_TRUE(same_bytes(a.primvars[i].values, b.primvars[i].values));
    }
    // Children: the same pieces, split from the original or from the rebuilt primitive.
    if (depth == 0) return;
    std::vector<std::unique_ptr<Primitive>> from_p, from_q;
    p.split(ctx, from_p);
    q.split(ctx, from_q);
    ASSERT_EQ(from_p.size(), from_q.size());
    for (size_t i = 0; i < from_p.size(); ++i) {
        EXPECT_EQ(from_p[i]->id(), from_q[i]->id());
        EXPECT_TRUE(same_bounds(from_p[i]->bound(), from_q[i]->bound()));
        check_compact(*from_p[i], root, ctx, depth - 1, checked, diced);
    }
}

struct Fixture {
    std::shared_ptr<const CurveData> data;
    std::shared_ptr<Attributes> attrs = std::make_shared<Attributes>();
    Camera camera{CameraDesc{}};
    DiceContext ctx{&camera, 256};
};

Fixture make_fixture(int n) {
    Fixture f;
    std::string err;
    f.data = CurveData::build(strands(n), &err);
    EXPECT_TRUE(f.data) << err;
    f.attrs->shading_rate = 4.0f;
    return f;
}

TEST(CompactPiece, EveryCurvePieceRebuildsIdentically) {
    const Fixture f = make_fixture(9);
    ASSERT_TRUE(f.data);
    const CurvesPrimitive root(f.attrs, 1234, f.data, 0, 9);
    int checked = 0, diced = 0;
    // Deep enough to pass ranges (4 levels for 9 curves), spans (3 for 7 segments), segments and
    // two levels of segment halves.
    check_compact(root, root, f.ctx, 10, checked, diced);
    EXPECT_GT(checked, 9 * 7 * 4);
    EXPECT_GT(diced, 9 * 7);
}

TEST(CompactPiece, TheKindsRoundTrip) {
    const Fixture f = make_fixture(6);
    ASSERT_TRUE(f.data);
    const CurvesPrimitive root(f.attrs, 99, f.data, 0, 6);
    std::vector<std::unique_ptr<Primitive>> out;
    root.split(f.ctx, out);  // two ranges of 3 curves
    ASSERT_EQ(out.size(), 2u);
    PieceRef ref;
    ASSERT_TRUE(out[1]->compact(ref));
    EXPECT_EQ(ref.index[0], 3);
    EXPECT_EQ(ref.index[1], 6);
    EXPECT_EQ(ref.id, 99u);
    // Down to one curve, then a span of its segments, then a segment.
    std::unique_ptr<Primitive> p = std::move(out[0]);
    while (dynamic_cast<const CurvesPrimitive*>(p.get())) {
        out.clear();
        p->split(f.ctx, out);
        p = std::move(out[0]);
    }
    const auto* span = dynamic_cast<const CurveSpan*>(p.get());
    ASSERT_NE(span, nullptr);
    ASSERT_TRUE(span->compact(ref));
    PieceStorage storage;
    EXPECT_NE(dynamic_cast<const CurveSpan*>(&root.expand(ref, storage)), nullptr);
    while (!dynamic_cast<const CurveSegment*>(p.get())) {
        out.clear();
        p->split(f.ctx, out);
        p = std::move(out[0]);
    }
    ASSERT_TRUE(p->compact(ref));
    const auto& seg = dynamic_cast<const CurveSegment&>(root.expand(ref, storage));
    EXPECT_EQ(seg.id(), p->id());
    // A half of it keeps its parameter range.
    out.clear();
    p->split(f.ctx, out);
    ASSERT_TRUE(out[1]->compact(ref));
    EXPECT_EQ(ref.t[0], 0.5f);
    EXPECT_EQ(ref.t[1], 1.0f);
}

TEST(CompactPiece, PiecesWithoutARootAndOtherPrimitivesStayPrimitives) {
    const Fixture f = make_fixture(2);
    ASSERT_TRUE(f.data);
    PieceRef ref;
    const CurveSegment loose(f.attrs, 7, f.data, 0, 0, 0.0f, 1.0f);
    EXPECT_FALSE(loose.compact(ref));
    std::vector<std::unique_ptr<Primitive>> halves;
    loose.split(f.ctx, halves);
    ASSERT_EQ(halves.size(), 2u);
    EXPECT_FALSE(halves[0]->compact(ref));
    const CurveSpan span(f.attrs, 7, f.data, 0, 0, 4);
    EXPECT_FALSE(span.compact(ref));
    Mat4f render_from_object(1.0f);
    render_from_object[3] = Vec4f(0.0f, 0.0f, 5.0f, 1.0f);
    auto sphere = make_sphere(f.attrs, 3, render_from_object, 1.0f, -1.0f, 1.0f, 360.0f, {});
    ASSERT_TRUE(sphere);
    EXPECT_FALSE(sphere->compact(ref));
    std::vector<std::unique_ptr<Primitive>> parts;
    sphere->split(f.ctx, parts);
    ASSERT_FALSE(parts.empty());
    EXPECT_FALSE(parts[0]->compact(ref));
}

// A primitive that counts its destructions.
class Counted : public Primitive {
public:
    explicit Counted(int* destroyed) : Primitive(nullptr), m_destroyed(destroyed) {}
    ~Counted() override { ++*m_destroyed; }
    Bounds3f bound() const override { return {}; }
    std::optional<Vec2i> dice_rate(const DiceContext&) const override { return std::nullopt; }
    void split(const DiceContext&, std::vector<std::unique_ptr<Primitive>>&) const override {}
    void dice(const DiceContext&, Vec2i, Grid&) const override {}

private:
    int* m_destroyed;
};

TEST(CompactPiece, StorageDestroysWhatItHolds) {
    int destroyed = 0;
    {
        PieceStorage storage;
        storage.emplace<Counted>(&destroyed);
        EXPECT_EQ(destroyed, 0);
        storage.emplace<Counted>(&destroyed);  // replaces the first
        EXPECT_EQ(destroyed, 1);
        storage.reset();
        EXPECT_EQ(destroyed, 2);
        storage.reset();  // empty: nothing more
        EXPECT_EQ(destroyed, 2);
        storage.emplace<Counted>(&destroyed);
    }
    EXPECT_EQ(destroyed, 3);
}

TEST(PieceHandle, OwnsHeapPiecesOnceAcrossMovesAndNeverABorrowedOne) {
    static_assert(sizeof(PieceHandle) == sizeof(PieceRef) && sizeof(PieceRef) == 40);
    int destroyed = 0;
    {
        auto first = std::make_unique<Counted>(&destroyed);
        const Primitive* raw = first.get();
        PieceHandle a = PieceHandle::from_split(std::move(first));  // not compact: owned
        EXPECT_EQ(&*a.operator->(), raw);
        PieceHandle b(std::move(a));  // the moved-from handle holds nothing
        EXPECT_EQ(&*b.operator->(), raw);
        PieceHandle c = PieceHandle::from_split(std::make_unique<Counted>(&destroyed));
        c = std::move(b);  // frees c's own piece, takes b's
        EXPECT_EQ(destroyed, 1);
        EXPECT_EQ(&*c.operator->(), raw);
        PieceHandle& alias = c;
        c = std::move(alias);  // self-move keeps the piece
        EXPECT_EQ(destroyed, 1);
        EXPECT_EQ(&*c.operator->(), raw);
        // A borrowed primitive is the caller's.
        Counted kept(&destroyed);
        { const PieceHandle borrowed = PieceHandle::borrowed(&kept); }
        EXPECT_EQ(destroyed, 1);
        std::vector<Piece> pieces;  // growth moves the handles
        for (int i = 0; i < 40; ++i)
            pieces.push_back(Piece{PieceHandle::from_split(std::make_unique<Counted>(&destroyed))});
        EXPECT_EQ(destroyed, 1);
        pieces.clear();
        EXPECT_EQ(destroyed, 41);
    }
    EXPECT_EQ(destroyed, 43);  // c's piece and `kept`
}

TEST(PieceHandle, CompactPiecesAreRebuiltByTheirRootAndHoldNoHeapPrimitive) {
    const Fixture f = make_fixture(4);
    ASSERT_TRUE(f.data);
    const CurvesPrimitive root(f.attrs, 55, f.data, 0, 4);
    std::vector<std::unique_ptr<Primitive>> out;
    root.split(f.ctx, out);
    ASSERT_EQ(out.size(), 2u);
    const Bounds3f b = out[1]->bound();
    const uint64_t id = out[1]->id();
    PieceHandle h = PieceHandle::from_split(std::move(out[1]));
    out.clear();  // the split piece is gone; the handle describes it by value
    EXPECT_TRUE(same_bounds(h->bound(), b));
    EXPECT_EQ(h->id(), id);
    PieceHandle moved(std::move(h));
    EXPECT_TRUE(same_bounds(moved->bound(), b));
}

}  // namespace
}  // namespace tress::test
