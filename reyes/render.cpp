#include "reyes/render.h"

#include "reyes/film.h"
#include "reyes/hider.h"
#include "reyes/shade.h"
#include "reyes/util/hash.h"
#include "reyes/util/log.h"
#include "reyes/util/stats.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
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
const stats::Counter s_peak_grid_bytes("memory/peak shaded grids in flight", stats::Kind::bytes);
const stats::Counter s_time_split("time/bound+split", stats::Kind::time_ns);
const stats::Counter s_time_dice("time/dice", stats::Kind::time_ns);
const stats::Counter s_time_hide("time/hide", stats::Kind::time_ns);
const stats::Counter s_time_filter("time/filter", stats::Kind::time_ns);
const stats::Counter s_time_buckets("time/buckets (wall)", stats::Kind::time_ns);
const stats::Counter s_time_occluders("time/occlusion scene", stats::Kind::time_ns);

constexpr int k_max_split_depth = 48;

struct Leaf {
    const Primitive* primitive;
    Vec2i rate;
    Bounds2f raster;
    float zmin;
};

/// The shared, once-only dicing and shading of one leaf, and its release.
struct LeafState {
    std::once_flag once;
    std::atomic<int> refs{0};
    std::shared_ptr<const ShadedGrid> grid;
};

class LeafCollector {
public:
    LeafCollector(const Scene& scene, const DiceContext& ctx, Bounds2f region)
        : m_scene(scene), m_ctx(ctx), m_region(region) {}

