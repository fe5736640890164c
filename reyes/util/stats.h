// Render statistics: named counters and timers that any stage can declare at namespace scope,
//   static stats::Counter s_grids("reyes/grids");
// and bump from any thread without contention (each thread owns a block of slots; a report sums
// the blocks after the work is done). Also peak memory. Thread-safe for add(); snapshot() and
// reset() must not race with adds.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

namespace tress::stats {

enum class Kind { count, time_ns, bytes };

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

struct Value {
    Kind kind;
    int64_t value;
};

/// Sums of every counter over all threads, by name (sorted).
std::map<std::string, Value> snapshot();
/// Sets every counter of every thread to zero.
void reset();
/// Peak resident set size of the process, in bytes.
int64_t peak_memory_bytes();
/// Human-readable table of a snapshot (counters with value 0 are skipped).
std::string format(const std::map<std::string, Value>& values);

}  // namespace tress::stats
