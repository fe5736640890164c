// The pipeline's shading step, split in two for deferred shading (issue #5). At dicing,
// shade_grid() computes everything that needs no lighting: raster positions, band bounds,
// opacity, Surface "constant" and emitter colours and the geometric AOVs (a colour or opacity
// that every vertex has bit for bit is stored once, and a lit ribbon shaded along its centre
// line keeps one colour per row: the hider reads them with the same arithmetic as one per
// vertex, docs/design.md "Memory"). A lit grid keeps, in its DeferredLighting, the vertex data
// the integrator reads (not the Grid), and is lit later, in fixed chunks of rows of vertices, by
// light_chunks() for the chunks a bucket's visible samples
// need: each chunk once (a thread claims it atomically; the chunks one call claims, of every
// grid a bucket needs, are lit together in one Integrator::shade_jobs() call with one shadow-ray
// stream, runs of consecutive chunks as ranges), with the mis splits its pilot chose once on the
// whole grid
// (Integrator::choose_splits), so a vertex's colour is the same whichever bucket asks first and
// equals what one shade() call on the whole grid writes. Lit materials are handed to the
// shading/ integrator as ShadingBatch views.
// Thread-safety: shade_grid() may run concurrently on different grids, light_chunks()
// concurrently on any grids and chunks.
#pragma once

