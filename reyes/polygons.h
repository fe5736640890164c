// Polygon, GeneralPolygon, PointsPolygons and PointsGeneralPolygons (RISpec 3.2 §5.1): every
// polygon (an outer loop and optional hole loops) is projected onto its Newell-normal plane,
// holes are bridged into the outer loop (Eberly, "Triangulation by Ear Clipping", 2002, §3: the
// rightmost hole vertex joined to a mutually visible outer vertex), and the resulting simple
// polygon is ear-clipped. A convex single-loop quad stays one bilinear piece; every other polygon
// becomes bilinear pieces degenerate into triangles (corners a, b, c, c, which interpolates
// barycentrically). Triangles keep the input winding, so dP/du x dP/dv follows RISpec's
// orientation: vertices clockwise as seen from the front (left-handed) face the viewer.
#pragma once

#include "reyes/primitive.h"
#include "reyes/primvars.h"

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace tress {

/// One 2-D triangulation: triangles as index triples into the concatenated loops (outer loop
/// first, then holes). Exposed for tests.
/// `loops[k]` are the 2-D points of loop k. Returns false when nothing could be triangulated.
bool triangulate_polygon(const std::vector<std::vector<Vec2f>>& loops,
                         std::vector<std::array<int, 3>>& triangles);

/// Converts a polygon request into bilinear pieces appended to `out`.
/// nloops_per_poly: loops of each polygon (1 for Polygon / PointsPolygons); nverts_per_loop:
/// vertices of each loop; indices: point index of each loop vertex; primvars: P (vertex point,
/// render space) and other variables (constant 1, uniform one per polygon, varying and vertex one
/// per point, facevarying one per loop vertex). Invalid counts or indices set *error and add
/// nothing; polygons with non-finite points are skipped (named in *error); collapsed polygons add
/// nothing.
void make_polygons(std::shared_ptr<const Attributes> attributes, uint64_t id,
                   const std::vector<int>& nloops_per_poly, const std::vector<int>& nverts_per_loop,
                   const std::vector<int>& indices, const PrimvarList& primvars,
                   std::vector<std::unique_ptr<Primitive>>& out, std::string* error);

}  // namespace tress
