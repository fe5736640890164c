#include "reyes/polygons.h"

#include "reyes/patches.h"
#include "reyes/util/hash.h"

#include <fmt/format.h>

#include <array>
#include <numeric>

namespace tress {

namespace {

using Vec2d = glm::dvec2;

double cross2(const Vec2d& a, const Vec2d& b, const Vec2d& c) {
    return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

double signed_area(const std::vector<Vec2d>& p, const std::vector<int>& loop) {
    double a = 0.0;
    for (size_t i = 0; i < loop.size(); ++i) {
        const Vec2d& p0 = p[loop[i]];
        const Vec2d& p1 = p[loop[(i + 1) % loop.size()]];
        a += p0.x * p1.y - p1.x * p0.y;
    }
    return 0.5 * a;
}

// Closed triangle test for a counter-clockwise triangle.
bool in_triangle(const Vec2d& a, const Vec2d& b, const Vec2d& c, const Vec2d& p) {
    return cross2(a, b, p) >= 0.0 && cross2(b, c, p) >= 0.0 && cross2(c, a, p) >= 0.0;
}

// Splices a clockwise hole into the counter-clockwise outer ring through a mutually visible pair.
void bridge_hole(const std::vector<Vec2d>& p, std::vector<int>& ring, const std::vector<int>& hole) {
    // The hole's rightmost vertex M.
    size_t mi = 0;
    for (size_t i = 1; i < hole.size(); ++i)
        if (p[hole[i]].x > p[hole[mi]].x) mi = i;
    const Vec2d m = p[hole[mi]];
    // Nearest ring edge hit by the ray from M towards +x.
    double best_t = INFINITY;
    size_t best_edge = ring.size();
    Vec2d hit(0.0);
    for (size_t i = 0; i < ring.size(); ++i) {
        const Vec2d a = p[ring[i]], b = p[ring[(i + 1) % ring.size()]];
        if ((a.y > m.y) == (b.y > m.y) && !(a.y == m.y || b.y == m.y)) continue;
        if (a.y == b.y) continue;
        const double s = (m.y - a.y) / (b.y - a.y);
        if (s < 0.0 || s > 1.0) continue;
        const double x = a.x + s * (b.x - a.x);
        const double t = x - m.x;
        if (t >= 0.0 && t < best_t) {
            best_t = t;
            best_edge = i;
            hit = Vec2d(x, m.y);
        }
    }
    size_t pick;
    if (best_edge == ring.size()) {
        // No edge to the right (numerically odd input): join the nearest ring vertex.
        pick = 0;
        double best = INFINITY;
        for (size_t i = 0; i < ring.size(); ++i) {
            const double d = glm::length(p[ring[i]] - m);
            if (d < best) best = d, pick = i;
        }
    } else {
        const size_t ia = best_edge, ib = (best_edge + 1) % ring.size();
        pick = p[ring[ia]].x > p[ring[ib]].x ? ia : ib;
        const Vec2d cand = p[ring[pick]];
        if (cand != hit) {
            // A reflex ring vertex inside triangle (M, hit, cand) would block the view; take the
            // one with the smallest angle to the ray instead.
            Vec2d t0 = m, t1 = hit, t2 = cand;
            if (cross2(t0, t1, t2) < 0.0) std::swap(t1, t2);
            double best_angle = INFINITY, best_dist = INFINITY;
            for (size_t i = 0; i < ring.size(); ++i) {
                const Vec2d q = p[ring[i]];
                const Vec2d prev = p[ring[(i + ring.size() - 1) % ring.size()]];
                const Vec2d next = p[ring[(i + 1) % ring.size()]];
                if (cross2(prev, q, next) > 0.0 || q == cand || !in_triangle(t0, t1, t2, q))
                    continue;
                const Vec2d d = q - m;
                const double angle = std::atan2(std::abs(d.y), d.x);
                const double dist = glm::length(d);
                if (angle < best_angle || (angle == best_angle && dist < best_dist)) {
                    best_angle = angle;
                    best_dist = dist;
                    pick = i;
                }
            }
        }
    }
    // ring[..pick], hole from M round to M, ring[pick..]
    std::vector<int> merged(ring.begin(), ring.begin() + pick + 1);
    for (size_t k = 0; k <= hole.size(); ++k) merged.push_back(hole[(mi + k) % hole.size()]);
    merged.insert(merged.end(), ring.begin() + pick, ring.end());
    ring = std::move(merged);
}

void ear_clip(const std::vector<Vec2d>& p, std::vector<int> ring,
              std::vector<std::array<int, 3>>& triangles) {
    while (ring.size() > 3) {
        const size_t n = ring.size();
        size_t ear = n, convex_fallback = n;
        for (size_t i = 0; i < n && ear == n; ++i) {
            const int ia = ring[(i + n - 1) % n], ib = ring[i], ic = ring[(i + 1) % n];
            const Vec2d a = p[ia], b = p[ib], c = p[ic];
            const double turn = cross2(a, b, c);
            if (turn == 0.0) {
                ear = i;  // collinear: clipping it removes no area
                break;
            }
            if (turn < 0.0) continue;  // reflex
            if (convex_fallback == n) convex_fallback = i;
            bool empty = true;
            for (size_t k = 0; k < n && empty; ++k) {
                const Vec2d q = p[ring[k]];
                if (q == a || q == b || q == c) continue;
                if (in_triangle(a, b, c, q)) empty = false;
            }
            if (empty) ear = i;
        }
        if (ear == n) ear = convex_fallback == n ? 0 : convex_fallback;
        const int ia = ring[(ear + n - 1) % n], ib = ring[ear], ic = ring[(ear + 1) % n];
        if (cross2(p[ia], p[ib], p[ic]) > 0.0) triangles.push_back({ia, ib, ic});
        ring.erase(ring.begin() + ear);
    }
    if (ring.size() == 3 && cross2(p[ring[0]], p[ring[1]], p[ring[2]]) > 0.0)
        triangles.push_back({ring[0], ring[1], ring[2]});
}

}  // namespace

bool triangulate_polygon(const std::vector<std::vector<Vec2f>>& loops,
                         std::vector<std::array<int, 3>>& triangles) {
    triangles.clear();
    if (loops.empty() || loops[0].size() < 3) return false;
    std::vector<Vec2d> p;
    std::vector<std::vector<int>> rings;
    for (const auto& loop : loops) {
        std::vector<int> ring;
        for (const Vec2f& q : loop) {
            ring.push_back(static_cast<int>(p.size()));
            p.push_back(Vec2d(q));
        }
        rings.push_back(std::move(ring));
    }
    // Outer loop counter-clockwise; the triangles are flipped back at the end if it was not.
    const bool reversed = signed_area(p, rings[0]) < 0.0;
    if (reversed) std::reverse(rings[0].begin(), rings[0].end());
    if (signed_area(p, rings[0]) == 0.0) return false;
    std::vector<int> ring = rings[0];
    // Holes clockwise, bridged from right to left so later bridges cannot cross earlier ones.
    std::vector<size_t> holes;
    for (size_t h = 1; h < rings.size(); ++h) {
        if (rings[h].size() < 3 || signed_area(p, rings[h]) == 0.0) continue;
        if (signed_area(p, rings[h]) > 0.0) std::reverse(rings[h].begin(), rings[h].end());
        holes.push_back(h);
    }
    auto max_x = [&](size_t h) {
        double x = -INFINITY;
        for (int i : rings[h]) x = std::max(x, p[i].x);
        return x;
    };
    std::sort(holes.begin(), holes.end(), [&](size_t a, size_t b) { return max_x(a) > max_x(b); });
    for (size_t h : holes) bridge_hole(p, ring, rings[h]);
    ear_clip(p, ring, triangles);
    if (reversed)
        for (auto& t : triangles) std::swap(t[1], t[2]);
    return !triangles.empty();
}

void make_polygons(std::shared_ptr<const Attributes> attributes, uint64_t id,
                   const std::vector<int>& nloops_per_poly, const std::vector<int>& nverts_per_loop,
                   const std::vector<int>& indices, const PrimvarList& primvars,
                   std::vector<std::unique_ptr<Primitive>>& out, std::string* error) {
    auto fail = [&](const std::string& message) {
        if (error) *error = message;
    };
    if (error) error->clear();
    const PrimvarData* P = find_primvar(primvars, "P");
    if (!P || P->components != 3) return fail("polygons need a vertex point P");
    const int npoints = static_cast<int>(P->element_count());
    size_t total_loops = 0;
    for (int n : nloops_per_poly) {
        if (n < 1) return fail(fmt::format("polygon loop count {} is less than 1", n));
        total_loops += n;
    }
    if (total_loops != nverts_per_loop.size())
        return fail(fmt::format("{} loops declared but {} vertex counts given", total_loops,
                                nverts_per_loop.size()));
    size_t total_verts = 0;
    for (int n : nverts_per_loop) {
        if (n < 0) return fail(fmt::format("negative vertex count {}", n));
        total_verts += n;
    }
    if (total_verts != indices.size())
        return fail(fmt::format("{} loop vertices declared but {} indices given", total_verts,
                                indices.size()));
    for (int i : indices)
        if (i < 0 || i >= npoints)
            return fail(fmt::format("vertex index {} out of range [0, {})", i, npoints));

    std::string warnings;
    size_t loop_at = 0, vert_at = 0;
    for (size_t poly = 0; poly < nloops_per_poly.size(); ++poly) {
        // Gather the polygon's loops as (point index, facevarying index) pairs.
        std::vector<std::vector<int>> loops_idx, loops_fv;
        bool finite = true;
        for (int l = 0; l < nloops_per_poly[poly]; ++l, ++loop_at) {
            std::vector<int> idx, fv;
            for (int k = 0; k < nverts_per_loop[loop_at]; ++k, ++vert_at) {
                idx.push_back(indices[vert_at]);
                fv.push_back(static_cast<int>(vert_at));
                finite = finite && is_finite(P->vec3(indices[vert_at]));
            }
            loops_idx.push_back(std::move(idx));
            loops_fv.push_back(std::move(fv));
        }
        if (!finite) {
            warnings += fmt::format("{}polygon {} has non-finite points; skipped",
                                    warnings.empty() ? "" : "; ", poly);
            continue;
        }
        const std::vector<int>& outer = loops_idx[0];
        if (outer.size() < 3) continue;
        // Newell's normal of the outer loop gives the projection plane (works for concave loops).
        Vec3d normal(0.0);
        for (size_t i = 0; i < outer.size(); ++i) {
            const Vec3d a(P->vec3(outer[i])), b(P->vec3(outer[(i + 1) % outer.size()]));
            normal += Vec3d((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x),
                            (a.x - b.x) * (a.y + b.y));
        }
        const double len = glm::length(normal);
        if (!(len > 0.0)) continue;  // collapsed: no area
        Vec3f b1, b2;
        coordinate_system(Vec3f(normal / len), b1, b2);
        std::vector<std::vector<Vec2f>> loops2d;
        std::vector<int> flat_idx, flat_fv;
        for (size_t l = 0; l < loops_idx.size(); ++l) {
            std::vector<Vec2f> loop;
            for (size_t k = 0; k < loops_idx[l].size(); ++k) {
                const Vec3f q = P->vec3(loops_idx[l][k]);
                loop.push_back(Vec2f(glm::dot(q, b1), glm::dot(q, b2)));
                flat_idx.push_back(loops_idx[l][k]);
                flat_fv.push_back(loops_fv[l][k]);
            }
            loops2d.push_back(std::move(loop));
        }
        auto emit = [&](const std::array<int, 4>& corner, int piece) {
            // corner[] are positions in flat_idx for (0,0) (1,0) (0,1) (1,1).
            VariableLayout layout;
            layout.uniform = static_cast<int>(poly);
            layout.vertex.resize(4);
            for (int c = 0; c < 4; ++c) {
                layout.varying[c] = flat_idx[corner[c]];
                layout.vertex[c] = flat_idx[corner[c]];
                layout.facevarying[c] = flat_fv[corner[c]];
            }
            std::string var_error;
            SurfaceVariables vars = make_surface_variables(primvars, layout, &var_error);
            if (!var_error.empty() && warnings.find(var_error) == std::string::npos)
                warnings += (warnings.empty() ? "" : "; ") + var_error;
            auto patch = std::make_unique<BilinearPatch>(
                attributes, hash_combine({id, poly, static_cast<uint64_t>(piece)}),
                std::array<Vec3f, 4>{P->vec3(flat_idx[corner[0]]), P->vec3(flat_idx[corner[1]]),
                                     P->vec3(flat_idx[corner[2]]), P->vec3(flat_idx[corner[3]])});
            patch->set_variables(std::make_shared<const SurfaceVariables>(std::move(vars)));
            out.push_back(std::move(patch));
        };
        // A convex quad without holes is one bilinear patch: P00 = v0, P10 = v1, P01 = v3, P11 = v2.
        if (loops2d.size() == 1 && outer.size() == 4) {
            const auto& q = loops2d[0];
            double turns[4];
            for (int i = 0; i < 4; ++i)
                turns[i] = cross2(Vec2d(q[i]), Vec2d(q[(i + 1) % 4]), Vec2d(q[(i + 2) % 4]));
            const bool ccw = turns[0] > 0 && turns[1] > 0 && turns[2] > 0 && turns[3] > 0;
            const bool cw = turns[0] < 0 && turns[1] < 0 && turns[2] < 0 && turns[3] < 0;
            if (ccw || cw) {
                emit({0, 1, 3, 2}, 0);
                continue;
            }
        }
        std::vector<std::array<int, 3>> tris;
        triangulate_polygon(loops2d, tris);
        for (size_t t = 0; t < tris.size(); ++t)
            emit({tris[t][0], tris[t][1], tris[t][2], tris[t][2]}, static_cast<int>(t));
    }
    if (error) *error = warnings;
}

}  // namespace tress
