#include "reyes/split.h"

#include "reyes/util/stats.h"

namespace tress {

namespace {
const stats::Counter s_splits("geometry/splits");
const stats::Counter s_culled_frustum("geometry/culled outside the frustum");
const stats::Counter s_culled_eye("geometry/culled after eye splits");
}  // namespace

void LeafCollector::collect(Piece root, int band, SplitOutput& out,
                            tbb::feeder<Piece>* feeder) const {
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

void LeafCollector::add_leaf(Piece piece, Vec2i rate, const Bounds2f& r, float zmin,
                             uint64_t order, int band, SplitOutput& out) const {
    ++out.made;
    const Vec2i cols = m_columns(r);
    const int last_band = m_bands.last(r);
    const int rows = last_band - band + 1;
    const int n = std::max(0, cols.y - cols.x + 1) * std::max(0, rows);
    if (n == 0) return;  // reaches no bucket
    if (out.blocks.empty()) out.blocks.resize(size_t(m_bands.nby));
    Leaf& leaf = out.blocks[size_t(last_band)].add();
    leaf.piece = std::move(piece.primitive);
    leaf.rate = rate;
    out.leaves.push_back({order, &leaf, r, zmin, last_band, cols.y, cols.x});
}

}  // namespace tress
