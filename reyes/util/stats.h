// Render statistics: named counters and timers that any stage can declare at namespace scope,
//   static stats::Counter s_grids("reyes/grids");
// and bump from any thread without contention (each thread owns a block of slots; a report sums
// the blocks after the work is done). A Maximum keeps the largest value a thread saw in its own
// slot, and a report takes the largest over the threads (the merge is a max, so the result does
// not depend on how work was spread over threads). Also peak memory. Thread-safe for add() and
// update(); snapshot() and reset() must not race with them.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

namespace tress::stats {

enum class Kind { count, time_ns, bytes, maximum };

/// A named, per-thread accumulated integer. Declare with static storage duration.
class Counter {
public:
    explicit Counter(const char* name, Kind kind = Kind::count);
    void add(int64_t n = 1) const;
    int id() const { return m_id; }

private:
    int m_id;
};

/// Adds the wall time of its lifetime, in nanoseconds, to a time counter.
class ScopedTimer {
public:
    explicit ScopedTimer(const Counter& counter)
        : m_counter(counter), m_start(std::chrono::steady_clock::now()) {}
    ~ScopedTimer() {
        m_counter.add(std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now() - m_start)
                          .count());
    }
    ScopedTimer(const ScopedTimer&) = delete;
    ScopedTimer& operator=(const ScopedTimer&) = delete;

private:
    const Counter& m_counter;
    std::chrono::steady_clock::time_point m_start;
};

/// A named, per-thread running maximum of non-negative reals, merged over threads by max. Declare
/// with static storage duration. Reads 0 until a value above 0 is seen.
class Maximum {
public:
    explicit Maximum(const char* name);
    /// Raises this thread's maximum to x if x is larger (NaN is ignored).
    void update(double x) const;
    int id() const { return m_id; }

private:
    int m_id;
};

struct Value {
    Kind kind;
    int64_t value;      ///< the sum; for Kind::maximum the maximum rounded to the nearest integer
    double real = 0.0;  ///< Kind::maximum: the maximum itself (exact)
};

/// Sums of every counter (maxima of every Maximum) over all threads, by name (sorted).
std::map<std::string, Value> snapshot();
/// Sets every counter of every thread to zero.
void reset();
/// Peak resident set size of the process, in bytes.
int64_t peak_memory_bytes();
/// Human-readable table of a snapshot (counters with value 0 are skipped).
std::string format(const std::map<std::string, Value>& values);

}  // namespace tress::stats
