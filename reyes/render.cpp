#include "reyes/render.h"

#include "reyes/film.h"
#include "reyes/grid_pool.h"
#include "reyes/hider.h"
#include "reyes/shade.h"
#include "reyes/split.h"
#include "reyes/util/check.h"
#include "reyes/util/hash.h"
#include "reyes/util/log.h"
#include "reyes/util/stats.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_for_each.h>
#include <tbb/task_arena.h>

#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

namespace tress {

namespace {

const stats::Counter s_primitives("geometry/primitives");
const stats::Counter s_leaves("geometry/diceable pieces");
const stats::Counter s_grids("grids/diced");
const stats::Counter s_grid_vertices("grids/vertices");
const stats::Counter s_culled_occlusion("grids/culled by occlusion (bucket visits)");
const stats::Counter s_never_diced("grids/never diced (hidden in every bucket)");
const stats::Counter s_nodes("geometry/pieces waiting unsplit in the bucket lists");
const stats::Counter s_opened("geometry/pieces opened in the buckets");
const stats::Counter s_culled_pieces("geometry/pieces culled unsplit (bucket visits)");
const stats::Counter s_never_opened("geometry/pieces never opened (hidden in every bucket)");
// Children whose bound pokes out of their piece's: culling the piece would not be exact. Zero
// for the kinds that wait unsplit (LeafCollector::defers()); tests check it.
const stats::Counter s_outside("geometry/children outside their piece's bound");
const stats::Counter s_pixel_samples("hider/pixel samples");
const stats::Counter s_buckets("hider/buckets");
const stats::Counter s_peak_pieces("memory/peak leaves and waiting pieces in flight");
const stats::Counter s_peak_entries("memory/peak bucket entries of a band");
const stats::Counter s_peak_grid_bytes("memory/peak shaded grids in flight", stats::Kind::bytes);
// Leaf and piece records (in their blocks), the band's records of the leaves and pieces in
// flight and its bucket lists, the children of opened pieces, and the pieces waiting for a later
// band, counted from the records' sizes at the largest band.
const stats::Counter s_peak_split_bytes("memory/peak leaves, pieces and bucket lists",
                                        stats::Kind::bytes);
const stats::Counter s_time_split("time/bound+split", stats::Kind::time_ns);
const stats::Counter s_time_dice("time/dice", stats::Kind::time_ns);
// Thread time of the buckets splitting the pieces they open (time/bound+split is the split
// stage's wall time).
const stats::Counter s_time_open("time/open pieces (thread)", stats::Kind::time_ns);
// Thread time of the buckets' leaf loops (occlusion tests and sampling, less dicing and
// shading) and of resolving the samples.
const stats::Counter s_time_hide("time/hide", stats::Kind::time_ns);
const stats::Counter s_time_filter("time/filter", stats::Kind::time_ns);
const stats::Counter s_time_buckets("time/buckets (wall)", stats::Kind::time_ns);
const stats::Counter s_time_occluders("time/occlusion scene", stats::Kind::time_ns);
const stats::Counter s_time_release("time/memory release", stats::Kind::time_ns);

std::vector<AovSpec> aov_specs(const Scene& scene) {
    std::vector<AovSpec> specs;
    for (const std::string& name : scene.options.aovs) {
        AovSpec spec;
        if (std::any_of(specs.begin(), specs.end(), [&](const AovSpec& s) { return s.name == name; }))
            continue;
        if (make_aov_spec(name, scene.lights, spec)) specs.push_back(std::move(spec));
        else log::warning("unknown AOV \"{}\" ignored", name);
    }
    return specs;
}

/// The Embree scene of every shadow caster, when some light casts shadows and something casts.
std::unique_ptr<OcclusionScene> build_occlusion(const Scene& scene, tbb::task_arena& arena) {
    bool shadows = false;
    for (int i = 0; i < scene.lights.size(); ++i) shadows |= scene.lights.light(i).casts_shadows();
    if (!shadows) return nullptr;
    const stats::ScopedTimer timer(s_time_occluders);
    OccluderSet set;
    for (const auto& p : scene.primitives)
        if (p->attributes().casts_shadows) p->add_occluders(set);
    if (set.empty()) return nullptr;
    std::string error;
    std::unique_ptr<OcclusionScene> occlusion;
    arena.execute([&] { occlusion = OcclusionScene::build(set, &error, scene.options.occlusion); });
    if (!occlusion) log::error("shadows disabled: {}", error);
    return occlusion;
}

}  // namespace

Image render(const Scene& scene, const RenderSettings& settings) {
    const Camera& camera = *scene.camera;
    const RenderOptions& options = scene.options;
    const int threads = settings.threads > 0 ? settings.threads
                                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    tbb::task_arena arena(threads);

    DiceContext ctx;
    ctx.camera = &camera;
    ctx.max_grid_size = std::max(1, options.grid_size);

    // Pixels that receive samples: the crop window grown by the filter radius, inside the image.
    const int pad_x = static_cast<int>(std::ceil(options.filter.radius_x()));
    const int pad_y = static_cast<int>(std::ceil(options.filter.radius_y()));
    const int cx0 = camera.crop_x0(), cx1 = camera.crop_x1();
    const int cy0 = camera.crop_y0(), cy1 = camera.crop_y1();
    Image image;
    ShadeContext sctx;
    sctx.scene = &scene;
    sctx.aovs = aov_specs(scene);
    std::vector<std::string> channels = {"R", "G", "B", "A"};
    for (const AovSpec& a : sctx.aovs) {
        channels.insert(channels.end(), a.channels.begin(), a.channels.end());
        sctx.aov_floats += static_cast<int>(a.channels.size());
    }
    image.allocate(std::max(cx1 - cx0, 0), std::max(cy1 - cy0, 0), channels);
    if (image.width == 0 || image.height == 0) return image;
    sctx.layout_aovs(scene.lights);
    sctx.defer_lighting = settings.defer_lighting;
    if (settings.lighting_chunk_rows > 0) sctx.chunk_rows = settings.lighting_chunk_rows;

    // Lighting: the occlusion scene and the integrator, only when the scene has lights.
    std::unique_ptr<OcclusionScene> occlusion;
    std::unique_ptr<Integrator> integrator;
    if (!scene.lights.empty()) {
        occlusion = build_occlusion(scene, arena);
        IntegratorSettings is;
        if (auto s = parse_strategy(options.strategy)) is.strategy = *s;
        else log::warning("unknown strategy \"{}\"; using mis", options.strategy);
        is.seed = options.seed;
        is.samples_override = options.light_samples_override;
        is.shadow_roulette = options.shadow_roulette;
        is.batching = settings.ray_batching;
        is.mis_pilot = settings.mis_pilot;
        is.shared_mis_pilot = settings.shared_mis_pilot;
        integrator = std::make_unique<Integrator>(scene.lights, occlusion.get(), is);
        sctx.integrator = integrator.get();
    }
    const Bounds2f region(Vec2f(std::max(cx0 - pad_x, 0), std::max(cy0 - pad_y, 0)),
                          Vec2f(std::min(cx1 + pad_x, camera.xres()), std::min(cy1 + pad_y, camera.yres())));

    // Buckets over the crop window, rendered band (row of buckets) by band.
    const int bw = std::max(1, options.bucket_width), bh = std::max(1, options.bucket_height);
    const int nbx = (cx1 - cx0 + bw - 1) / bw, nby = (cy1 - cy0 + bh - 1) / bh;
    const int nbuckets = nbx * nby;
    const BandMap bands{cy0, bh, nby, pad_y};
    const ColumnMap columns{cx0, bw, nbx, pad_x};
    LeafCollector collector(scene, ctx, region, bands, columns,
                            std::max(0, settings.defer_piece_buckets));
    s_primitives.add(static_cast<int64_t>(scene.primitives.size()));
    // pending[band]: pieces not split yet because their bound starts in that band.
    std::vector<std::vector<Piece>> pending(nby);
    for (const auto& p : scene.primitives)
        // Camera-invisible primitives still cast shadows (the occlusion scene has them).
        if (p->attributes().camera_visible)
            pending[0].push_back(Piece{PieceHandle::borrowed(p.get()), 0, 0});
    std::vector<BucketEntry> active;  // the leaves and pieces whose bands reach the current band
    // pending_entries[band]: children of opened pieces whose first band is that later band.
    std::vector<std::vector<BucketEntry>> pending_entries(nby);
    int64_t pending_entry_count = 0;
    // The leaves over each bucket column of the band, in one part per thread that listed them:
    // indices into `active` (4 bytes per leaf and column; each bucket copies the entries it
    // sorts into its worker's reused list, so the band holds no copy of an entry per bucket).
    tbb::enumerable_thread_specific<std::vector<std::vector<uint32_t>>> column_parts(
        [nbx] { return std::vector<std::vector<uint32_t>>(nbx); });

    HiderSettings hs;
    hs.samples_x = std::max(1, options.pixel_samples_x);
    hs.samples_y = std::max(1, options.pixel_samples_y);
    hs.seed = options.pixel_seed.value_or(options.seed);
    hs.aov_floats = sctx.aov_floats;
    hs.near_clip = camera.near_clip();
    hs.far_clip = camera.far_clip();
    if (const EnvironmentLight* env = scene.lights.environment(); env && env->camera_visible()) {
        // Camera rays that hit nothing see the environment (camera space is render space).
        hs.background = [env, &camera](Vec2f raster) {
            return env->radiance(camera.camera_ray_direction(raster));
        };
    }
    FilmSettings film;
    film.filter = options.filter;
    film.table = std::make_shared<const FilterTable>(options.filter);
    film.gain = options.exposure_gain;
    film.gamma = options.exposure_gamma;
    film.crop_x0 = cx0;
    film.crop_y0 = cy0;

    std::atomic<int64_t> grid_bytes{0}, peak_grid_bytes{0}, diced{0};
    // The children arrays of the pieces opened and not yet handed on (bytes), pieces opened.
    std::atomic<int64_t> child_bytes{0}, opened{0};
    // The threads' leaves and pieces (their blocks by last band), made by the split stage and by
    // the buckets that open pieces.
    tbb::enumerable_thread_specific<SplitOutput> locals;
    std::atomic<int> next_bucket{0}, done_buckets{0};
    // Grids are freed by bucket column: a leaf's grid once every bucket of its last band up to
    // its last column is done (the band's buckets are taken left to right, so this lags the
    // last visit by a bucket or two). `to_free[bx]` is written by bucket bx alone, and read by
    // whichever thread moves `done_prefix` past it (under `done_mutex`).
    std::mutex done_mutex;
    std::vector<char> column_done(static_cast<size_t>(nbx), 0);
    int done_prefix = 0;
    std::vector<std::vector<Leaf*>> to_free(static_cast<size_t>(nbx));
    // A freed grid goes back to the pool with its arrays, for a later grid of its size.
    ShadedGridPool grid_pool;
    auto free_grid = [&](Leaf& leaf) {
        const ShadedGrid* g = leaf.grid();
        if (!g) return;
        grid_bytes -= static_cast<int64_t>(g->memory_bytes());
        leaf.ready.store(nullptr, std::memory_order_relaxed);
        grid_pool.release(g);
    };
    // What a worker loop reuses from bucket to bucket (allocated once per loop, not per bucket).
    struct Scratch {
        std::optional<BucketHider> hider;
        std::vector<BucketEntry> list;
        std::vector<BucketEntry> heap;  // the children of the pieces opened, nearest on top
        std::vector<Leaf*> freeing;
    };
    auto render_bucket = [&](int bx, int by, Scratch& scratch) {
        enable_flush_to_zero();
        const int x0 = cx0 + bx * bw, y0 = cy0 + by * bh;
        const int x1 = std::min(x0 + bw, cx1), y1 = std::min(y0 + bh, cy1);
        const int hx0 = std::max(x0 - pad_x, 0), hy0 = std::max(y0 - pad_y, 0);
        const int hx1 = std::min(x1 + pad_x, camera.xres());
        const int hy1 = std::min(y1 + pad_y, camera.yres());
        // One hider per worker loop, reset for each bucket (its arrays are reused).
        if (scratch.hider) scratch.hider->reset(hx0, hy0, hx1, hy1);
        else scratch.hider.emplace(hs, hx0, hy0, hx1, hy1);
        BucketHider& hider = *scratch.hider;
        std::vector<BucketEntry>& list = scratch.list;
        list.clear();
        {
            size_t total = 0;
            for (const auto& parts : column_parts) total += parts[bx].size();
            list.reserve(total);
            for (auto& parts : column_parts) {
                // The indices ascend but the entries of one column are spread over the band's
                // list (split order): prefetched ahead, both lines a 40-byte entry may touch.
                const std::vector<uint32_t>& index = parts[bx];
                constexpr size_t k_prefetch = 16;
                for (size_t j = 0; j < index.size(); ++j) {
                    if (j + k_prefetch < index.size()) {
                        const char* ahead =
                            reinterpret_cast<const char*>(&active[index[j + k_prefetch]]);
                        __builtin_prefetch(ahead);
                        __builtin_prefetch(ahead + sizeof(BucketEntry) - 1);
                    }
                    list.push_back(active[index[j]]);
                }
                // Freed, not kept for the next band: kept capacities would add up to more than
                // the largest band's entries.
                std::vector<uint32_t>().swap(parts[bx]);
            }
        }
        // Entries have distinct (zmin, order) keys, so the sorted list does not depend on the
        // parts' order (pieces share their request's id, but a piece never samples: which of two
        // with one key goes first changes nothing).
        std::sort(list.begin(), list.end(),
                  [](const BucketEntry& a, const BucketEntry& c) { return nearer(a, c); });
        int64_t culled = 0, culled_pieces = 0;
        std::vector<Leaf*>& mine_to_free = to_free[size_t(bx)];
        // time/hide is this loop's time less the dicing and shading done in it (two clock reads
        // per bucket and per grid diced, not per leaf sampled).
        using Clock = std::chrono::steady_clock;
        const Clock::time_point loop_start = Clock::now();
        Clock::duration diced_in_loop{};
        // Occlusion only grows as the bucket samples (pixel depths only fall), so an entry found
        // occluded k_ahead entries early is still occluded when it is reached: it is culled then
        // without a second test, and only the entries still visible ahead have their leaf and
        // grid prefetched (the leaves come from all over memory; most entries are culled).
        constexpr size_t k_ahead = 12, k_ring = 16;
        static_assert(k_ahead < k_ring && (k_ring & (k_ring - 1)) == 0);
        bool ahead_occluded[k_ring];
        auto look_ahead = [&](size_t i) {
            const BucketEntry& a = list[i];
            const bool occ = hider.occluded(a.raster, a.zmin);
            ahead_occluded[i & (k_ring - 1)] = occ;
            if (!occ) __builtin_prefetch(reinterpret_cast<const void*>(a.item & ~uintptr_t(1)));
        };
        for (size_t i = 0; i < std::min(k_ahead, list.size()); ++i) look_ahead(i);
        // The sorted list merged with the heap of the opened pieces' children: a child's key is
        // after its piece's (its depth is not nearer than the piece's padded depth), so the
        // entries come out in the order of the list of every leaf, which the pipeline that
        // splits everything sorts, and a culled piece's leaves would all have been culled.
        std::vector<BucketEntry>& heap = scratch.heap;
        heap.clear();
        auto farther = [](const BucketEntry& a, const BucketEntry& c) { return nearer(c, a); };
        size_t k = 0;
        for (;;) {
            BucketEntry e;
            bool occ_ahead = false;
            if (k < list.size() && (heap.empty() || nearer(list[k], heap.front()))) {
                e = list[k];
                occ_ahead = ahead_occluded[k & (k_ring - 1)];
                if (k + k_ahead < list.size()) look_ahead(k + k_ahead);
                // A grid this bucket has still to visit is alive (it is freed after this bucket).
                if (k + 3 < list.size() && !ahead_occluded[(k + 3) & (k_ring - 1)] &&
                    !list[k + 3].is_piece()) {
                    const Leaf& next = *list[k + 3].leaf();
                    if (const ShadedGrid* g = next.ready.load(std::memory_order_acquire)) {
                        __builtin_prefetch(g);
                        __builtin_prefetch(next.ready_raster);
                        __builtin_prefetch(next.ready_bands);
                    }
                }
                ++k;
            } else if (!heap.empty()) {
                std::pop_heap(heap.begin(), heap.end(), farther);
                e = heap.back();
                heap.pop_back();
            } else {
                break;
            }
            if (occ_ahead || hider.occluded(e.raster, e.zmin)) {
                ++(e.is_piece() ? culled_pieces : culled);
                continue;
            }
            if (e.is_piece()) {
                // Visible: split once (whichever bucket asks first), and take the children that
                // this bucket's list of every leaf would hold.
                PieceNode& node = *e.node();
                open_once(node, [&] {
                    const Clock::time_point open_start = Clock::now();
                    child_bytes += static_cast<int64_t>(
                        collector.open(node, e, by, locals.local()));
                    ++opened;
                    const Clock::duration took = Clock::now() - open_start;
                    s_time_open.add(
                        std::chrono::duration_cast<std::chrono::nanoseconds>(took).count());
                    diced_in_loop += took;
                });
                for (uint32_t c = 0; c < node.child_count; ++c) {
                    const BucketEntry& ce = node.children()[c];
                    if (ce.first_band > by || by > ce.last_band(bands)) continue;
                    if (const Vec2i cols = ce.columns(columns); cols.x <= bx && bx <= cols.y) {
                        heap.push_back(ce);
                        std::push_heap(heap.begin(), heap.end(), farther);
                    }
                }
                continue;
            }
            Leaf& leaf = *e.leaf();
            dice_once(leaf, [&] {
                const Clock::time_point dice_start = Clock::now();
                // One grid per thread, reused, so dicing only resizes its arrays (a fresh one if
                // shading ever lets this thread run another bucket's dicing inside it).
                thread_local Grid reused;
                thread_local bool busy = false;
                Grid fresh;
                const bool mine = !busy;
                Grid& grid = mine ? reused : fresh;
                busy = true;
                grid.recycle();
                {
                    const stats::ScopedTimer timer(s_time_dice);
                    leaf.piece->dice(ctx, leaf.rate, grid);
                }
                s_grids.add();
                s_grid_vertices.add(grid.vertex_count());
                ++diced;
                std::unique_ptr<ShadedGrid> shaded = grid_pool.acquire(grid.vertex_count());
                shade_grid(grid, sctx, *shaded);
                const int64_t now = grid_bytes += static_cast<int64_t>(shaded->memory_bytes());
                int64_t peak = peak_grid_bytes.load();
                while (now > peak && !peak_grid_bytes.compare_exchange_weak(peak, now)) {
                }
                leaf.ready_raster = shaded->raster.data();
                leaf.ready_bands = shaded->band_bounds.data();
                leaf.ready.store(shaded.release(), std::memory_order_release);
                if (mine) busy = false;
                diced_in_loop += Clock::now() - dice_start;
            });
            if (const ShadedGrid* g = leaf.grid()) {
                // The hider keeps references into the grid (deferred shading) until resolve.
                hider.sample(*g, e.order);
                if (e.last_band(bands) == by && e.columns(columns).y == bx)
                    mine_to_free.push_back(&leaf);
            }
        }
        s_time_hide.add(std::chrono::duration_cast<std::chrono::nanoseconds>(
                            Clock::now() - loop_start - diced_in_loop)
                            .count());
        s_culled_occlusion.add(culled);
        s_culled_pieces.add(culled_pieces);
        {
            // time/hide less the lighting resolve asks for (time/shading has it).
            Clock::duration lighting{};
            const Clock::time_point resolve_start = Clock::now();
            hider.resolve([&](std::span<const GridChunks> grids) {
                const Clock::time_point start = Clock::now();
                light_chunks(grids);
                lighting += Clock::now() - start;
            });
            s_time_hide.add(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                Clock::now() - resolve_start - lighting)
                                .count());
        }
        {
            const stats::ScopedTimer timer(s_time_filter);
            filter_pixels(hider, film, x0, y0, x1, y1, image);
        }
        // Done with every grid: free those whose last bucket column is now behind the band's
        // prefix of finished buckets.
        std::vector<Leaf*>& freeing = scratch.freeing;
        freeing.clear();
        {
            const std::lock_guard lock(done_mutex);
            column_done[size_t(bx)] = 1;
            for (; done_prefix < nbx && column_done[size_t(done_prefix)]; ++done_prefix) {
                std::vector<Leaf*>& f = to_free[size_t(done_prefix)];
                freeing.insert(freeing.end(), f.begin(), f.end());
                std::vector<Leaf*>().swap(f);
            }
        }
        for (Leaf* l : freeing) free_grid(*l);
        s_pixel_samples.add(int64_t(x1 - x0) * (y1 - y0) * hider.samples_per_pixel());
        s_buckets.add();
        const int done = ++done_buckets;
        if (settings.progress) settings.progress(done, nbuckets);
    };

