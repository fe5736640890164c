#include "reyes/render.h"

#include "reyes/film.h"
#include "reyes/hider.h"
#include "reyes/shade.h"
#include "reyes/util/hash.h"
#include "reyes/util/log.h"
#include "reyes/util/stats.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_for_each.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <thread>

namespace tress {

namespace {

const stats::Counter s_primitives("geometry/primitives");
const stats::Counter s_splits("geometry/splits");
const stats::Counter s_leaves("geometry/diceable pieces");
const stats::Counter s_culled_frustum("geometry/culled outside the frustum");
const stats::Counter s_culled_eye("geometry/culled after eye splits");
const stats::Counter s_grids("grids/diced");
const stats::Counter s_grid_vertices("grids/vertices");
const stats::Counter s_culled_occlusion("grids/culled by occlusion (bucket visits)");
const stats::Counter s_never_diced("grids/never diced (hidden in every bucket)");
const stats::Counter s_pixel_samples("hider/pixel samples");
const stats::Counter s_buckets("hider/buckets");
const stats::Counter s_peak_pieces("memory/peak leaves and waiting pieces in flight");
const stats::Counter s_peak_entries("memory/peak bucket entries of a band");
const stats::Counter s_peak_grid_bytes("memory/peak shaded grids in flight", stats::Kind::bytes);
const stats::Counter s_time_split("time/bound+split", stats::Kind::time_ns);
const stats::Counter s_time_dice("time/dice", stats::Kind::time_ns);
// Thread time of the buckets' leaf loops (occlusion tests and sampling, less dicing and
// shading) and of resolving the samples.
const stats::Counter s_time_hide("time/hide", stats::Kind::time_ns);
const stats::Counter s_time_filter("time/filter", stats::Kind::time_ns);
const stats::Counter s_time_buckets("time/buckets (wall)", stats::Kind::time_ns);
const stats::Counter s_time_occluders("time/occlusion scene", stats::Kind::time_ns);

constexpr int k_max_split_depth = 48;

/// A primitive held as a scene primitive (borrowed), a heap primitive of its own, or by value
/// (a PieceRef its root rebuilds): split pieces that can describe themselves by value cost no
/// heap Primitive while they wait for their band or are in flight as leaves.
class PieceHandle {
public:
    /// The primitive for the rest of the full expression (`handle->dice(...)`); a compact piece
    /// is rebuilt on the stack.
    class Access {
    public:
        explicit Access(const PieceHandle& h)
            : m_primitive(h.m_compact ? &h.m_ref.root->expand(h.m_ref, m_storage) : h.m_ref.root) {}
        const Primitive* operator->() const { return m_primitive; }
        const Primitive& operator*() const { return *m_primitive; }

    private:
        PieceStorage m_storage;
        const Primitive* m_primitive;
    };

