#include "reyes/util/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace tress::log {

namespace {
std::atomic<Level> g_level{Level::warning};
std::mutex g_mutex;
}  // namespace

void set_level(Level l) { g_level = l; }
Level level() { return g_level.load(); }

void write(Level l, const std::string& message) {
    static const char* const prefix[] = {"debug", "info", "warning", "error", ""};
    std::lock_guard lock(g_mutex);
    std::fprintf(stderr, "tress: %s: %s\n", prefix[static_cast<int>(l)], message.c_str());
}

}  // namespace tress::log
