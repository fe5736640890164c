// The converted control data of a RiCurves request (CurveData), built once per request at scene
// load and shared by every piece split from it: every segment of every curve becomes the four
// cubic Bezier control values of all of its channels (P, width, N, Cs, Os, extra primitive
// variables; RISpec basis -> Bezier, linear and varying data degree-elevated), so splitting is
// de Casteljau on one array and dicing evaluates one polynomial form. A request of more than
// k_spatial_min_curves curves is stored in 3-D Morton order of its curves' control-hull centres
// (Morton 1966; ranges of curves then form a bounding volume hierarchy as in Lauterbach et al.
// 2009), with the request index kept per curve for ids. The controls of one scene load come from
// a ControlArena of huge-page blocks. reyes/curves.h splits and dices the pieces.
// Thread-safety: build() may run concurrently for different requests (each with its own arena or
// none); a built CurveData is immutable.
#pragma once

#include "reyes/basis.h"
#include "reyes/primvars.h"
#include "reyes/util/bounds.h"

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

}  // namespace tress
