#include "reyes/grid_pool.h"

#include "reyes/util/stats.h"

#include <algorithm>

namespace tress {

namespace {

const stats::Counter s_recycled("memory/shaded grids recycled");
const stats::Counter s_allocated("memory/shaded grids allocated");
const stats::Counter s_peak_pooled("memory/peak shaded grids pooled", stats::Kind::bytes);

/// Grids a thread moves from the overflow to its own lists at once (one lock for several
/// acquisitions of a popular size).
constexpr int k_batch = 8;

}  // namespace

ShadedGridPool::ShadedGridPool(int local_grids, int shared_grids)
    : m_local_grids(std::max(local_grids, 0)), m_shared_grids(std::max(shared_grids, 0)) {}

ShadedGridPool::~ShadedGridPool() {
    s_peak_pooled.add(m_peak_bytes.load(std::memory_order_relaxed));
    clear();
}

int ShadedGridPool::pool_key(const ShadedGrid& g) {
    // Keyed by the vertex count of its positions, which a grid of that many vertices resizes
    // without reallocating. Its colours (one per vertex, per row of a centre line, or none when
    // shared) are sized exactly by shade_grid(), so that it holds what a fresh grid would; a
    // grid with more colours than vertices is not one shade_grid() made.
    const size_t n = g.raster.capacity();
    if (n == 0 || n > size_t(k_max_vertices) || g.Ci.capacity() > n) return 0;
    return static_cast<int>(n);
}

void ShadedGridPool::add_bytes(int64_t delta) {
    const int64_t now = m_bytes.fetch_add(delta, std::memory_order_relaxed) + delta;
    int64_t peak = m_peak_bytes.load(std::memory_order_relaxed);
    while (now > peak &&
           !m_peak_bytes.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
    }
}

std::unique_ptr<ShadedGrid> ShadedGridPool::acquire(int vertex_count) {
    if (vertex_count <= 0 || vertex_count > k_max_vertices) {
        s_allocated.add();
        return std::make_unique<ShadedGrid>();
    }
    Bins& local = m_local.local();
    std::vector<ShadedGrid*>& bin = local.by_size[size_t(vertex_count)];
    ShadedGrid* g = nullptr;
    if (!bin.empty()) {
        g = bin.back();
        bin.pop_back();
        --local.count;
    } else if (m_shared_count.load(std::memory_order_relaxed) > 0) {
        const std::lock_guard lock(m_shared_mutex);
        std::vector<ShadedGrid*>& shared = m_shared.by_size[size_t(vertex_count)];
        if (!shared.empty()) {
            g = shared.back();
            shared.pop_back();
            int moved = 1;
            // A few more of this size for this thread's next acquisitions.
            for (; moved < k_batch && !shared.empty() && local.count < m_local_grids; ++moved) {
                bin.push_back(shared.back());
                shared.pop_back();
                ++local.count;
            }
            m_shared.count -= moved;
            m_shared_count.store(m_shared.count, std::memory_order_relaxed);
        }
    }
    if (!g) {
        s_allocated.add();
        return std::make_unique<ShadedGrid>();
    }
    add_bytes(-static_cast<int64_t>(g->memory_bytes()));
    s_recycled.add();
    return std::unique_ptr<ShadedGrid>(g);
}

void ShadedGridPool::release(const ShadedGrid* grid) {
    if (!grid) return;
    // The pool owns the grid from here (it was allocated non-const).
    std::unique_ptr<ShadedGrid> g(const_cast<ShadedGrid*>(grid));
    // What a grid needs only while it is in flight is not kept: its lighting state (arrays the
    // integrator read), and opacities, which most grids do not have.
    g->deferred.reset();
    if (g->Oi.capacity() != 0) std::vector<Color3f>().swap(g->Oi);
    const int key = pool_key(*g);
    if (key == 0) return;
    const int64_t bytes = static_cast<int64_t>(g->memory_bytes());
    Bins& local = m_local.local();
    if (local.count < m_local_grids) {
        local.by_size[size_t(key)].push_back(g.release());
        ++local.count;
        add_bytes(bytes);
        return;
    }
    const std::lock_guard lock(m_shared_mutex);
    if (m_shared.count >= m_shared_grids) return;  // full: deleted
    m_shared.by_size[size_t(key)].push_back(g.release());
    ++m_shared.count;
    m_shared_count.store(m_shared.count, std::memory_order_relaxed);
    add_bytes(bytes);
}

void ShadedGridPool::delete_all(Bins& bins) {
    for (std::vector<ShadedGrid*>& bin : bins.by_size) {
        for (ShadedGrid* g : bin) delete g;
        std::vector<ShadedGrid*>().swap(bin);
    }
    bins.count = 0;
}

void ShadedGridPool::clear() {
    for (Bins& bins : m_local) delete_all(bins);
    {
        const std::lock_guard lock(m_shared_mutex);
        delete_all(m_shared);
        m_shared_count.store(0, std::memory_order_relaxed);
    }
    m_bytes.store(0, std::memory_order_relaxed);
}

size_t ShadedGridPool::size() const {
    size_t n = static_cast<size_t>(m_shared_count.load(std::memory_order_relaxed));
    for (const Bins& bins : m_local) n += static_cast<size_t>(bins.count);
    return n;
}

}  // namespace tress
