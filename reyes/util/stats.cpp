#include "reyes/util/stats.h"

#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

namespace tress::stats {

namespace {

constexpr int k_max_counters = 512;

struct Registry {
    std::mutex mutex;
    std::vector<std::pair<std::string, Kind>> names;
    // Blocks live until exit so a finished worker thread's counts are not lost.
    std::vector<std::unique_ptr<std::array<std::atomic<int64_t>, k_max_counters>>> blocks;
};

Registry& registry() {
    static Registry* r = new Registry;  // never destroyed: counters may be bumped at exit
    return *r;
}

std::array<std::atomic<int64_t>, k_max_counters>& thread_block() {
    thread_local std::array<std::atomic<int64_t>, k_max_counters>* block = [] {
        auto b = std::make_unique<std::array<std::atomic<int64_t>, k_max_counters>>();
        for (auto& v : *b) v.store(0, std::memory_order_relaxed);
        Registry& r = registry();
        std::lock_guard lock(r.mutex);
        r.blocks.push_back(std::move(b));
        return r.blocks.back().get();
    }();
    return *block;
}

int register_name(const char* name, Kind kind) {
    Registry& r = registry();
    std::lock_guard lock(r.mutex);
    const int id = static_cast<int>(r.names.size());
    if (id >= k_max_counters) std::abort();
    r.names.emplace_back(name, kind);
    return id;
}

// A maximum's slot holds the bits of a double; all-zero bits are +0.0, the value before any
// update (and after reset()).
double slot_real(const std::atomic<int64_t>& slot) {
    return std::bit_cast<double>(slot.load(std::memory_order_relaxed));
}

}  // namespace

Counter::Counter(const char* name, Kind kind) : m_id(register_name(name, kind)) {}

Maximum::Maximum(const char* name) : m_id(register_name(name, Kind::maximum)) {}

void Maximum::update(double x) const {
    // Only this thread writes its slot, so a relaxed compare and store is enough.
    auto& slot = thread_block()[m_id];
    if (x > slot_real(slot)) slot.store(std::bit_cast<int64_t>(x), std::memory_order_relaxed);
}

void Counter::add(int64_t n) const {
    // Only this thread writes its slot; relaxed load+store avoids a locked add.
    auto& slot = thread_block()[m_id];
    slot.store(slot.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
}

std::map<std::string, Value> snapshot() {
    Registry& r = registry();
    std::lock_guard lock(r.mutex);
    std::map<std::string, Value> out;
    for (size_t i = 0; i < r.names.size(); ++i) {
        const Kind kind = r.names[i].second;
        auto [it, inserted] = out.try_emplace(r.names[i].first, Value{kind, 0, 0.0});
        Value& v = it->second;
        v.kind = kind;
        if (kind == Kind::maximum) {
            // Counters of one name declared in several files merge the same way as threads.
            for (const auto& b : r.blocks) v.real = std::max(v.real, slot_real((*b)[i]));
            v.value = static_cast<int64_t>(std::llround(std::min(v.real, 9.0e18)));
        } else {
            int64_t sum = 0;
            for (const auto& b : r.blocks) sum += (*b)[i].load(std::memory_order_relaxed);
            v.value += sum;
        }
    }
    return out;
}

void reset() {
    Registry& r = registry();
    std::lock_guard lock(r.mutex);
    for (const auto& b : r.blocks)
        for (auto& v : *b) v.store(0, std::memory_order_relaxed);
}

int64_t peak_memory_bytes() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return static_cast<int64_t>(usage.ru_maxrss) * 1024;
}

std::string format(const std::map<std::string, Value>& values) {
    std::string out;
    for (const auto& [name, v] : values) {
        if (v.kind == Kind::maximum) {
            if (v.real > 0.0) out += fmt::format("  {:<44} {:>16.6g}\n", name, v.real);
            continue;
        }
        if (v.value == 0) continue;
        switch (v.kind) {
            case Kind::count: out += fmt::format("  {:<44} {:>16}\n", name, v.value); break;
            case Kind::time_ns:
                out += fmt::format("  {:<44} {:>14.3f} s\n", name, v.value * 1e-9);
                break;
            case Kind::bytes:
                out += fmt::format("  {:<44} {:>13.1f} MB\n", name, v.value / (1024.0 * 1024.0));
                break;
            case Kind::maximum: break;
        }
    }
    return out;
}

}  // namespace tress::stats
