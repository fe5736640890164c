// The split stage of the pipeline (DESIGN: bound -> cull -> split -> dice): the pieces of
// geometry that wait, unsplit, for the band of buckets where their raster bound starts, and the
// diceable leaves in flight from that band to the last band they reach. A LeafCollector splits a
// band's pieces (culling against the frustum and the near plane, with eye splits for pieces that
// straddle the eye plane) down to leaves, and leaves each leaf's BucketEntry for the bucket lists;
// a leaf is diced and shaded once, by the first bucket that needs its grid (dice_once), and its
// storage lives in LeafBlocks freed with the band. reyes/render.cpp drives the bands and buckets.
// Pieces whose children's bounds nest inside their own (curves: a Bezier piece's controls are
// convex combinations of its parent's, Lane & Riesenfeld 1980) wait in the bucket lists unsplit
// as PieceNodes (production REYES, Apodaca & Gritz 2000 ch. 6): a bucket culls such a piece
// whole when its bound is occluded, and the first bucket that finds it visible opens it (splits
// it once, open_once) into children shared by every bucket and later band that reaches them.
// Pieces that can describe themselves by value (PieceRef, reyes/primitive.h) cost no heap
// primitive while they wait. A leaf in flight costs an 80-byte Leaf, a 40-byte BucketEntry in the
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
#include <new>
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
    /// Opening a piece in the buckets: the band the split-everything pipeline would split it in
    /// (the latest first band of it and its parents), from which its leaves are listed.
    int32_t band = 0;
};
static_assert(sizeof(Piece) == 48);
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

/// Runs `work` once for a record whose `state` is 0 (not done), 1 (being done) or 2 (done),
/// whichever thread asks first; a thread that finds another one at it waits until it is done. If
/// `work` throws, the state goes back to 0 and the exception propagates. (std::call_once would do,
/// but glibc's makes a futex-wake system call after every initialisation: one per grid.)
template <class F>
void run_once(std::atomic<int>& state, F&& work) {
    for (;;) {
        int s = state.load(std::memory_order_acquire);
        if (s == 2) return;
        if (s == 0 && state.compare_exchange_strong(s, 1, std::memory_order_acquire)) {
            try {
                work();
            } catch (...) {
                state.store(0, std::memory_order_release);
                throw;
            }
            state.store(2, std::memory_order_release);
            return;
        }
        std::this_thread::yield();
    }
}

/// Dices and shades the leaf once, whichever bucket asks first (run_once on its dice state).
template <class F>
void dice_once(Leaf& leaf, F&& dice) {
    run_once(leaf.dice_state, std::forward<F>(dice));
}

/// Records (leaves, piece nodes) in blocks, for the records that end in one band: made and freed
/// together, so a record costs no allocation of its own (records hold atomics and never move).
/// Not thread-safe.
template <class T>
class RecordBlocks {
public:
    T& add() {
        if (m_used == k_block) {
            m_blocks.push_back(std::make_unique<T[]>(k_block));
            m_used = 0;
        }
        return m_blocks.back()[m_used++];
    }
    /// Hands the blocks over (to be freed in parallel) and starts empty.
    void take(std::vector<std::unique_ptr<T[]>>& out) {
        for (auto& b : m_blocks) out.push_back(std::move(b));
        m_blocks.clear();
        m_used = k_block;
    }

    /// Blocks held (each k_block leaves).
    size_t block_count() const { return m_blocks.size(); }

    static constexpr size_t k_block = 256;

private:
    std::vector<std::unique_ptr<T[]>> m_blocks;
    size_t m_used = k_block;
};
using LeafBlocks = RecordBlocks<Leaf>;

struct PieceNode;

/// The rows of buckets (bands) a raster bound's sample regions overlap, clamped to the image.
struct BandMap {
    int cy0, bh, nby, pad_y;
    int band(float y) const {
        return static_cast<int>(std::floor(std::clamp((y - cy0) / bh, 0.0f, float(nby - 1))));
    }
    int first(const Bounds2f& r) const { return band(r.min.y - pad_y); }
    int last(const Bounds2f& r) const { return band(r.max.y + pad_y); }
};

/// The columns of buckets a raster bound's sample regions overlap (x: first, y: last), clamped
/// to the image (and before the conversion, so a huge bound never overflows it).
struct ColumnMap {
    int cx0, bw, nbx, pad_x;
    Vec2i columns(const Bounds2f& r) const {
        auto column = [&](float x) {
            return static_cast<int>(std::floor(std::clamp((x - cx0) / bw, -1.0f, float(nbx))));
        };
        return Vec2i(std::max(0, column(r.min.x - pad_x)),
                     std::min(nbx - 1, column(r.max.x + pad_x)));
    }
};

