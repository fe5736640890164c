// SubdivisionMesh "catmull-clark" (RISpec 3.2 §5.4) on OpenSubdiv 3.5's Bfr: the cage becomes a
// Far::TopologyRefiner (creases as edge chains, corners, holes, interpolateboundary as the vertex
// boundary rule), and every face with a limit surface becomes one primitive (a non-quad face one
// per quadrangulated sub-face, in Bfr's normalised sub-face coordinates) evaluating the exact
// LIMIT surface with Bfr::Surface::Evaluate (Catmull & Clark 1978; Bfr: regular faces as bicubic
// B-spline patches, irregular ones as adaptively refined patches with Gregory end caps). Vertex
// data (Cs...) is evaluated on the same limit surface, varying data linearly on Bfr's varying
// surface, facevarying data linearly per face corner (a face-varying channel, FVAR_LINEAR_ALL).
// Bounds: a whole face is bounded by the box of its Bfr patch points, which contains its control
// points (Catmull-Clark and crease rules are convex combinations, and Bfr's Gregory and Bezier
// pieces lie in the hull of their patch points), so it is conservative; a split piece uses that
// box intersected with the box of a 9x9 sample of the piece padded by its largest second
// difference (8x the interpolation error of a smooth surface) - tested, not proven.
#pragma once

#include "reyes/primitive.h"
#include "reyes/primvars.h"

#include <memory>
#include <string>
#include <vector>

namespace tress {

/// The tags of a SubdivisionMesh request, decoded.
struct SubdivTags {
    struct Crease {
        std::vector<int> chain;  ///< vertex indices; consecutive pairs are creased edges
        float sharpness = 0.0f;  ///< >= 10 is infinitely sharp
    };
    enum class Boundary { none, edge_and_corner, edge_only };
    std::vector<Crease> creases;
    std::vector<int> corners;
    std::vector<float> corner_sharpness;  ///< one per corner vertex
    std::vector<int> holes;               ///< face indices
    Boundary boundary = Boundary::none;   ///< none: boundary faces have no limit surface
};

/// Decodes RIB tag arrays ("interpolateboundary", "crease", "corner", "hole"; nargs with two
/// counts per tag as in RISpec 3.2, or three with a string count). Unknown tags and
/// "facevaryinginterpolateboundary" are ignored and named in *warnings. Returns false and sets
/// *error when the argument counts do not match the arrays.
bool parse_subdiv_tags(const std::vector<std::string>& tags, const std::vector<int>& nargs,
                       const std::vector<int>& intargs, const std::vector<float>& floatargs,
                       SubdivTags& out, std::string* error, std::vector<std::string>* warnings);

/// Builds one primitive per face (per sub-face for non-quads) with a limit surface. `primvars`
/// holds P (vertex point, render space, npoints) and other variables: constant 1, uniform one per
/// face, varying and vertex one per point, facevarying one per face vertex. Invalid topology or
/// counts set *error and add nothing; faces touching non-finite points are skipped (named in
/// *error).
void make_subdivision_mesh(std::shared_ptr<const Attributes> attributes, uint64_t id,
                           const std::vector<int>& nverts, const std::vector<int>& indices,
                           const SubdivTags& tags, const PrimvarList& primvars,
                           std::vector<std::unique_ptr<Primitive>>& out, std::string* error);

}  // namespace tress
