// RiCurves: linear and cubic curves of any basis and step, periodic or not, with varying or
// constant width, optional N (oriented ribbons), Cs/Os and extra primitive variables of any
// storage class. At build time every segment is converted to cubic Bezier control values for all
// of its channels (RISpec basis -> Bezier, linear and varying data as degree-elevated lines), so
// splitting is de Casteljau on one array and dicing evaluates one polynomial form.
// Dicing makes a ribbon grid two (or more) vertices across and n along: without N the ribbon faces
// the camera, its sideways direction recomputed at every diced vertex from the tangent and the
// view vector; with N it lies perpendicular to N.
// Spatial order: a request of more curves than one split leaf holds stores its curves sorted along
// a 3-D Morton curve (Morton 1966) of their control-hull centres, so halving a range of curves
// halves it in space (the ranges form a bounding volume hierarchy, as in Lauterbach et al. 2009's
// LBVH), and one curve splits into halves of its segment range before single segments; pieces
// below the band of buckets being rendered thus wait in a few large, tight pieces. Ids come from
// the curve's index in the request, so they (and the image) do not depend on the order.
// Lifetime: the pieces split() makes borrow the attributes and CurveData of the primitive split
// first (non-owning, so making and freeing the million pieces of a groom costs no atomic
// reference counting): that root primitive must outlive every piece split from it. Each piece
// also describes itself by value (compact(): a range, span or segment of the root's curves, 40
// bytes), and the root rebuilds it from that (expand()), so the pieces waiting for a later band
// and the leaves in flight hold no heap primitive.
#pragma once

#include "reyes/basis.h"
#include "reyes/primitive.h"
#include "reyes/primvars.h"

#include <memory>
#include <string>
#include <vector>

namespace tress {

/// Everything a Curves request says, already in render space (P, N) with widths in render units.
struct CurvesDesc {
    std::vector<int> nvertices;
    bool cubic = true;
    bool periodic = false;
    CubicBasis basis;            ///< the v basis and step (ignored for linear curves)
    std::vector<Vec3f> P;        ///< vertex class, render space
    std::vector<float> width;    ///< varying widths, or one constant width, render units
    bool width_varying = false;
    std::vector<Vec3f> N;        ///< varying normals (optional), render space
    PrimvarList primvars;        ///< Cs, Os and extra float variables of any class
};

/// Storage for the control values of the CurveData built during one scene load: 32 MB blocks,
/// 2 MB-aligned with transparent huge pages, handed out in order (first-touch page faults were
/// most of the cost of converting a 100,000-strand groom). Each CurveData keeps its block alive,
/// so the arena may die before them. Not thread-safe.
class ControlArena {
public:
    /// Uninitialised room for `count` floats, and the block that owns it.
    float* allocate(size_t count, std::shared_ptr<void>& owner);

private:
    std::shared_ptr<void> m_block;
    float* m_next = nullptr;
    size_t m_left = 0;  // floats
};

/// The converted control data of a whole Curves request, shared by every piece of it.
class CurveData {
public:
    /// Converts a description; returns nullptr and sets *error when counts do not match. The
    /// controls come from `arena` when given (scene loads), else from their own allocation.
    static std::shared_ptr<const CurveData> build(const CurvesDesc& desc, std::string* error,
                                                  ControlArena* arena = nullptr);

    int curve_count() const { return static_cast<int>(m_first_segment.size()) - 1; }
    /// The index in the request (RIB order) of stored curve `curve`: curves of a request of more
    /// than k_spatial_min_curves are stored in spatial order, others in request order.
    int source_curve(int curve) const { return m_source.empty() ? curve : m_source[curve]; }
    /// Requests with more curves than this are stored in spatial (Morton) order.
    static constexpr int k_spatial_min_curves = 4;
    int segment_count(int curve) const { return m_first_segment[curve + 1] - m_first_segment[curve]; }
    int first_segment(int curve) const { return m_first_segment[curve]; }
    int total_segments() const { return m_first_segment.back(); }
    int stride() const { return m_stride; }
    /// The 4 Bezier control values (stride floats each) of a segment.
    const float* controls(int segment) const { return &m_controls[size_t(segment) * 4 * m_stride]; }
    const Bounds3f& curve_bound(int curve) const { return m_curve_bounds[curve]; }

    // Channel offsets within a control value; -1 when absent (then the constant applies).
    int ch_width = 3, ch_N = -1, ch_Cs = -1, ch_Os = -1;
    Color3f constant_Cs{1.0f}, constant_Os{1.0f};
    struct Extra {
        std::string name;
        int components;
        int channel;                // offset in the control value, or -1 when constant
        std::vector<float> value;   // the constant value
    };
    std::vector<Extra> extras;

private:
    std::vector<int> m_first_segment;  // per curve, plus one past the end
    std::shared_ptr<void> m_storage;  // owns m_controls
    float* m_controls = nullptr;      // total_segments() * 4 * m_stride floats
    std::vector<Bounds3f> m_curve_bounds;
    std::vector<int> m_source;  // request index per stored curve; empty: the identity
    int m_stride = 4;
};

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
