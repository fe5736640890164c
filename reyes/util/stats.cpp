#include "reyes/util/stats.h"

#include <fmt/format.h>
#include <sys/resource.h>

#include <array>
#include <atomic>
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

}  // namespace

Counter::Counter(const char* name, Kind kind) {
    Registry& r = registry();
    std::lock_guard lock(r.mutex);
    m_id = static_cast<int>(r.names.size());
    if (m_id >= k_max_counters) std::abort();
    r.names.emplace_back(name, kind);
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
        int64_t sum = 0;
        for (const auto& b : r.blocks) sum += (*b)[i].load(std::memory_order_relaxed);
        Value& v = out[r.names[i].first];
        v.kind = r.names[i].second;
        v.value += sum;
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
        if (v.value == 0) continue;
        switch (v.kind) {
            case Kind::count: out += fmt::format("  {:<44} {:>16}\n", name, v.value); break;
            case Kind::time_ns:
                out += fmt::format("  {:<44} {:>14.3f} s\n", name, v.value * 1e-9);
                break;
            case Kind::bytes:
                out += fmt::format("  {:<44} {:>13.1f} MB\n", name, v.value / (1024.0 * 1024.0));
                break;
        }
    }
    return out;
}

}  // namespace tress::stats
