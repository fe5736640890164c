// Recycling of shaded grids (issue #2, the frame time): a grid freed after its last bucket goes
// back to a ShadedGridPool with its arrays' storage, and a grid diced later with the same number
// of vertices takes it instead of allocating a ShadedGrid and its arrays (three to four heap
// allocations per grid on the hair frame). Grids are diced on one thread and freed on whichever
// thread finishes their last bucket column, so each thread keeps its own free lists (no lock on
// the common path) and passes what does not fit to a bounded shared overflow under a mutex.
// A grid is reused only for exactly the vertex count its positions were sized for, and
// shade_grid() sizes its colours exactly (one per vertex, per row of a centre line, or none when
// shared), so a recycled grid's arrays have the capacity a fresh one would get
// (ShadedGrid::memory_bytes() and the render's `memory/peak shaded grids in flight` are
// unchanged); its lighting state and opacities are freed when it is pooled. The pool holds at
// most local_grids per thread plus shared_grids grids of at most k_max_vertices vertices; it
// reports `memory/shaded grids recycled`,
// `memory/shaded grids allocated` and `memory/peak shaded grids pooled` (bytes).
// Thread-safety: acquire() and release() may run concurrently on any threads; clear(), size(),
// bytes() and the destructor must not run concurrently with them.
#pragma once

#include "reyes/shade.h"

#include <tbb/enumerable_thread_specific.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace tress {

class ShadedGridPool {
public:
    /// Grids with more vertices than this are never pooled (256-micropolygon grids have <= 514).
    static constexpr int k_max_vertices = 1024;
    static constexpr int k_default_local_grids = 64;
    static constexpr int k_default_shared_grids = 1024;

    /// At most `local_grids` grids per thread and `shared_grids` in the shared overflow.
    explicit ShadedGridPool(int local_grids = k_default_local_grids,
                            int shared_grids = k_default_shared_grids);
    ~ShadedGridPool();
    ShadedGridPool(const ShadedGridPool&) = delete;
    ShadedGridPool& operator=(const ShadedGridPool&) = delete;

    /// A grid for `vertex_count` vertices: a released one whose arrays were sized for exactly
    /// that many (its fields stale: shade_grid() sets every one), else a new ShadedGrid. Either
    /// may be handed back with release() or deleted.
    std::unique_ptr<ShadedGrid> acquire(int vertex_count);
    /// Takes ownership of `grid` (a heap ShadedGrid; null is ignored): frees its lighting state
    /// and opacities and keeps it for acquire(), or deletes it when the pool is full or the grid
    /// is not poolable.
    void release(const ShadedGrid* grid);
    void release(std::unique_ptr<ShadedGrid> grid) { release(grid.release()); }

    /// Deletes every pooled grid.
    void clear();
    /// Grids held now, over every thread and the overflow.
    size_t size() const;
    /// Sum of memory_bytes() of the grids held now.
    int64_t bytes() const { return m_bytes.load(std::memory_order_relaxed); }
    /// The largest bytes() seen so far.
    int64_t peak_bytes() const { return m_peak_bytes.load(std::memory_order_relaxed); }

private:
    /// Free grids by the vertex count their arrays hold (index 0 unused).
    struct Bins {
        Bins() : by_size(size_t(k_max_vertices) + 1) {}
        std::vector<std::vector<ShadedGrid*>> by_size;
        int count = 0;
    };
    /// The vertex count a released grid is kept under, or 0 when it is not pooled.
    static int pool_key(const ShadedGrid& g);
    void add_bytes(int64_t delta);
    static void delete_all(Bins& bins);

    int m_local_grids, m_shared_grids;
    tbb::enumerable_thread_specific<Bins> m_local;
    std::mutex m_shared_mutex;
    Bins m_shared;                      // guarded by m_shared_mutex
    std::atomic<int> m_shared_count{0}; // m_shared.count, readable without the lock
    std::atomic<int64_t> m_bytes{0}, m_peak_bytes{0};
};

}  // namespace tress