#include "reyes/grid.h"
#include "reyes/util/math.h"
#include "shading/integrator.h"

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace tress {

struct Scene;

/// An AOV the render writes: its name (as --aov takes it), channel names in the image and how many
/// floats per vertex it carries.
struct AovSpec {
    std::string name;
    std::vector<std::string> channels;
};

/// The AOVs the pipeline can compute, by --aov name: geometric (P, N, tangent, u, v, depth,
/// gridid, Cs) and lighting (lobe_R, lobe_TT, lobe_TRT, lobe_G, diffuse, unshadowed, samples,
/// light_<handle>). Returns false for an unknown name.
bool make_aov_spec(const std::string& name, const LightList& lights, AovSpec& out);

/// A lit grid's state until it is freed: what the integrator reads, the mis splits and one
/// atomic state per chunk (defined in shade.cpp).
struct DeferredLighting;

/// What the hider needs of a shaded grid.
struct ShadedGrid {
    int nu = 0, nv = 0;
    uint64_t grid_id = 0;
    std::vector<Vec3f> raster;   ///< raster x, y and camera depth z per vertex
    /// Colour (not premultiplied) per vertex, or empty when every vertex has the colour
    /// `Ci_shared` (a grid that needs no lighting whose vertices' colours are equal bit for bit
    /// stores it once: half of its memory), or one per row of a ribbon lit along its centre line
    /// (colour_shift 1: both vertices of a row have its colour). Lit grids: written by
    /// light_chunks() by the one thread that claimed the chunk (hence mutable), valid for a
    /// vertex only after its chunk is lit. Read it through colours(), colour_mask() and
    /// colour_shift.
    mutable std::vector<Color3f> Ci;
    /// Opacity per vertex; empty when the grid is opaque or when every vertex has the opacity
    /// `Oi_shared` (equal bit for bit). Read it through opacities() and opacity_mask().
    std::vector<Color3f> Oi;
    Color3f Ci_shared{0.0f};  ///< every vertex's colour when Ci is empty
    Color3f Oi_shared{1.0f};  ///< every vertex's opacity when Oi is empty (and !opaque)
    int colour_shift = 0;     ///< Ci holds one colour per 2^colour_shift vertices (0 or 1)
    /// aov_stride floats per vertex; the lighting AOVs of a lit grid are written with Ci.
    mutable std::vector<float> aov;
    int aov_stride = 0;
    bool opaque = true;  ///< every vertex opacity is (1, 1, 1), and Oi is empty
    Bounds2f raster_bound;
    float zmin = 0.0f;
    /// Raster x-y bound of the vertices of each band of k_band_rows micropolygon rows (rows
    /// [b * k_band_rows, (b + 1) * k_band_rows] of vertices, clamped), ignoring NaN coordinates:
    /// it contains the bound of every micropolygon of the band whose vertices are finite, so the
    /// hider skips a band outside its bucket without looking at its micropolygons.
    std::vector<Bounds2f> band_bounds;
    static constexpr int k_band_rows = 8;
    /// Lit grids whose lighting is deferred: the state light_chunks() reads; null otherwise
    /// (every Ci is final). Copies share it.
    std::shared_ptr<DeferredLighting> deferred;
    /// Rows of vertices per lighting chunk (deferred grids only).
    int chunk_rows = 1;

    /// The lighting chunk vertex `vertex` belongs to (deferred grids).
    int chunk_of(int vertex) const { return vertex / nu / chunk_rows; }
    /// Vertex v's colour is colours()[(v & colour_mask()) >> colour_shift]: the array, or the
    /// shared colour with a mask of 0 (the same arithmetic on the same bits either way).
    const Color3f* colours() const { return Ci.empty() ? &Ci_shared : Ci.data(); }
    size_t colour_mask() const { return Ci.empty() ? 0 : ~size_t(0); }
    /// Vertex v's colour (colours(), colour_mask() and colour_shift in one call).
    const Color3f& colour(int v) const {
        return colours()[(size_t(v) & colour_mask()) >> colour_shift];
    }
    /// Vertex v's opacity is opacities()[v & opacity_mask()] (grids that are not opaque).
    const Color3f* opacities() const { return Oi.empty() ? &Oi_shared : Oi.data(); }
    size_t opacity_mask() const { return Oi.empty() ? 0 : ~size_t(0); }
    size_t memory_bytes() const;
};

struct ShadeContext {
    const Scene* scene = nullptr;
    const Integrator* integrator = nullptr;  ///< lights the lit materials; null: no lights
    std::vector<AovSpec> aovs;  ///< in channel order
    int aov_floats = 0;         ///< total floats per vertex over all AOVs
    AovLayout lighting;         ///< where the integrator writes its AOVs
    /// The (offset, floats) ranges of the lighting AOVs in a vertex's record.
    std::vector<std::pair<int, int>> lighting_ranges;
    /// Lit grids: light them at resolve, chunk by chunk, as the image needs them (default), or
    /// false: every chunk at dicing (the same colours; for tests and benchmarks).
    bool defer_lighting = true;
    /// Rows of vertices per lighting chunk (hair ribbons: rows of the centre line). One row
    /// lights the fewest vertices (20k-strand lit frame: 4.1 M at 1 row, 4.6 M at 2, 5.1 M at 4,
    /// 7.8 M whole grids, 9.9 M before deferral); a chunk's overhead is small beside a vertex's
    /// shadow rays.
    int chunk_rows = k_default_chunk_rows;
    static constexpr int k_default_chunk_rows = 1;

    /// Fills aovs' offsets into `lighting` (call after aovs is final).
    void layout_aovs(const LightList& lights);
};

/// Fills g.band_bounds from g.raster, g.nu and g.nv (shade_grid calls it).
void compute_band_bounds(ShadedGrid& g);

/// Fills `out` from `grid`: everything but lighting; a lit grid's lighting is prepared and left
/// to light_chunks(), or when ctx.defer_lighting is false done here by one Integrator::shade()
/// call on the whole grid (the pipeline before deferral; `out` is then not deferred). `ctx`
/// must outlive `out`.
void shade_grid(const Grid& grid, const ShadeContext& ctx, ShadedGrid& out);

/// Number of lighting chunks of a grid (0 unless it is deferred).
int lighting_chunk_count(const ShadedGrid& g);

/// Lights the given chunks of a deferred grid (each once, whichever thread asks first; the
/// unlit ones in one integrator call; a call returns when they are all lit); nothing for a grid
/// that is not deferred.
void light_chunks(const ShadedGrid& g, std::span<const int> chunks);

/// Some lighting chunks of one grid.
struct GridChunks {
    const ShadedGrid* grid = nullptr;
    std::span<const int> chunks;
};
/// light_chunks() of several grids at once: the chunks nobody has claimed, of every grid, in
/// one Integrator::shade_jobs() call (one shadow-ray stream; a bucket's grids trace their rays
/// together), each vertex with the colour a light_chunks() call per grid gives, bit for bit.
void light_chunks(std::span<const GridChunks> grids);

/// Lights every chunk of a deferred grid.
void light_all_chunks(const ShadedGrid& g);

}  // namespace tress
