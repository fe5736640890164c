// The frame driver (Cook et al. 1987, with Pixie's and Aqsis' bucket refinements), band by band
// (a band is one row of buckets, top to bottom):
//  1. bound, cull and split the pieces waiting for the band until they are diceable (in
//     parallel), keeping for each leaf its raster bound, nearest depth and dice rate; a piece
//     whose bound starts in a later band waits there unsplit, so memory holds the leaves reaching
//     the current band, not the frame's;
//  2. render the band's buckets in parallel (TBB). A bucket takes the leaves and unsplit curve
//     pieces over its sample region nearest first, skips those behind its opaque samples
//     (occlusion culling: a hidden piece is culled without being split), opens a visible piece
//     (splits it once, whichever bucket asks first, its children shared by the buckets and bands
//     that reach them) and samples the shaded grid of the visible leaves. A leaf is diced and
//     shaded once, by the first bucket that needs it, and its grid is freed when the last bucket
//     it overlaps is done with it;
//  3. filter each bucket's samples into its own pixels.
// Shading is deferred: a lit grid is lit at the resolve of the buckets whose visible samples need
// it, in fixed chunks of rows, each once (reyes/shade.h), and a bucket releases the grids it
// sampled after its resolve.
// Every random number comes from stable ids and depth ties break by the leaf's stable id, so the
// image is the same for any thread count, bucket size and bucket order.
#pragma once

#include "reyes/image.h"
#include "reyes/scene.h"
#include "shading/integrator.h"

#include <functional>

namespace tress {

struct RenderSettings {
    int threads = 0;  ///< 0: all cores
    /// Called with (buckets done, buckets in all) after each bucket; may be empty.
    std::function<void(int, int)> progress;
    /// Tests and benchmarks: false lights every lit grid whole at dicing instead of only the
    /// chunks the image needs at resolve (the image is the same).
    bool defer_lighting = true;
    /// Rows of vertices per lighting chunk (0: ShadeContext's default); the image is the same.
    int lighting_chunk_rows = 0;
    /// Curve pieces whose sample regions cover at most this many buckets wait unsplit in the
    /// bucket lists and are split only where a bucket finds them visible (0: every piece is
    /// split down to leaves before the buckets, the pipeline before; the image is the same).
    int defer_piece_buckets = k_default_defer_piece_buckets;
    static constexpr int k_default_defer_piece_buckets = 32;
    /// Tests and benchmarks: how shadow rays reach Embree (IntegratorSettings::batching; the
    /// image is the same), and the mis pilot on, or off for session 2's fixed split, and shared
    /// by grids of one cell, or run per grid (IntegratorSettings::mis_pilot, shared_mis_pilot).
    /// The occlusion scene's build options are the scene's (RenderOptions::occlusion).
    RayBatching ray_batching = RayBatching::grid;
    bool mis_pilot = true;
    bool shared_mis_pilot = true;
};

/// Renders the scene's camera view; the image has R, G, B, A and the scene's AOV channels, the
/// size of the crop window.
Image render(const Scene& scene, const RenderSettings& settings);

}  // namespace tress