    PieceHandle() = default;
    /// A primitive the caller keeps alive.
    static PieceHandle borrowed(const Primitive* p) {
        PieceHandle h;
        h.m_ref.root = p;
        return h;
    }
    /// A split piece: kept by value when it can be, else owned.
    static PieceHandle from_split(std::unique_ptr<Primitive> p) {
        PieceHandle h;
        if (p->compact(h.m_ref)) {
            h.m_compact = true;
        } else {
            h.m_ref.root = p.get();
            h.m_owned = std::move(p);
        }
        return h;
    }
    Access operator->() const { return Access(*this); }

private:
    PieceRef m_ref;  // compact: the piece; else m_ref.root is the primitive itself
    std::unique_ptr<Primitive> m_owned;
    bool m_compact = false;
};

/// A piece of geometry waiting to be split or diced.
struct Piece {
    PieceHandle primitive;
    uint8_t depth = 0, eye_splits = 0;
};
static_assert(k_max_split_depth < 256);

/// A diceable leaf in flight: from the band of buckets where its bound starts to the band where
/// it ends. It is diced and shaded once (std::call_once), and its grid is freed when the last
/// bucket it overlaps is done with it. What every bucket visit reads comes first.
struct Leaf {
    /// The grid once it is shaded, for prefetching by a bucket that has not reached the leaf
    /// yet (reading `grid` there would race with the dicing thread).
    std::atomic<const ShadedGrid*> ready{nullptr};
    std::once_flag once;
    std::shared_ptr<const ShadedGrid> grid;
    Piece piece;
    Vec2i rate;
};

/// Leaves in blocks, for the leaves that end in one band: made and freed together, so a leaf
/// costs no allocation of its own (leaves hold atomics and never move). Not thread-safe.
class LeafBlocks {
public:
    Leaf& add() {
        if (m_used == k_block) {
            m_blocks.push_back(std::make_unique<Leaf[]>(k_block));
            m_used = 0;
        }
        return m_blocks.back()[m_used++];
    }
    /// Hands the blocks over (to be freed in parallel) and starts empty.
    void take(std::vector<std::unique_ptr<Leaf[]>>& out) {
        for (auto& b : m_blocks) out.push_back(std::move(b));
        m_blocks.clear();
        m_used = k_block;
    }

private:
    static constexpr size_t k_block = 256;
    std::vector<std::unique_ptr<Leaf[]>> m_blocks;
    size_t m_used = k_block;
};

/// What a bucket needs to sort and cull a leaf without touching it.
struct BucketEntry {
    float zmin;
    uint64_t order;  // the leaf primitive's stable id: depth ties break by it
    Bounds2f raster;
    Leaf* leaf;
    // Buckets still to visit the leaf, in a dense array per band (not in the leaf, so a bucket
    // that culls the leaf does not touch it).
    std::atomic<int>* refs;
};

/// A leaf in flight as the band loop reads it (kept contiguous, so no leaf is touched).
struct ActiveLeaf {
    BucketEntry entry;
    int col0, col1;  // bucket columns its sample regions overlap
    int last_band;
    int buckets;     // buckets it overlaps in its bands
};

/// The rows of buckets (bands) a raster bound's sample regions overlap, clamped to the image.
struct BandMap {
    int cy0, bh, nby, pad_y;
    int band(float y) const {
        return static_cast<int>(std::floor(std::clamp((y - cy0) / bh, 0.0f, float(nby - 1))));
    }
    int first(const Bounds2f& r) const { return band(r.min.y - pad_y); }
    int last(const Bounds2f& r) const { return band(r.max.y + pad_y); }
};

/// What one thread makes while splitting a band's pieces.
struct SplitOutput {
    std::vector<ActiveLeaf> leaves;            // the new leaves that reach some bucket
    std::vector<LeafBlocks> blocks;            // the leaves themselves, by their last band
    std::vector<std::pair<int, Piece>> later;  // pieces that start in a later band
    int64_t made = 0;                          // leaves made (also those reaching no bucket)
    int last = -1;                             // the last band of the leaves moved to `active`
    // Scratch, reused by every collect() on the thread.
    std::vector<Piece> stack;
    std::vector<std::unique_ptr<Primitive>> children;
};

/// Splits pieces down to the diceable leaves that reach the current band; pieces that start in
/// a later band wait there unsplit, so only the geometry near the buckets in flight is split.
class LeafCollector {
public:
    /// `columns` gives the bucket columns a raster bound's sample regions overlap.
    LeafCollector(const Scene& scene, const DiceContext& ctx, Bounds2f region, BandMap bands,
                  std::function<Vec2i(const Bounds2f&)> columns)
        : m_scene(scene), m_ctx(ctx), m_region(region), m_bands(bands),
          m_columns(std::move(columns)) {}

    /// Pieces split fewer times than this give their children to `feeder` (other threads).
    static constexpr int k_feed_depth = 12;