/// What a bucket needs to sort and cull a leaf or an unsplit piece without touching it; also the
/// band loop's record of a leaf or piece in flight (kept contiguous, so listing them touches no
/// record). 40 bytes. A piece's raster bound and depth are padded (piece_cull_raster(),
/// piece_cull_depth()), so its children's lie inside them and sort after it. The bands and
/// bucket columns an entry reaches are not stored: they are the BandMap's and ColumnMap's of
/// its raster bound (the one they were computed from when it was made), and the bucket of its
/// last band and column hands a leaf's grid back to be freed (no per-visit reference count, so
/// a bucket that culls the leaf touches nothing but this entry).
struct BucketEntry {
    uint64_t order;  // the primitive's stable id: depth ties break by it
    uintptr_t item;  // the Leaf, or the PieceNode with the low bit set
    Bounds2f raster;
    float zmin;
    /// A child made by opening a piece: the first band it is listed in (the band the
    /// split-everything pipeline would have made it in: its own first band, or its parent's if
    /// later). 0 in the band lists, where it is not read.
    int32_t first_band;

    static uintptr_t of(Leaf* leaf) { return reinterpret_cast<uintptr_t>(leaf); }
    static uintptr_t of(PieceNode* node) { return reinterpret_cast<uintptr_t>(node) | 1u; }
    bool is_piece() const { return (item & 1u) != 0; }
    Leaf* leaf() const { return reinterpret_cast<Leaf*>(item); }
    PieceNode* node() const { return reinterpret_cast<PieceNode*>(item & ~uintptr_t(1)); }
    /// The last band its sample regions reach.
    int last_band(const BandMap& bands) const { return bands.last(raster); }
    /// The bucket columns its sample regions overlap (first, last).
    Vec2i columns(const ColumnMap& columns) const { return columns.columns(raster); }
};
static_assert(sizeof(BucketEntry) == 40);

/// The order a bucket takes its entries in: nearest first, ties by order.
inline bool nearer(const BucketEntry& a, const BucketEntry& c) {
    return a.zmin < c.zmin || (a.zmin == c.zmin && a.order < c.order);
}

/// The raster bound a piece entry is culled and listed by: its own grown by 1/64 pixel plus a
/// relative 2^-16, which covers the rounding of its children's bounds (the split's de Casteljau
/// steps and the projection), so that every child's bound lies inside it.
inline Bounds2f piece_cull_raster(Bounds2f r) {
    const float m = std::max(std::max(std::abs(r.min.x), std::abs(r.max.x)),
                             std::max(std::abs(r.min.y), std::abs(r.max.y)));
    r.pad(1.0f / 64.0f + m * (1.0f / 65536.0f));
    return r;
}
/// The depth a piece entry is culled and sorted by (camera-space z): its nearest depth less a
/// relative 2^-16 and a little more, strictly nearer than any child's.
inline float piece_cull_depth(float zmin) {
    return zmin - (std::abs(zmin) * (1.0f / 65536.0f) + 1e-30f);
}

/// An unsplit piece in the bucket lists, from the band where it is made to the last band its
/// bound reaches. The first bucket that finds it visible opens it (open_once: splits it once);
/// its children (leaves and pieces) are then shared by every bucket of the band that reaches the
/// piece, and at the band's end replace it in the later bands' lists. The piece and the children
/// array share their storage (a node holds the piece until it is opened, then the children
/// until they are handed on): 56 bytes.
struct PieceNode {
    PieceNode() { new (&m_held.piece) Piece(); }
    PieceNode(const PieceNode&) = delete;
    PieceNode& operator=(const PieceNode&) = delete;
    ~PieceNode() {
        if (m_holds_piece) m_held.piece.~Piece();
        else delete[] m_held.children;
    }

    std::atomic<int> open_state{0};  // 0 closed, 1 being opened, 2 open (the children are final)
    uint32_t child_count : 31 = 0;

    /// The piece, until take_piece().
    Piece& piece() { return m_held.piece; }
    /// Moves the piece out (once it is split); the node holds children from here on (none
    /// yet). Only once.
    Piece take_piece() {
        Piece p = std::move(m_held.piece);
        m_held.piece.~Piece();
        m_held.children = nullptr;
        m_holds_piece = 0;
        return p;
    }
    /// The children of the opened piece, each child's entry with its first_band (valid once
    /// open_state is 2, until release_children()).
    const BucketEntry* children() const { return m_holds_piece ? nullptr : m_held.children; }
    /// Takes `count` children (after take_piece()).
    void set_children(std::unique_ptr<BucketEntry[]> children, uint32_t count) {
        delete[] m_held.children;
        m_held.children = children.release();
        child_count = count;
    }
    /// Frees the children (once handed on).
    void release_children() {
        if (m_holds_piece) return;
        delete[] m_held.children;
        m_held.children = nullptr;
        child_count = 0;
    }

private:
    uint32_t m_holds_piece : 1 = 1;  // which of m_held is alive
    union Held {
        Held() {}
        ~Held() {}
        Piece piece;
        BucketEntry* children;
    } m_held;
};
static_assert(sizeof(PieceNode) == 56);

