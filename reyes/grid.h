// A diced grid: nu x nv vertices (u fastest) in structure-of-arrays form, with the micropolygons
// being the (nu-1) x (nv-1) quads between neighbouring vertices. Positions and directions are in
// render space, which is camera space (left-handed, eye at the origin looking down +z).
// Ribbons from curves are grids two vertices wide in u (across) and n long in v (along).
// Thread-safety: a Grid is owned by one bucket task while it is built and shaded.
#pragma once

#include "reyes/util/bounds.h"
#include "reyes/util/math.h"

#include <cstdint>
#include <string>
#include <vector>

namespace tress {

struct Attributes;

enum class GridKind { surface, hair };

/// A named per-vertex float array (for primitive variables the shading stage may read, e.g. a
/// uniform "phiG" on Curves expanded to every vertex).
struct GridPrimvar {
    std::string name;
    int components = 1;
    std::vector<float> values;  ///< components floats per vertex
};

struct Grid {
    GridKind kind = GridKind::surface;
    int nu = 0, nv = 0;                 ///< vertices in u and v
    const Attributes* attributes = nullptr;
    uint64_t primitive_id = 0;          ///< stable id of the primitive the grid came from
    uint64_t grid_id = 0;               ///< stable id of this grid (from the split path)
    /// The occluder element the grid lies on (shadow rays skip it), when there is one.
    uint64_t occluder_key = 0;
    bool has_occluder_key = false;

    std::vector<Vec3f> P;               ///< position
    std::vector<Vec3f> N;               ///< unit shading normal (surfaces; for hair the ribbon normal)
    std::vector<Vec3f> T;               ///< unit tangent dP/dv root to tip (hair only)
    std::vector<float> u, v;            ///< surface parameters (curves: u across, v along)
    std::vector<float> width;           ///< hair width at the vertex (hair only)
    std::vector<Color3f> Cs, Os;        ///< colour and opacity
    std::vector<uint64_t> id;           ///< stable vertex id (for sample decorrelation)
    std::vector<GridPrimvar> primvars;  ///< extra variables for shading

    int vertex_count() const { return nu * nv; }
    int index(int iu, int iv) const { return iv * nu + iu; }
    /// Resizes every standard array to nu * nv vertices (T and width only for hair).
    void allocate(int nu_, int nv_, GridKind kind_);
    /// Returns every field to its default but keeps the standard arrays' storage, so a grid
    /// reused for the next dice only resizes them (the arrays' contents are unspecified).
    void recycle() {
        Grid fresh;
        fresh.P.swap(P), fresh.N.swap(N), fresh.T.swap(T), fresh.u.swap(u), fresh.v.swap(v);
        fresh.width.swap(width), fresh.Cs.swap(Cs), fresh.Os.swap(Os), fresh.id.swap(id);
        *this = std::move(fresh);
    }
    Bounds3f bound() const;
    const GridPrimvar* find_primvar(const std::string& name) const;
};

}  // namespace tress