    /// Splits `root` (band `band`), appending the leaves to `out.leaves` (their reference counts
    /// not set yet) and the pieces that start in a later band to `out.later` with that band.
    void collect(Piece root, int band, SplitOutput& out, tbb::feeder<Piece>* feeder) const {
        std::vector<Piece>& stack = out.stack;
        stack.clear();
        stack.push_back(std::move(root));
        std::vector<std::unique_ptr<Primitive>>& children = out.children;
        const Camera& camera = *m_scene.camera;
        const bool perspective = camera.projection() == ProjectionKind::perspective;
        const float eye_z = std::max(camera.near_clip(), 1e-6f);
        while (!stack.empty()) {
            Piece item = std::move(stack.back());
            stack.pop_back();
            const PieceHandle::Access primitive(item.primitive);
            const Bounds3f b = primitive->bound();
            if (b.empty() || b.max.z < camera.near_clip() || b.min.z > camera.far_clip() ||
                !std::isfinite(b.min.x + b.max.x + b.min.y + b.max.y + b.min.z + b.max.z)) {
                s_culled_frustum.add();
                continue;
            }
            const bool straddles = perspective && b.min.z < eye_z;
            if (!straddles) {
                const Bounds2f r = camera.raster_bound(b);
                if (!r.overlaps(m_region)) {
                    s_culled_frustum.add();
                    continue;
                }
                if (const int first = m_bands.first(r); first > band) {
                    out.later.emplace_back(first, std::move(item));
                    continue;
                }
                if (std::optional<Vec2i> rate = primitive->dice_rate(m_ctx)) {
                    const uint64_t order = primitive->id();
                    add_leaf(std::move(item), *rate, r, std::max(b.min.z, 0.0f), order, band, out);
                    continue;
                }
            }
            if (item.depth >= k_max_split_depth ||
                (straddles && item.eye_splits >= m_scene.options.max_eye_splits)) {
                s_culled_eye.add();
                continue;
            }
            children.clear();
            primitive->split(m_ctx, children);
            s_splits.add();
            for (auto& c : children) {
                Piece child;
                child.primitive = PieceHandle::from_split(std::move(c));
                child.depth = static_cast<uint8_t>(item.depth + 1);
                child.eye_splits = static_cast<uint8_t>(item.eye_splits + (straddles ? 1 : 0));
                if (feeder && item.depth < k_feed_depth) feeder->add(std::move(child));
                else stack.push_back(std::move(child));
            }
        }
    }

private:
    void add_leaf(Piece piece, Vec2i rate, const Bounds2f& r, float zmin, uint64_t order,
                  int band, SplitOutput& out) const {
        ++out.made;
        const Vec2i cols = m_columns(r);
        const int last_band = m_bands.last(r);
        const int rows = last_band - band + 1;
        const int n = std::max(0, cols.y - cols.x + 1) * std::max(0, rows);
        if (n == 0) return;  // reaches no bucket
        if (out.blocks.empty()) out.blocks.resize(size_t(m_bands.nby));
        Leaf& leaf = out.blocks[size_t(last_band)].add();
        leaf.piece = std::move(piece);
        leaf.rate = rate;
        out.leaves.push_back({{zmin, order, r, &leaf, nullptr}, cols.x, cols.y, last_band, n});
    }

    const Scene& m_scene;
    const DiceContext& m_ctx;
    Bounds2f m_region;
    BandMap m_bands;
    std::function<Vec2i(const Bounds2f&)> m_columns;
};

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
    // The bucket columns a raster bound's sample regions overlap (clamped before the conversion,
    // so a huge bound never overflows it).
    auto bucket_columns = [&](const Bounds2f& r) {
        auto column = [&](float x) {
            return static_cast<int>(std::floor(std::clamp((x - cx0) / bw, -1.0f, float(nbx))));
        };
        return Vec2i(std::max(0, column(r.min.x - pad_x)), std::min(nbx - 1, column(r.max.x + pad_x)));
    };
    LeafCollector collector(scene, ctx, region, bands, bucket_columns);
    s_primitives.add(static_cast<int64_t>(scene.primitives.size()));
    // pending[band]: pieces not split yet because their bound starts in that band.
    std::vector<std::vector<Piece>> pending(nby);
    for (const auto& p : scene.primitives)
        // Camera-invisible primitives still cast shadows (the occlusion scene has them).
        if (p->attributes().camera_visible)
            pending[0].push_back(Piece{PieceHandle::borrowed(p.get()), 0, 0});
    std::vector<ActiveLeaf> active;  // the leaves whose bands reach the current band
    std::vector<std::unique_ptr<std::atomic<int>[]>> refs(nby);  // by the band that made them
    std::vector<int> refs_last(nby, -1);  // the last band a leaf made in that band reaches
    // The leaves over each bucket column of the band, in one part per thread that listed them.
    tbb::enumerable_thread_specific<std::vector<std::vector<BucketEntry>>> column_parts(
        [nbx] { return std::vector<std::vector<BucketEntry>>(nbx); });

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

