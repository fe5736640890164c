// The split stage of the pipeline (DESIGN: bound -> cull -> split -> dice): the pieces of
// geometry that wait, unsplit, for the band of buckets where their raster bound starts, and the
// diceable leaves in flight from that band to the last band they reach. A LeafCollector splits a
// band's pieces (culling against the frustum and the near plane, with eye splits for pieces that
// straddle the eye plane) down to leaves, and leaves each leaf's BucketEntry for the bucket lists;
// a leaf is diced and shaded once, by the first bucket that needs its grid (dice_once), and its
// storage lives in LeafBlocks freed with the band. reyes/render.cpp drives the bands and buckets.
// Pieces that can describe themselves by value (PieceRef, reyes/primitive.h) cost no heap
// primitive while they wait.
// Thread-safety: collect() may run concurrently with distinct SplitOutputs; dice_once() may run
// concurrently on one leaf.
#pragma once

#include "reyes/camera.h"
#include "reyes/primitive.h"
#include "reyes/scene.h"
#include "reyes/shade.h"

#include <tbb/parallel_for_each.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

namespace tress {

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
/// it ends. It is diced and shaded once (dice_once), and its grid is freed once every
/// bucket of its last band up to its last column is done. What every bucket visit reads comes
/// first.
struct Leaf {
    /// The grid once it is shaded, for prefetching by a bucket that has not reached the leaf
    /// yet (reading `grid` there would race with the dicing thread).
    std::atomic<const ShadedGrid*> ready{nullptr};
    /// The grid's raster vertices and band bounds (valid once `ready` is set), so a prefetch
    /// needs no load of the cold grid itself.
    const void* ready_raster = nullptr;
    const void* ready_bands = nullptr;
    std::atomic<int> dice_state{0};  // 0 not diced, 1 being diced, 2 diced (`grid` is final)
    std::shared_ptr<const ShadedGrid> grid;
    Piece piece;
    Vec2i rate;
};

/// Runs `dice` for the leaf once, whichever bucket asks first; a bucket that finds another
/// thread dicing it waits until the grid is there. (std::call_once would do, but glibc's makes a
/// futex-wake system call after every initialisation: one per grid.)
template <class F>
void dice_once(Leaf& leaf, F&& dice) {
    for (;;) {
        int state = leaf.dice_state.load(std::memory_order_acquire);
        if (state == 2) return;
        if (state == 0 &&
            leaf.dice_state.compare_exchange_strong(state, 1, std::memory_order_acquire)) {
            try {
                dice();
            } catch (...) {
                leaf.dice_state.store(0, std::memory_order_release);
                throw;
            }
            leaf.dice_state.store(2, std::memory_order_release);
            return;
        }
        std::this_thread::yield();
    }
}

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

    static constexpr size_t k_block = 256;

private:
    std::vector<std::unique_ptr<Leaf[]>> m_blocks;
    size_t m_used = k_block;
};

/// What a bucket needs to sort and cull a leaf without touching it.
struct BucketEntry {
    float zmin;
    uint64_t order;  // the leaf primitive's stable id: depth ties break by it
    Bounds2f raster;
    Leaf* leaf;
    // The last band and bucket column the leaf reaches: the bucket there hands the leaf's grid
    // back to be freed (no per-visit reference count, so a bucket that culls the leaf touches
    // nothing but this entry).
    int last_band, last_column;
};

/// A leaf in flight as the band loop reads it (kept contiguous, so no leaf is touched).
struct ActiveLeaf {
    BucketEntry entry;
    int col0, col1;  // bucket columns its sample regions overlap
    int last_band;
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
    void collect(Piece root, int band, SplitOutput& out, tbb::feeder<Piece>* feeder) const;

private:
    void add_leaf(Piece piece, Vec2i rate, const Bounds2f& r, float zmin, uint64_t order,
                  int band, SplitOutput& out) const;

    const Scene& m_scene;
    const DiceContext& m_ctx;
    Bounds2f m_region;
    BandMap m_bands;
    std::function<Vec2i(const Bounds2f&)> m_columns;
};

}  // namespace tress