/// Opens the piece once, whichever bucket asks first (run_once on its open state).
template <class F>
void open_once(PieceNode& node, F&& open) {
    run_once(node.open_state, std::forward<F>(open));
}

/// At the end of band `band` (no bucket running): drops the entries of `active` that end in it
/// and replaces each opened piece by its children (recursively through opened children), in
/// `active`, or in `waiting[b]` for a child first listed in a later band b (counted in
/// `waiting_count`). Releases the opened pieces' children arrays and returns their bytes.
int64_t hand_on_children(std::vector<BucketEntry>& active,
                         std::vector<std::vector<BucketEntry>>& waiting, int band,
                         const BandMap& bands, int64_t& waiting_count);

/// What one thread makes while splitting a band's pieces (and, in the buckets, opening them).
struct SplitOutput {
    std::vector<BucketEntry> leaves;           // the new leaves and pieces that reach some bucket
    std::vector<LeafBlocks> blocks;            // the leaves themselves, by their last band
    std::vector<RecordBlocks<PieceNode>> nodes;  // the unsplit pieces, by their last band
    std::vector<std::pair<int, Piece>> later;  // pieces that start in a later band
    int64_t made = 0;                          // leaves made (also those reaching no bucket)
    int64_t reaching = 0;                      // leaves made that reach some bucket
    int64_t nodes_made = 0;                    // pieces deferred to the bucket lists
    int64_t outside = 0;  // children whose bound is not inside their piece's (must stay 0)
    // Scratch, reused by every collect() and open() on the thread.
    std::vector<Piece> stack;
    std::vector<std::unique_ptr<Primitive>> children;
    std::vector<BucketEntry> opened;
};

/// Splits pieces down to the diceable leaves that reach the current band; pieces that start in
/// a later band wait there unsplit, so only the geometry near the buckets in flight is split.
class LeafCollector {
public:
    /// `columns` gives the bucket columns a raster bound's sample regions overlap. Pieces whose
    /// children nest in their bound and whose sample regions cover at most `defer_buckets`
    /// buckets wait unsplit in the bucket lists (0: none; every piece is split down to leaves).
    LeafCollector(const Scene& scene, const DiceContext& ctx, Bounds2f region, BandMap bands,
                  ColumnMap columns, int defer_buckets = 0)
        : m_scene(scene), m_ctx(ctx), m_region(region), m_bands(bands), m_columns(columns),
          m_defer_buckets(defer_buckets) {}

    /// Pieces split fewer times than this give their children to `feeder` (other threads).
    static constexpr int k_feed_depth = 12;

    /// Splits `root` (band `band`), appending the entries of its leaves and of the pieces that
    /// wait unsplit in the bucket lists to `out.leaves`, and the pieces that start in a later
    /// band to `out.later` with that band.
    void collect(Piece root, int band, SplitOutput& out, tbb::feeder<Piece>* feeder) const;

    /// Opens a piece in band `band` (from a bucket: the caller runs it through open_once()):
    /// splits it once and sets its children, each a leaf (made in `out`'s blocks) or a piece
    /// waiting unsplit, with the first band it is listed in. Returns the children's bytes.
    /// `entry` is the piece's own entry: a child whose bound is not inside it is counted in
    /// `out.outside` (culling the piece would then not be exact).
    size_t open(PieceNode& node, const BucketEntry& entry, int band, SplitOutput& out) const;

    /// True when the piece may wait unsplit in the bucket lists (its children's bounds nest in
    /// its own; curve pieces) and its sample regions cover few enough buckets.
    bool defers(const Primitive& p, const Bounds2f& raster) const;

private:
    // Splits out.stack's pieces in band `band`; `dest` gets the leaf entries, and, when
    // `opening`, every piece becomes an entry there (none waits in `out.later`).
    // `parent` is the entry of the piece being opened (null in collect()).
    void split_stack(int band, const BucketEntry* parent, SplitOutput& out,
                     tbb::feeder<Piece>* feeder) const;
    void add_leaf(Piece piece, Vec2i rate, const Bounds2f& r, float zmin, uint64_t order,
                  int band, const BucketEntry* parent, SplitOutput& out) const;
    void add_node(Piece piece, const Bounds2f& r, float zmin, uint64_t order, int band,
                  const BucketEntry* parent, SplitOutput& out) const;

    const Scene& m_scene;
    const DiceContext& m_ctx;
    Bounds2f m_region;
    BandMap m_bands;
    ColumnMap m_columns;
    int m_defer_buckets;
};

}  // namespace tress
