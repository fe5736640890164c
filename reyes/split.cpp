#include "reyes/split.h"

#include "reyes/util/stats.h"

namespace tress {

namespace {
const stats::Counter s_splits("geometry/splits");
const stats::Counter s_culled_frustum("geometry/culled outside the frustum");
const stats::Counter s_culled_eye("geometry/culled after eye splits");

bool inside(const Bounds2f& a, const Bounds2f& b) {
    return a.min.x >= b.min.x && a.min.y >= b.min.y && a.max.x <= b.max.x && a.max.y <= b.max.y;
}

/// A child `c` of `parent`'s split: one level deeper, in the parent's band, with one more eye
/// split when the parent straddled the eye plane.
Piece child_piece(const Piece& parent, std::unique_ptr<Primitive> c, bool eye_split) {
    Piece child;
    child.primitive = PieceHandle::from_split(std::move(c));
    child.depth = static_cast<uint8_t>(parent.depth + 1);
    child.eye_splits = static_cast<uint8_t>(parent.eye_splits + (eye_split ? 1 : 0));
    child.band = parent.band;
    return child;
}
}  // namespace

bool LeafCollector::defers(const Primitive& p, const Bounds2f& raster) const {
    if (m_defer_buckets <= 0) return false;
    // Only kinds whose children nest inside their bound may be culled unsplit
    // (Primitive::children_nest: curve pieces).
    if (!p.children_nest()) return false;
    const Bounds2f r = piece_cull_raster(raster);
    const Vec2i cols = m_columns.columns(r);
    const int64_t n = int64_t(std::max(0, cols.y - cols.x + 1)) *
                      std::max(0, m_bands.last(r) - m_bands.first(r) + 1);
    return n <= m_defer_buckets;
}

void LeafCollector::collect(Piece root, int band, SplitOutput& out,
                            tbb::feeder<Piece>* feeder) const {
    out.stack.clear();
    out.stack.push_back(std::move(root));
    split_stack(band, nullptr, out, feeder);
}

size_t LeafCollector::open(PieceNode& node, const BucketEntry& entry, int band,
                           SplitOutput& out) const {
    std::vector<Piece>& stack = out.stack;
    stack.clear();
    {
        const Piece& item = node.piece();
        const PieceHandle::Access primitive(item.primitive);
        std::vector<std::unique_ptr<Primitive>>& children = out.children;
        children.clear();
        primitive->split(m_ctx, children);
        s_splits.add();
        for (auto& c : children) stack.push_back(child_piece(item, std::move(c), false));
    }
    out.opened.clear();
    split_stack(band, &entry, out, nullptr);
    auto children = std::make_unique<BucketEntry[]>(out.opened.size());
    std::copy(out.opened.begin(), out.opened.end(), children.get());
    // Split: the node's storage holds the children from here (if anything above threw, it still
    // holds the piece, and the next bucket to ask opens it again).
    node.take_piece();
    node.set_children(std::move(children), static_cast<uint32_t>(out.opened.size()));
    return out.opened.size() * sizeof(BucketEntry);
}

void LeafCollector::split_stack(int band, const BucketEntry* parent, SplitOutput& out,
                                tbb::feeder<Piece>* feeder) const {
    std::vector<Piece>& stack = out.stack;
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
            const int first = m_bands.first(r);
            if (!parent && first > band) {
                out.later.emplace_back(first, std::move(item));
                continue;
            }
            // Opening: the pipeline that splits everything would split this piece in the
            // later of its parent's band and its own first band.
            item.band = std::max(item.band, first);
            const uint64_t order = primitive->id();
            const float zmin = std::max(b.min.z, 0.0f);
            if (std::optional<Vec2i> rate = primitive->dice_rate(m_ctx)) {
                add_leaf(std::move(item), *rate, r, zmin, order, band, parent, out);
                continue;
            }
            if (defers(*primitive, r)) {
                add_node(std::move(item), r, zmin, order, band, parent, out);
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
            Piece child = child_piece(item, std::move(c), straddles);
            if (feeder && item.depth < k_feed_depth) feeder->add(std::move(child));
            else stack.push_back(std::move(child));
        }
    }
}

