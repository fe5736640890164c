// Statistics: per-thread counters merge by sum and maxima by max, whatever the thread count, and
// the report prints a maximum with its fractional part.
#include "reyes/util/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

namespace tress {
namespace {

const stats::Counter s_test_count("test/stats count");
const stats::Maximum s_test_max("test/stats maximum");

// Value i of a fixed sequence whose maximum (at i = 7919) is 7919.25.
double value(int i) {
    return i == 7919 ? 7919.25 : double((i * 37) % 5000) + 0.5;
}

// Updates the maximum with values [0, n) spread round-robin over `threads` threads.
void run(int threads, int n) {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
        pool.emplace_back([=] {
            for (int i = t; i < n; i += threads) {
                s_test_max.update(value(i));
                s_test_count.add(i);
            }
        });
    for (std::thread& th : pool) th.join();
}

TEST(Stats, MaximumMergesByMaxForAnyThreadCount) {
    constexpr int n = 10000;
    const int64_t sum = int64_t(n) * (n - 1) / 2;
    for (int threads : {1, 2, 3, 8}) {
        stats::reset();
        run(threads, n);
        const auto snap = stats::snapshot();
        const stats::Value& m = snap.at("test/stats maximum");
        EXPECT_EQ(m.kind, stats::Kind::maximum);
        EXPECT_EQ(m.real, 7919.25) << threads << " threads";
        EXPECT_EQ(m.value, 7919) << threads << " threads";
        EXPECT_EQ(snap.at("test/stats count").value, sum) << threads << " threads";
    }
}

TEST(Stats, MaximumIgnoresSmallerValuesAndNaNAndResets) {
    stats::reset();
    EXPECT_EQ(stats::snapshot().at("test/stats maximum").real, 0.0);
    s_test_max.update(2.5);
    s_test_max.update(1.0);
    s_test_max.update(std::nan(""));
    s_test_max.update(-3.0);
    EXPECT_EQ(stats::snapshot().at("test/stats maximum").real, 2.5);
    // A finished thread's maximum still counts.
    std::thread([] { s_test_max.update(4.75); }).join();
    EXPECT_EQ(stats::snapshot().at("test/stats maximum").real, 4.75);
    stats::reset();
    EXPECT_EQ(stats::snapshot().at("test/stats maximum").real, 0.0);
}

TEST(Stats, FormatPrintsTheMaximumWithItsFraction) {
    stats::reset();
    s_test_max.update(0.125);
    const std::string text = stats::format(stats::snapshot());
    EXPECT_NE(text.find("test/stats maximum"), std::string::npos) << text;
    EXPECT_NE(text.find(" 0.125\n"), std::string::npos) << text;
    stats::reset();
    EXPECT_EQ(stats::format(stats::snapshot()).find("test/stats maximum"), std::string::npos);
}

}  // namespace
}  // namespace tress