    int64_t leaf_count = 0, waiting = static_cast<int64_t>(pending[0].size()), peak_pieces = 0;
    int64_t peak_entries = 0, reaching = 0, peak_split_bytes = 0, nodes_made = 0, outside = 0;
    // What the threads made (split stage and buckets), added up and reset.
    auto gather_counts = [&] {
        for (SplitOutput& l : locals) {
            leaf_count += l.made;
            reaching += l.reaching;
            nodes_made += l.nodes_made;
            outside += l.outside;
            l.made = l.reaching = l.nodes_made = l.outside = 0;
        }
    };
    // The split stage's records now, with `list_entries` bucket-list indices.
    auto split_bytes = [&](int64_t list_entries) {
        size_t leaf_blocks = 0, node_blocks = 0;
        for (const SplitOutput& l : locals) {
            for (const LeafBlocks& b : l.blocks) leaf_blocks += b.block_count();
            for (const RecordBlocks<PieceNode>& b : l.nodes) node_blocks += b.block_count();
        }
        return static_cast<int64_t>(leaf_blocks * LeafBlocks::k_block * sizeof(Leaf) +
                                    node_blocks * LeafBlocks::k_block * sizeof(PieceNode) +
                                    active.capacity() * sizeof(BucketEntry) +
                                    size_t(list_entries) * sizeof(uint32_t)) +
               waiting * static_cast<int64_t>(sizeof(Piece)) +
               pending_entry_count * static_cast<int64_t>(sizeof(BucketEntry)) + child_bytes.load();
    };
    for (int band = 0; band < nby; ++band) {
        int64_t band_entries = 0;  // the band's bucket-list indices
        // 1. Split what starts in this band down to diceable leaves; the rest waits.
        {
            const stats::ScopedTimer timer(s_time_split);
            // Children of pieces opened in earlier bands that start here.
            {
                std::vector<BucketEntry> carried = std::move(pending_entries[size_t(band)]);
                pending_entry_count -= static_cast<int64_t>(carried.size());
                if (const size_t need = active.size() + carried.size(); need > active.capacity())
                    active.reserve(need + need / 4);
                active.insert(active.end(), carried.begin(), carried.end());
            }
            std::vector<Piece> todo = std::move(pending[band]);
            waiting -= static_cast<int64_t>(todo.size());
            // Large pieces hand their children to other threads (the feeder), so one big piece
            // does not split on one thread.
            arena.execute([&] {
                tbb::parallel_for_each(todo.begin(), todo.end(),
                                       [&](Piece& piece, tbb::feeder<Piece>& feeder) {
                                           collector.collect(std::move(piece), band,
                                                             locals.local(), &feeder);
                                       });
            });
            // Each thread's new leaves go to `active` from its own offset.
            std::vector<SplitOutput*> outs;
            std::vector<size_t> offsets;
            size_t made = 0;
            for (SplitOutput& l : locals) {
                outs.push_back(&l);
                offsets.push_back(active.size() + made);
                made += l.leaves.size();
                for (auto& [b, piece] : l.later) pending[size_t(b)].push_back(std::move(piece));
                waiting += static_cast<int64_t>(l.later.size());
                l.later.clear();
            }
            gather_counts();
            TRESS_CHECK(active.size() + made <= size_t(UINT32_MAX));  // bucket lists index it
            // Grown by a quarter, not doubled: it is one of the largest records of a band.
            if (const size_t need = active.size() + made; need > active.capacity())
                active.reserve(need + need / 4);
            active.resize(active.size() + made);
            arena.execute([&] {
                tbb::parallel_for(size_t(0), outs.size(), [&](size_t t) {
                    SplitOutput& l = *outs[t];
                    std::copy(l.leaves.begin(), l.leaves.end(), active.begin() + offsets[t]);
                    // Freed, not cleared: its capacity would stay that of the largest band.
                    std::vector<BucketEntry>().swap(l.leaves);
                });
            });
            peak_pieces = std::max(peak_pieces, waiting + pending_entry_count +
                                                    static_cast<int64_t>(active.size()));
            // 2. The leaves over each bucket of the band, with what sorting and culling read.
            // One contiguous share of the leaves per thread; each part is sized exactly before
            // it is filled (no growth by doubling: these lists are a large part of the memory).
            std::atomic<int64_t> entries{0};
            arena.execute([&] {
                tbb::parallel_for(0, threads, [&](int t) {
                    const size_t begin = active.size() * size_t(t) / size_t(threads);
                    const size_t end = active.size() * size_t(t + 1) / size_t(threads);
                    std::vector<int> count(size_t(nbx), 0);
                    for (size_t i = begin; i != end; ++i) {
                        const Vec2i cols = active[i].columns(columns);
                        for (int bx = cols.x; bx <= cols.y; ++bx) ++count[bx];
                    }
                    auto& parts = column_parts.local();
                    int64_t n = 0;
                    for (int bx = 0; bx < nbx; ++bx) {
                        parts[bx].reserve(parts[bx].size() + size_t(count[bx]));
                        n += count[bx];
                    }
                    for (size_t i = begin; i != end; ++i) {
                        const Vec2i cols = active[i].columns(columns);
                        for (int bx = cols.x; bx <= cols.y; ++bx)
                            parts[bx].push_back(static_cast<uint32_t>(i));
                    }
                    entries += n;
                }, tbb::simple_partitioner());
            });
            peak_entries = std::max(peak_entries, entries.load());
            band_entries = entries.load();
            peak_split_bytes = std::max(peak_split_bytes, split_bytes(band_entries));
        }
        // 3. Render the band's buckets in parallel.
        {
            const stats::ScopedTimer timer(s_time_buckets);
            next_bucket = 0;
            std::fill(column_done.begin(), column_done.end(), 0);
            done_prefix = 0;
            arena.execute([&] {
                tbb::parallel_for(0, threads, [&](int) {
                    Scratch scratch;
                    for (int bx; (bx = next_bucket++) < nbx;) render_bucket(bx, band, scratch);
                }, tbb::simple_partitioner());
            });
        }
        // What the buckets made opening pieces, counted with the band's lists (which they freed
        // as they went: an upper bound of the band's peak).
        gather_counts();
        peak_split_bytes = std::max(peak_split_bytes, split_bytes(band_entries));
        // 4. Leaves and pieces that end in this band are done; the children of the pieces opened
        // in it replace them in the later bands (in `active`, or waiting for their first band).
        child_bytes -=
            hand_on_children(active, pending_entries, band, bands, pending_entry_count);
        peak_pieces = std::max(peak_pieces, waiting + pending_entry_count +
                                                static_cast<int64_t>(active.size()));
        // Opened pieces that end in this band still hold their children (none reach a later
        // band): freed with their blocks.
        {
            std::vector<std::unique_ptr<PieceNode[]>> done;
            for (SplitOutput& l : locals)
                if (!l.nodes.empty()) l.nodes[size_t(band)].take(done);
            for (auto& block : done)
                for (size_t j = 0; j < LeafBlocks::k_block; ++j)
                    child_bytes -=
                        static_cast<int64_t>(block[j].child_count * sizeof(BucketEntry));
        }
        // Freeing them touches every leaf (cold): in parallel, block by block (with the grids
        // no bucket handed back: diced after their last column's bucket had passed them).
        {
            std::vector<std::unique_ptr<Leaf[]>> done;
            for (SplitOutput& l : locals)
                if (!l.blocks.empty()) l.blocks[size_t(band)].take(done);
            arena.execute([&] {
                tbb::parallel_for(size_t(0), done.size(), [&](size_t i) {
                    for (size_t j = 0; j < LeafBlocks::k_block; ++j) free_grid(done[i][j]);
                    done[i].reset();
                });
            });
        }
    }
    s_never_diced.add(reaching - diced.load());
    s_nodes.add(nodes_made);
    s_opened.add(opened.load());
    s_never_opened.add(nodes_made - opened.load());
    s_outside.add(outside);
    s_leaves.add(leaf_count);
    s_peak_pieces.add(peak_pieces);
    s_peak_entries.add(peak_entries);
    s_peak_split_bytes.add(peak_split_bytes);
    s_peak_grid_bytes.add(peak_grid_bytes.load());
    // The leaves, grids and lists are freed, but glibc keeps their pages in its arenas; hand them
    // back, so that what the caller does next (writing the image) does not stack on them.
    {
        const stats::ScopedTimer timer(s_time_release);
        grid_pool.clear();
        malloc_trim(0);
    }
    return image;
}

}  // namespace tress
