// Claims on the lighting chunks of one deferred grid (issue #5, deferred shading: docs/design.md).
// Buckets on several threads need chunks of the same grid; each chunk must be lit by exactly one
// thread, and a thread that needs a chunk another thread is lighting waits for it. A chunk moves
// unlit -> lighting (claimed, by one compare-exchange) -> lit, or -> failed when the claiming
// thread's work throws: its waiters then throw too instead of waiting for ever, and the render
// fails with the first exception (TBB cancels the rest) rather than hanging. light() does it all
// for one grid; claim(), publish() and wait() are its steps, for a caller that lights the chunks
// of several grids at once (reyes/shade.cpp).
// Thread-safety: every call may run concurrently on any chunks; work() runs outside any lock.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <vector>

namespace tress {

/// Thrown by ChunkClaims::light() when a chunk it needs was claimed by a thread whose lighting
/// failed (that thread rethrows the original exception).
struct ChunkLightingFailed : std::runtime_error {
    ChunkLightingFailed()
        : std::runtime_error("lighting of a grid chunk failed on another thread") {}
};

class ChunkClaims {
public:
    explicit ChunkClaims(int chunks)
        : m_state(std::make_unique<std::atomic<uint8_t>[]>(size_t(std::max(chunks, 0)))),
          m_count(std::max(chunks, 0)) {
        for (int c = 0; c < m_count; ++c) m_state[c].store(k_unlit, std::memory_order_relaxed);
    }

    int size() const { return m_count; }
    /// Whether chunk c has been lit (its results are visible to the caller once this is true).
    bool lit(int c) const { return m_state[c].load(std::memory_order_acquire) == k_lit; }

    /// Claims the chunks of `wanted` (indices in [0, size())) that nobody has claimed: appends
    /// them to `claimed` in ascending order, and the chunks another thread is lighting (or
    /// whose lighting failed) to `busy`. The caller must publish() what it claimed, and should
    /// do so before it wait()s for anything (two threads waiting on each other's claims would
    /// never return).
    void claim(std::span<const int> wanted, std::vector<int>& claimed, std::vector<int>& busy) {
        const size_t first = claimed.size();
        // Room first: nothing may throw between a compare-exchange and recording its claim.
        claimed.reserve(first + wanted.size());
        busy.reserve(busy.size() + wanted.size());
        for (int c : wanted) {
            uint8_t expected = k_unlit;
            if (m_state[c].compare_exchange_strong(expected, k_lighting, std::memory_order_acquire))
                claimed.push_back(c);
            else if (expected != k_lit)
                busy.push_back(c);  // lighting elsewhere, or failed (reported by wait)
        }
        std::sort(claimed.begin() + static_cast<std::ptrdiff_t>(first), claimed.end());
    }
    /// Marks chunks this thread claimed lit (`ok`: their results, written before, become
    /// visible to every caller that sees them lit) or failed, and wakes their waiters.
    void publish(std::span<const int> claimed, bool ok) {
        for (int c : claimed) {
            m_state[c].store(ok ? k_lit : k_failed, std::memory_order_release);
            m_state[c].notify_all();
        }
    }
    /// Waits until every chunk of `busy` is lit; throws ChunkLightingFailed for one that
    /// failed.
    void wait(std::span<const int> busy) const {
        for (int c : busy) {
            uint8_t v = m_state[c].load(std::memory_order_acquire);
            while (v == k_lighting) {
                m_state[c].wait(v, std::memory_order_acquire);
                v = m_state[c].load(std::memory_order_acquire);
            }
            if (v != k_lit) throw ChunkLightingFailed();
        }
    }

    /// claim(), then work(claimed) once with the claimed chunks in ascending order if there
    /// are any, publish(), then wait() for the rest of `wanted`. Returns how many chunks this
    /// call claimed. If work throws, the claimed chunks are marked failed and the exception
    /// propagates.
    template <class Work>
    int light(std::span<const int> wanted, Work&& work) {
        std::vector<int> claimed, busy;
        claim(wanted, claimed, busy);
        if (!claimed.empty()) {
            try {
                work(std::span<const int>(claimed));
            } catch (...) {
                publish(claimed, false);
                throw;
            }
            publish(claimed, true);
        }
        wait(busy);
        return static_cast<int>(claimed.size());
    }

private:
    static constexpr uint8_t k_unlit = 0, k_lighting = 1, k_lit = 2, k_failed = 3;

    std::unique_ptr<std::atomic<uint8_t>[]> m_state;
    int m_count = 0;
};

}  // namespace tress