void LeafCollector::add_leaf(Piece piece, Vec2i rate, const Bounds2f& r, float zmin,
                             uint64_t order, int band, const BucketEntry* parent,
                             SplitOutput& out) const {
    ++out.made;
    if (parent && !(inside(r, parent->raster) && zmin > parent->zmin)) ++out.outside;
    const Vec2i cols = m_columns.columns(r);
    const int last_band = m_bands.last(r);
    // Listed from the band the split-everything pipeline would have made it in (the bands
    // before the current one are done: it reaches none of them).
    const int start = parent ? piece.band : band;
    const int rows = last_band - std::max(start, band) + 1;
    const int n = std::max(0, cols.y - cols.x + 1) * std::max(0, rows);
    if (n == 0) return;  // reaches no bucket
    ++out.reaching;
    if (out.blocks.empty()) out.blocks.resize(size_t(m_bands.nby));
    Leaf& leaf = out.blocks[size_t(last_band)].add();
    leaf.piece = std::move(piece.primitive);
    leaf.rate = rate;
    if (parent) out.opened.push_back({order, BucketEntry::of(&leaf), r, zmin, start});
    else out.leaves.push_back({order, BucketEntry::of(&leaf), r, zmin, 0});
}

void LeafCollector::add_node(Piece piece, const Bounds2f& r, float zmin, uint64_t order,
                             int band, const BucketEntry* parent, SplitOutput& out) const {
    if (parent && !(inside(r, parent->raster) && zmin > parent->zmin)) ++out.outside;
    const Bounds2f pr = piece_cull_raster(r);
    const Vec2i cols = m_columns.columns(pr);
    const int last_band = m_bands.last(pr);
    const int start = parent ? piece.band : band;
    const int rows = last_band - std::max(start, band) + 1;
    const int n = std::max(0, cols.y - cols.x + 1) * std::max(0, rows);
    if (n == 0) return;
    ++out.nodes_made;
    if (out.nodes.empty()) out.nodes.resize(size_t(m_bands.nby));
    PieceNode& node = out.nodes[size_t(last_band)].add();
    piece.band = start;
    node.piece() = std::move(piece);
    const BucketEntry e{order, BucketEntry::of(&node), pr, piece_cull_depth(zmin),
                        parent ? start : 0};
    if (parent) out.opened.push_back(e);
    else out.leaves.push_back(e);
}

int64_t hand_on_children(std::vector<BucketEntry>& active,
                         std::vector<std::vector<BucketEntry>>& waiting, int band,
                         const BandMap& bands, int64_t& waiting_count) {
    std::vector<BucketEntry> carried;
    int64_t released = 0;
    std::function<void(PieceNode&)> hand_on = [&](PieceNode& node) {
        for (uint32_t c = 0; c < node.child_count; ++c) {
            const BucketEntry& ce = node.children()[c];
            if (ce.last_band(bands) <= band) continue;
            if (ce.is_piece() && ce.node()->open_state.load() == 2) {
                hand_on(*ce.node());
            } else if (ce.first_band <= band + 1) {
                carried.push_back(ce);
            } else {
                waiting[size_t(ce.first_band)].push_back(ce);
                ++waiting_count;
            }
        }
        released += static_cast<int64_t>(node.child_count * sizeof(BucketEntry));
        node.release_children();
    };
    std::erase_if(active, [&](const BucketEntry& a) {
        if (a.last_band(bands) <= band) return true;
        if (!a.is_piece() || a.node()->open_state.load() != 2) return false;
        hand_on(*a.node());
        return true;
    });
    // Grown by a quarter, not doubled: it is one of the largest records of a band.
    if (const size_t need = active.size() + carried.size(); need > active.capacity())
        active.reserve(need + need / 4);
    active.insert(active.end(), carried.begin(), carried.end());
    return released;
}

}  // namespace tress