    /// Splits `root` down to diceable pieces, appending them to `leaves`; new pieces go to `owned`.
    void collect(const Primitive& root, std::vector<Leaf>& leaves,
                 std::vector<std::unique_ptr<Primitive>>& owned) const {
        struct Item {
            const Primitive* p;
            int depth, eye_splits;
        };
        std::vector<Item> stack{{&root, 0, 0}};
        std::vector<std::unique_ptr<Primitive>> children;
        const Camera& camera = *m_scene.camera;
        const bool perspective = camera.projection() == ProjectionKind::perspective;
        const float eye_z = std::max(camera.near_clip(), 1e-6f);
        while (!stack.empty()) {
            const Item item = stack.back();
            stack.pop_back();
            const Bounds3f b = item.p->bound();
            if (b.empty() || b.max.z < camera.near_clip() || b.min.z > camera.far_clip() ||
                !std::isfinite(b.min.x + b.max.x + b.min.y + b.max.y + b.min.z + b.max.z)) {
                s_culled_frustum.add();
                continue;
            }
            bool straddles = perspective && b.min.z < eye_z;
            if (!straddles) {
                const Bounds2f r = camera.raster_bound(b);
                if (!r.overlaps(m_region)) {
                    s_culled_frustum.add();
                    continue;
                }
                if (std::optional<Vec2i> rate = item.p->dice_rate(m_ctx)) {
                    leaves.push_back({item.p, *rate, r, std::max(b.min.z, 0.0f)});
                    continue;
                }
            }
            if (item.depth >= k_max_split_depth ||
                (straddles && item.eye_splits >= m_scene.options.max_eye_splits)) {
                s_culled_eye.add();
                continue;
            }
            children.clear();
            item.p->split(m_ctx, children);
            s_splits.add();
            for (auto& c : children) {
                stack.push_back({c.get(), item.depth + 1, item.eye_splits + (straddles ? 1 : 0)});
                owned.push_back(std::move(c));
            }
        }
    }

private:
    const Scene& m_scene;
    const DiceContext& m_ctx;
    Bounds2f m_region;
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
    arena.execute([&] { occlusion = OcclusionScene::build(set, &error); });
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
        integrator = std::make_unique<Integrator>(scene.lights, occlusion.get(), is);
        sctx.integrator = integrator.get();
    }
    const Bounds2f region(Vec2f(std::max(cx0 - pad_x, 0), std::max(cy0 - pad_y, 0)),
                          Vec2f(std::min(cx1 + pad_x, camera.xres()), std::min(cy1 + pad_y, camera.yres())));

    // 1. Bound, cull and split down to diceable leaves.
    std::vector<Leaf> leaves;
    std::vector<std::unique_ptr<Primitive>> owned;
    {
        const stats::ScopedTimer timer(s_time_split);
        s_primitives.add(static_cast<int64_t>(scene.primitives.size()));
        LeafCollector collector(scene, ctx, region);
        struct Local {
            std::vector<Leaf> leaves;
            std::vector<std::unique_ptr<Primitive>> owned;
        };
        tbb::enumerable_thread_specific<Local> locals;
        arena.execute([&] {
            tbb::parallel_for(size_t(0), scene.primitives.size(), [&](size_t i) {
                // Camera-invisible primitives still cast shadows (the occlusion scene has them).
                if (!scene.primitives[i]->attributes().camera_visible) return;
                Local& l = locals.local();
                collector.collect(*scene.primitives[i], l.leaves, l.owned);
            });
        });
        for (Local& l : locals) {
            leaves.insert(leaves.end(), l.leaves.begin(), l.leaves.end());
            for (auto& p : l.owned) owned.push_back(std::move(p));
        }
        // A fixed order (by id) makes depth ties and everything after independent of threads.
        tbb::parallel_sort(leaves.begin(), leaves.end(), [](const Leaf& a, const Leaf& b) {
            return a.primitive->id() < b.primitive->id();
        });
        s_leaves.add(static_cast<int64_t>(leaves.size()));
    }

    // 2. Buckets over the crop window and the leaves each one's sample region overlaps.
    const int bw = std::max(1, options.bucket_width), bh = std::max(1, options.bucket_height);
    const int nbx = (cx1 - cx0 + bw - 1) / bw, nby = (cy1 - cy0 + bh - 1) / bh;
    const int nbuckets = nbx * nby;
    std::vector<std::vector<uint32_t>> bucket_leaves(nbuckets);
    std::vector<LeafState> states(leaves.size());
    for (size_t i = 0; i < leaves.size(); ++i) {
        const Bounds2f& r = leaves[i].raster;
        const int bx0 = std::max(0, static_cast<int>(std::floor((r.min.x - pad_x - cx0) / bw)));
        const int bx1 = std::min(nbx - 1, static_cast<int>(std::floor((r.max.x + pad_x - cx0) / bw)));
        const int by0 = std::max(0, static_cast<int>(std::floor((r.min.y - pad_y - cy0) / bh)));
        const int by1 = std::min(nby - 1, static_cast<int>(std::floor((r.max.y + pad_y - cy0) / bh)));
        for (int by = by0; by <= by1; ++by)
            for (int bx = bx0; bx <= bx1; ++bx) bucket_leaves[by * nbx + bx].push_back(uint32_t(i));
        states[i].refs.store(std::max(0, bx1 - bx0 + 1) * std::max(0, by1 - by0 + 1));
    }

    HiderSettings hs;
    hs.samples_x = std::max(1, options.pixel_samples_x);
    hs.samples_y = std::max(1, options.pixel_samples_y);
    hs.seed = options.seed;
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
    film.gain = options.exposure_gain;
    film.gamma = options.exposure_gamma;
    film.crop_x0 = cx0;
    film.crop_y0 = cy0;

    std::atomic<int64_t> grid_bytes{0}, peak_grid_bytes{0};
    std::atomic<int> next_bucket{0}, done_buckets{0};
    auto release = [&](uint32_t i) {
        LeafState& st = states[i];
        if (st.refs.fetch_sub(1) == 1) {
            if (st.grid) grid_bytes -= static_cast<int64_t>(st.grid->memory_bytes());
            else s_never_diced.add();
            st.grid.reset();
        }
    };
    auto render_bucket = [&](int b) {
        enable_flush_to_zero();
        const int bx = b % nbx, by = b / nbx;
        const int x0 = cx0 + bx * bw, y0 = cy0 + by * bh;
        const int x1 = std::min(x0 + bw, cx1), y1 = std::min(y0 + bh, cy1);
        BucketHider hider(hs, std::max(x0 - pad_x, 0), std::max(y0 - pad_y, 0),
                          std::min(x1 + pad_x, camera.xres()), std::min(y1 + pad_y, camera.yres()));
        std::vector<uint32_t>& list = bucket_leaves[b];
        std::sort(list.begin(), list.end(), [&](uint32_t a, uint32_t c) {
            return leaves[a].zmin < leaves[c].zmin || (leaves[a].zmin == leaves[c].zmin && a < c);
        });
        for (uint32_t i : list) {
            const Leaf& leaf = leaves[i];
            if (hider.occluded(leaf.raster, leaf.zmin)) {
                s_culled_occlusion.add();
                release(i);
                continue;
            }
            LeafState& st = states[i];
            std::call_once(st.once, [&] {
                Grid grid;
                {
                    const stats::ScopedTimer timer(s_time_dice);
                    leaf.primitive->dice(ctx, leaf.rate, grid);
                }
                s_grids.add();
                s_grid_vertices.add(grid.vertex_count());
                auto shaded = std::make_shared<ShadedGrid>();
                shade_grid(grid, sctx, *shaded);
                const int64_t now = grid_bytes += static_cast<int64_t>(shaded->memory_bytes());
                int64_t peak = peak_grid_bytes.load();
                while (now > peak && !peak_grid_bytes.compare_exchange_weak(peak, now)) {}
                st.grid = std::move(shaded);
            });
            if (st.grid) {
                const stats::ScopedTimer timer(s_time_hide);
                hider.sample(*st.grid, i);
            }
            release(i);
        }
        {
            const stats::ScopedTimer timer(s_time_hide);
            hider.resolve();
        }
        {
            const stats::ScopedTimer timer(s_time_filter);
            filter_pixels(hider, film, x0, y0, x1, y1, image);
        }
        s_pixel_samples.add(int64_t(x1 - x0) * (y1 - y0) * hider.samples_per_pixel());
        s_buckets.add();
        const int done = ++done_buckets;
        if (settings.progress) settings.progress(done, nbuckets);
    };
    {
        const stats::ScopedTimer timer(s_time_buckets);
        arena.execute([&] {
            // Workers take buckets in raster order, so the grids in flight are those of a band of
            // buckets, not of the whole image.
            tbb::parallel_for(0, threads, [&](int) {
                for (int b; (b = next_bucket++) < nbuckets;) render_bucket(b);
            }, tbb::simple_partitioner());
        });
    }
    s_peak_grid_bytes.add(peak_grid_bytes.load());
    return image;
}

}  // namespace tress
