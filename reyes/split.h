// The split stage of the pipeline (DESIGN: bound -> cull -> split -> dice): the pieces of
// geometry that wait, unsplit, for the band of buckets where their raster bound starts, and the
// diceable leaves in flight from that band to the last band they reach. A LeafCollector splits a
// band's pieces (culling against the frustum and the near plane, with eye splits for pieces that
// straddle the eye plane) down to leaves, and leaves each leaf's BucketEntry for the bucket lists;
// a leaf is diced and shaded once, by the first bucket that needs its grid (dice_once), and its
// storage lives in LeafBlocks freed with the band. reyes/render.cpp drives the bands and buckets.
// Pieces that can describe themselves by value (PieceRef, reyes/primitive.h) cost no heap
// primitive while they wait. A leaf in flight costs an 80-byte Leaf, a 48-byte BucketEntry in the
// band's list and 4 bytes per bucket column in the bucket lists (docs/design.md "Memory").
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
/// heap Primitive while they wait for their band or are in flight as leaves. The handle is the
/// 40-byte PieceRef alone: `PieceRef::holder` says which of the three it is, and a borrowed or
/// owned primitive is `PieceRef::root` itself.
class PieceHandle {
public:
    /// The primitive for the rest of the full expression (`handle->dice(...)`); a compact piece
    /// is rebuilt on the stack.
    class Access {
    public:
        explicit Access(const PieceHandle& h)
            : m_primitive(h.m_ref.holder == k_compact ? &h.m_ref.root->expand(h.m_ref, m_storage)
                                                      : h.m_ref.root) {}
        const Primitive* operator->() const { return m_primitive; }
        const Primitive& operator*() const { return *m_primitive; }

    private:
        PieceStorage m_storage;
        const Primitive* m_primitive;
    };

    PieceHandle() = default;
    PieceHandle(PieceHandle&& o) noexcept : m_ref(o.m_ref) { o.m_ref = PieceRef{}; }
    PieceHandle& operator=(PieceHandle&& o) noexcept {
        if (this != &o) {
            release();
            m_ref = o.m_ref;
            o.m_ref = PieceRef{};
        }
        return *this;
    }
    PieceHandle(const PieceHandle&) = delete;
    PieceHandle& operator=(const PieceHandle&) = delete;
    ~PieceHandle() { release(); }

    /// A primitive the caller keeps alive.
    static PieceHandle borrowed(const Primitive* p) {
        PieceHandle h;
        h.m_ref.root = p;
        h.m_ref.holder = k_borrowed;
        return h;
    }
    /// A split piece: kept by value when it can be, else owned.
    static PieceHandle from_split(std::unique_ptr<Primitive> p) {
        PieceHandle h;
        if (p->compact(h.m_ref)) {
            h.m_ref.holder = k_compact;
        } else {
            h.m_ref = PieceRef{};
            h.m_ref.root = p.release();
            h.m_ref.holder = k_owned;
        }
        return h;
    }
    Access operator->() const { return Access(*this); }

private:
    static constexpr uint8_t k_borrowed = 0, k_compact = 1, k_owned = 2;
    void release() {
        if (m_ref.holder == k_owned) delete m_ref.root;
        m_ref = PieceRef{};
    }

    PieceRef m_ref;  // compact: the piece; else m_ref.root is the primitive itself
};
static_assert(sizeof(PieceHandle) == sizeof(PieceRef));

/// A piece of geometry waiting to be split or diced.
struct Piece {
    PieceHandle primitive;
    uint8_t depth = 0, eye_splits = 0;
};
static_assert(k_max_split_depth < 256);

/// A diceable leaf in flight: from the band of buckets where its bound starts to the band where
/// it ends. It is diced and shaded once (dice_once), and its grid is freed once every
/// bucket of its last band up to its last column is done. What every bucket visit reads comes
/// first. 80 bytes: most leaves are never diced (hidden), and a band holds every leaf that
/// reaches it, so what a leaf costs before dicing is most of the split stage's memory.
struct Leaf {
    Leaf() = default;
    Leaf(const Leaf&) = delete;
    Leaf& operator=(const Leaf&) = delete;
    ~Leaf() { delete ready.load(std::memory_order_relaxed); }

    /// The shaded grid, owned by the leaf (null until diced, and again once freed). Published
    /// with release order before `dice_state` becomes 2, so a bucket that has not reached the
    /// leaf yet may prefetch it.
    std::atomic<const ShadedGrid*> ready{nullptr};
    // Every visit reads these 16 bytes, which share a cache line whatever the leaf's place in
    // its block (80-byte leaves start 0, 16, 32 or 48 bytes into a line).
    std::atomic<int> dice_state{0};  // 0 not diced, 1 being diced, 2 diced (`ready` is final)
    Vec2i rate;
    /// The grid's raster vertices and band bounds (valid once `ready` is set), so a prefetch
    /// needs no load of the cold grid itself.
    const void* ready_raster = nullptr;
    const void* ready_bands = nullptr;
    PieceHandle piece;

    /// The grid once dice_once() has returned (null if it was freed).
    const ShadedGrid* grid() const { return ready.load(std::memory_order_relaxed); }
};
static_assert(sizeof(Leaf) == 80);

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

    /// Blocks held (each k_block leaves).
    size_t block_count() const { return m_blocks.size(); }

    static constexpr size_t k_block = 256;

private:
    std::vector<std::unique_ptr<Leaf[]>> m_blocks;
    size_t m_used = k_block;
};

/// What a bucket needs to sort and cull a leaf without touching it; also the band loop's record
/// of a leaf in flight (kept contiguous, so listing the leaves touches no leaf). 48 bytes.
struct BucketEntry {
    uint64_t order;  // the leaf primitive's stable id: depth ties break by it
    Leaf* leaf;
    Bounds2f raster;
    float zmin;
    // The last band and bucket column the leaf reaches: the bucket there hands the leaf's grid
    // back to be freed (no per-visit reference count, so a bucket that culls the leaf touches
    // nothing but this entry). Its sample regions overlap columns first_column..last_column.
    int last_band, last_column;
    int first_column;
};
static_assert(sizeof(BucketEntry) == 48);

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
    std::vector<BucketEntry> leaves;           // the new leaves that reach some bucket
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
