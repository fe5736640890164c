// RiCurves split and diced: the pieces of a request whose converted data (Bezier controls of
// every channel, curves in spatial order) reyes/curve_data.h holds. A request splits range of
// curves -> curve -> span of segments -> segment.
// Dicing makes a ribbon grid two (or more) vertices across and n along: without N the ribbon faces
// the camera, its sideways direction recomputed at every diced vertex from the tangent and the
// view vector; with N it lies perpendicular to N. Each row's frame is computed once (camera-facing
// ribbons four rows at a time, one per SSE lane, with the scalar operations in the scalar order,
// so the grid is the scalar one bit for bit) and written to the row's vertices.
// Spatial order: the curves are stored in Morton order (curve_data.h), so halving a range of curves
// halves it in space, and one curve splits into halves of its segment range before single
// segments; pieces below the band of buckets being rendered thus wait in a few large, tight pieces.
// Ids come from the curve's index in the request, so they (and the image) do not depend on the
// order.
// Lifetime: the pieces split() makes borrow the attributes and CurveData of the primitive split
// first (non-owning, so making and freeing the million pieces of a groom costs no atomic
// reference counting): that root primitive must outlive every piece split from it. Each piece
// also describes itself by value (compact(): a range, span or segment of the root's curves, 40
// bytes), and the root rebuilds it from that (expand()), so the pieces waiting for a later band
// and the leaves in flight hold no heap primitive.
#pragma once

#include "reyes/curve_data.h"
#include "reyes/primitive.h"

#include <memory>

namespace tress {

/// A range of whole stored curves of one request (the top-level primitive and its first splits):
/// a range of several curves splits into two halves, a single curve into two CurveSpans (or
/// segments). Children keep the request's id.
class CurvesPrimitive : public Primitive {
public:
    /// `root` is the primitive of the whole request this range was split from (nullptr: this
    /// is that primitive); it rebuilds the compact pieces and must outlive them.
    CurvesPrimitive(std::shared_ptr<const Attributes> attributes, uint64_t id,
                    std::shared_ptr<const CurveData> data, int first_curve, int end_curve,
                    const CurvesPrimitive* root = nullptr);
    Bounds3f bound() const override;
    std::optional<Vec2i> dice_rate(const DiceContext&) const override { return std::nullopt; }
    void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const override;
    void dice(const DiceContext&, Vec2i, Grid&) const override {}
    bool children_nest() const override { return true; }
    void add_occluders(OccluderSet& set) const override;
    bool compact(PieceRef& ref) const override;
    const Primitive& expand(const PieceRef& ref, PieceStorage& storage) const override;
    /// The primitive of the whole request.
    const CurvesPrimitive& root() const { return m_root ? *m_root : *this; }

private:
    std::shared_ptr<const CurveData> m_data;
    int m_first, m_end;
    const CurvesPrimitive* m_root;
};

/// Segments [first, end) of one stored curve (at least two), from the split of a curve: splits
/// into two halves of the range, each a CurveSpan or, for one segment, a CurveSegment. Keeps the
/// request's id; segments get the same ids as when a whole curve splits into them at once.
class CurveSpan : public Primitive {
  public:
    /// `root`: the request's primitive, which rebuilds compact pieces (nullptr: none can be).
    CurveSpan(std::shared_ptr<const Attributes> attributes, uint64_t request_id,
              std::shared_ptr<const CurveData> data, int curve, int first_segment, int end_segment,
              const CurvesPrimitive* root = nullptr);
    Bounds3f bound() const override;
    std::optional<Vec2i> dice_rate(const DiceContext&) const override { return std::nullopt; }
    void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const override;
    void dice(const DiceContext&, Vec2i, Grid&) const override {}
    bool children_nest() const override { return true; }
    bool compact(PieceRef& ref) const override;

  private:
    std::shared_ptr<const CurveData> m_data;
    int m_curve, m_first, m_end;  // local segment indices within the curve
    const CurvesPrimitive* m_root;
};

/// A piece [t0, t1] of one cubic Bezier segment: the leaf that dices into a ribbon.
class CurveSegment : public Primitive {
public:
    /// `request_id` is the id of the CurvesPrimitive of the whole request (occluder keys);
    /// `root` that primitive, which rebuilds compact pieces (nullptr: none can be).
    CurveSegment(std::shared_ptr<const Attributes> attributes, uint64_t id,
                 std::shared_ptr<const CurveData> data, int curve, int segment, float t0, float t1,
                 uint64_t request_id = 0, const CurvesPrimitive* root = nullptr);
    Bounds3f bound() const override;
    std::optional<Vec2i> dice_rate(const DiceContext& ctx) const override;
    void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const override;
    void dice(const DiceContext& ctx, Vec2i rate, Grid& grid) const override;
    bool children_nest() const override { return true; }
    bool compact(PieceRef& ref) const override;

    /// Control values of the sub-segment [t0, t1] (4 x stride floats).
    void sub_controls(float* out) const;

private:
    std::shared_ptr<const CurveData> m_data;
    int m_curve, m_segment;
    float m_t0, m_t1;
    uint64_t m_request_id;
    const CurvesPrimitive* m_root;
};

}  // namespace tress