    std::atomic<int64_t> grid_bytes{0}, peak_grid_bytes{0};
    std::atomic<int> next_bucket{0}, done_buckets{0};
    auto release = [&](const BucketEntry& e) {
        if (e.refs->fetch_sub(1) == 1) {
            Leaf& leaf = *e.leaf;
            if (leaf.grid) grid_bytes -= static_cast<int64_t>(leaf.grid->memory_bytes());
            else s_never_diced.add();
            leaf.ready.store(nullptr, std::memory_order_relaxed);
            leaf.grid.reset();
        }
    };
    auto render_bucket = [&](int bx, int by) {
        enable_flush_to_zero();
        const int x0 = cx0 + bx * bw, y0 = cy0 + by * bh;
        const int x1 = std::min(x0 + bw, cx1), y1 = std::min(y0 + bh, cy1);
        BucketHider hider(hs, std::max(x0 - pad_x, 0), std::max(y0 - pad_y, 0),
                          std::min(x1 + pad_x, camera.xres()), std::min(y1 + pad_y, camera.yres()));
        std::vector<BucketEntry> list;
        {
            size_t total = 0;
            for (const auto& parts : column_parts) total += parts[bx].size();
            list.reserve(total);
            for (auto& parts : column_parts) {
                list.insert(list.end(), parts[bx].begin(), parts[bx].end());
                std::vector<BucketEntry>().swap(parts[bx]);
            }
        }
        // Entries have distinct (zmin, order) keys, so the sorted list does not depend on the
        // parts' order.
        std::sort(list.begin(), list.end(), [](const BucketEntry& a, const BucketEntry& c) {
            return a.zmin < c.zmin || (a.zmin == c.zmin && a.order < c.order);
        });
        int64_t culled = 0;
        std::vector<BucketEntry> sampled;
        sampled.reserve(list.size());
        // time/hide is this loop's time less the dicing and shading done in it (two clock reads
        // per bucket and per grid diced, not per leaf sampled).
        using Clock = std::chrono::steady_clock;
        const Clock::time_point loop_start = Clock::now();
        Clock::duration diced_in_loop{};
        for (size_t k = 0; k < list.size(); ++k) {
            const BucketEntry& e = list[k];
            // The leaves come from all over memory: fetch the next ones' leaf and grid early (a
            // grid this bucket has still to visit is alive: the bucket holds a reference).
            if (k + 2 < list.size()) __builtin_prefetch(&list[k + 2].leaf->ready);
            if (k + 1 < list.size()) {
                const ShadedGrid* next = list[k + 1].leaf->ready.load(std::memory_order_acquire);
                if (next) {
                    __builtin_prefetch(next);
                    __builtin_prefetch(next->raster.data());
                    __builtin_prefetch(next->band_bounds.data());
                }
            }
            Leaf& leaf = *e.leaf;
            if (hider.occluded(e.raster, e.zmin)) {
                ++culled;
                release(e);
                continue;
            }
            std::call_once(leaf.once, [&] {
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
                    leaf.piece.primitive->dice(ctx, leaf.rate, grid);
                }
                s_grids.add();
                s_grid_vertices.add(grid.vertex_count());
                auto shaded = std::make_shared<ShadedGrid>();
                shade_grid(grid, sctx, *shaded);
                const int64_t now = grid_bytes += static_cast<int64_t>(shaded->memory_bytes());
                int64_t peak = peak_grid_bytes.load();
                while (now > peak && !peak_grid_bytes.compare_exchange_weak(peak, now)) {
                }
                leaf.ready.store(shaded.get(), std::memory_order_release);
                leaf.grid = std::move(shaded);
                if (mine) busy = false;
                diced_in_loop += Clock::now() - dice_start;
            });
            if (leaf.grid) {
                hider.sample(*leaf.grid, e.order);
                // The hider keeps references into the grid (deferred shading): it is released
                // after resolve.
                sampled.push_back(e);
            } else {
                release(e);
            }
        }
        s_time_hide.add(std::chrono::duration_cast<std::chrono::nanoseconds>(
                            Clock::now() - loop_start - diced_in_loop)
                            .count());
        s_culled_occlusion.add(culled);
        list.clear();
        list.shrink_to_fit();
        {
            // time/hide less the lighting resolve asks for (time/shading has it).
            Clock::duration lighting{};
            const Clock::time_point resolve_start = Clock::now();
            hider.resolve([&](const ShadedGrid& g, std::span<const int> chunks) {
                const Clock::time_point start = Clock::now();
                light_chunks(g, chunks);
                lighting += Clock::now() - start;
            });
            s_time_hide.add(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                Clock::now() - resolve_start - lighting)
                                .count());
        }
        for (const BucketEntry& e : sampled) release(e);
        sampled.clear();
        sampled.shrink_to_fit();
        {
            const stats::ScopedTimer timer(s_time_filter);
            filter_pixels(hider, film, x0, y0, x1, y1, image);
        }
        s_pixel_samples.add(int64_t(x1 - x0) * (y1 - y0) * hider.samples_per_pixel());
        s_buckets.add();
        const int done = ++done_buckets;
        if (settings.progress) settings.progress(done, nbuckets);
    };

    // The leaves live in their splitting thread's blocks for their last band.
    tbb::enumerable_thread_specific<SplitOutput> locals;
    int64_t leaf_count = 0, waiting = static_cast<int64_t>(pending[0].size()), peak_pieces = 0;
    int64_t peak_entries = 0;
    for (int band = 0; band < nby; ++band) {
        // 1. Split what starts in this band down to diceable leaves; the rest waits.
        {
            const stats::ScopedTimer timer(s_time_split);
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
            // Each thread's new leaves go to `active` from its own offset, with their reference
            // counts in one array per band.
            std::vector<SplitOutput*> outs;
            std::vector<size_t> offsets;
            size_t made = 0;
            for (SplitOutput& l : locals) {
                outs.push_back(&l);
                offsets.push_back(active.size() + made);
                made += l.leaves.size();
                leaf_count += l.made;
                l.made = 0;
                for (auto& [b, piece] : l.later) pending[size_t(b)].push_back(std::move(piece));
                waiting += static_cast<int64_t>(l.later.size());
                l.later.clear();
            }
            refs[band] = std::make_unique<std::atomic<int>[]>(made);
            const size_t first_new = active.size();
            active.resize(first_new + made);
            arena.execute([&] {
                tbb::parallel_for(size_t(0), outs.size(), [&](size_t t) {
                    SplitOutput& l = *outs[t];
                    int last = -1;
                    for (size_t i = 0; i < l.leaves.size(); ++i) {
                        ActiveLeaf& a = active[offsets[t] + i];
                        a = l.leaves[i];
                        a.entry.refs = &refs[band][offsets[t] - first_new + i];
                        a.entry.refs->store(a.buckets, std::memory_order_relaxed);
                        last = std::max(last, a.last_band);
                    }
                    l.leaves.clear();
                    l.last = last;
                });
            });
            for (SplitOutput* l : outs) refs_last[band] = std::max(refs_last[band], l->last);
            peak_pieces = std::max(peak_pieces, waiting + static_cast<int64_t>(active.size()));
            // 2. The leaves over each bucket of the band, with what sorting and culling read.
            // One contiguous share of the leaves per thread; each part is sized exactly before
            // it is filled (no growth by doubling: these lists are a large part of the memory).
            std::atomic<int64_t> entries{0};
            arena.execute([&] {
                tbb::parallel_for(0, threads, [&](int t) {
                    const size_t begin = active.size() * size_t(t) / size_t(threads);
                    const size_t end = active.size() * size_t(t + 1) / size_t(threads);
                    std::vector<int> count(size_t(nbx), 0);
                    for (size_t i = begin; i != end; ++i)
                        for (int bx = active[i].col0; bx <= active[i].col1; ++bx) ++count[bx];
                    auto& parts = column_parts.local();
                    int64_t n = 0;
                    for (int bx = 0; bx < nbx; ++bx) {
                        parts[bx].reserve(parts[bx].size() + size_t(count[bx]));
                        n += count[bx];
                    }
                    for (size_t i = begin; i != end; ++i) {
                        const ActiveLeaf& a = active[i];
                        for (int bx = a.col0; bx <= a.col1; ++bx) parts[bx].push_back(a.entry);
                    }
                    entries += n;
                }, tbb::simple_partitioner());
            });
            peak_entries = std::max(peak_entries, entries.load());
        }
        // 3. Render the band's buckets in parallel.
        {
            const stats::ScopedTimer timer(s_time_buckets);
            next_bucket = 0;
            arena.execute([&] {
                tbb::parallel_for(0, threads, [&](int) {
                    for (int bx; (bx = next_bucket++) < nbx;) render_bucket(bx, band);
                }, tbb::simple_partitioner());
            });
        }
        // 4. Leaves that end in this band are done.
        std::erase_if(active, [&](const ActiveLeaf& a) { return a.last_band <= band; });
        // Freeing them touches every leaf (cold): in parallel, block by block.
        {
            std::vector<std::unique_ptr<Leaf[]>> done;
            for (SplitOutput& l : locals)
                if (!l.blocks.empty()) l.blocks[size_t(band)].take(done);
            arena.execute([&] {
                tbb::parallel_for(size_t(0), done.size(), [&](size_t i) { done[i].reset(); });
            });
        }
        // The reference counts made in a band live until every leaf made there is retired.
        for (int k = 0; k <= band; ++k)
            if (refs[k] && refs_last[k] <= band) refs[k].reset();
    }
    s_leaves.add(leaf_count);
    s_peak_pieces.add(peak_pieces);
    s_peak_entries.add(peak_entries);
    s_peak_grid_bytes.add(peak_grid_bytes.load());
    return image;
}

}  // namespace tress
