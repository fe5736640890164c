// The claim protocol on a deferred grid's lighting chunks (reyes/chunk_claims.h): every chunk is
// lit exactly once however many threads want it, a caller sees the results of every chunk it
// asked for when light() returns, and lighting that throws fails its chunks for every other
// caller instead of leaving them waiting for ever.
#include "reyes/chunk_claims.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <new>
#include <thread>
#include <vector>

namespace tress {
namespace {

// Runs f on another thread and returns its result, or aborts the test binary when f has not
// returned within a generous bound: a caller left waiting for a chunk would otherwise hang the
// test (the future's destructor joins the thread).
template <class F>
auto within_bound(F f) {
    auto done = std::async(std::launch::async, std::move(f));
    if (done.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
        std::fprintf(stderr, "a caller still waits for a chunk whose lighting failed\n");
        std::abort();
    }
    return done.get();
}

TEST(ChunkClaims, EveryChunkIsLitOnceAndVisibleToEveryCaller) {
    constexpr int k_chunks = 257, k_threads = 4, k_rounds = 200;
    ChunkClaims claims(k_chunks);
    std::vector<std::atomic<int>> times_lit(k_chunks);
    std::vector<int> value(k_chunks, 0);  // written by the one thread that lights the chunk
    std::atomic<int> missing{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < k_threads; ++t)
        threads.emplace_back([&, t] {
            for (int r = 0; r < k_rounds; ++r) {
                // Overlapping windows, in both orders, so threads contend for the same chunks.
                std::vector<int> wanted;
                const int start = (r * 7 + t * 13) % k_chunks;
                for (int k = 0; k < 9; ++k)
                    wanted.push_back((start + (t % 2 ? -k : k) + k_chunks) % k_chunks);
                claims.light(wanted, [&](std::span<const int> claimed) {
                    for (size_t i = 1; i < claimed.size(); ++i)
                        ASSERT_LT(claimed[i - 1], claimed[i]);
                    for (int c : claimed) {
                        times_lit[c].fetch_add(1);
                        value[c] = c + 1;
                    }
                });
                for (int c : wanted)
                    if (value[c] != c + 1 || !claims.lit(c)) missing.fetch_add(1);
            }
        });
    for (std::thread& t : threads) t.join();
    EXPECT_EQ(missing.load(), 0);
    int lit = 0;
    for (int c = 0; c < k_chunks; ++c) {
        EXPECT_LE(times_lit[c].load(), 1) << c;
        lit += times_lit[c].load();
    }
    EXPECT_GT(lit, k_chunks / 2);  // the windows cover most chunks
}

TEST(ChunkClaims, CallersOfSeveralGridsInOppositeOrdersNeverWaitOnEachOther) {
    // reyes/shade.cpp's light_chunks() of several grids: claim on every grid, light, publish,
    // then wait. Two threads wanting the same chunks of two grids in opposite orders, many
    // times: each returns with every chunk it wanted lit, each chunk lit once (a thread that
    // waited before publishing its own claims would leave both waiting for ever).
    constexpr int k_chunks = 64, k_rounds = 300;
    ChunkClaims a(k_chunks), b(k_chunks);
    std::vector<std::atomic<int>> times(2 * k_chunks);
    auto caller = [&](bool reversed) {
        int missing = 0;
        for (int r = 0; r < k_rounds; ++r) {
            std::vector<int> wanted;
            for (int k = 0; k < 5; ++k) wanted.push_back((r * 3 + k) % k_chunks);
            ChunkClaims* grids[2] = {reversed ? &b : &a, reversed ? &a : &b};
            std::vector<int> claimed[2], busy[2];
            for (int g = 0; g < 2; ++g) grids[g]->claim(wanted, claimed[g], busy[g]);
            for (int g = 0; g < 2; ++g) {
                const int base = grids[g] == &a ? 0 : k_chunks;
                for (int c : claimed[g]) times[base + c].fetch_add(1);
                grids[g]->publish(claimed[g], true);
            }
            for (int g = 0; g < 2; ++g) grids[g]->wait(busy[g]);
            for (int c : wanted) missing += !a.lit(c) + !b.lit(c);
        }
        return missing;
    };
    const int missing = within_bound([&] {
        auto other = std::async(std::launch::async, caller, true);
        return caller(false) + other.get();
    });
    EXPECT_EQ(missing, 0);
    for (int c = 0; c < 2 * k_chunks; ++c) EXPECT_LE(times[c].load(), 1) << c;
}

TEST(ChunkClaims, ReturnsHowManyChunksTheCallLit) {
    ChunkClaims claims(8);
    int calls = 0;
    auto count = [&](std::span<const int>) { ++calls; };
    const std::vector<int> a = {1, 2, 3}, b = {2, 3, 4, 5};
    EXPECT_EQ(claims.light(a, count), 3);
    EXPECT_EQ(claims.light(b, count), 2);
    EXPECT_EQ(claims.light(a, count), 0);
    EXPECT_EQ(calls, 2);  // no call when nothing is claimed
    EXPECT_TRUE(claims.lit(5));
    EXPECT_FALSE(claims.lit(0));
}

TEST(ChunkClaims, AFailedChunkFailsLaterCallers) {
    ChunkClaims claims(4);
    const std::vector<int> wanted = {0, 1};
    EXPECT_THROW(claims.light(wanted, [](std::span<const int>) { throw std::bad_alloc(); }),
                 std::bad_alloc);
    bool called = false, failed = false;
    const std::vector<int> again = {1, 2};
    within_bound([&] {
        try {
            claims.light(again, [&](std::span<const int> c) {
                called = true;
                EXPECT_EQ(c.size(), 1u);  // chunk 2 is still claimed and lit; only 1 failed
            });
        } catch (const ChunkLightingFailed&) {
            failed = true;
        }
        return 0;
    });
    EXPECT_TRUE(failed);
    EXPECT_TRUE(called);
    EXPECT_TRUE(claims.lit(2));
    EXPECT_FALSE(claims.lit(1));
}

TEST(ChunkClaims, AWaiterIsReleasedWhenTheLightingThreadFails) {
    ChunkClaims claims(2);
    std::promise<void> claimed;
    std::atomic<bool> waiter_started{false};
    const std::vector<int> wanted = {0};
    std::thread lighter([&] {
        try {
            claims.light(wanted, [&](std::span<const int>) {
                claimed.set_value();
                while (!waiter_started.load()) std::this_thread::yield();
                // Give the waiter time to block on the chunk, then fail.
                std::this_thread::sleep_for(std::chrono::milliseconds(50));
                throw std::runtime_error("lighting failed");
            });
        } catch (const std::runtime_error&) {
        }
    });
    claimed.get_future().wait();
    const bool released_by_failure = within_bound([&] {
        waiter_started.store(true);
        try {
            claims.light(wanted, [](std::span<const int>) { ADD_FAILURE() << "claimed twice"; });
        } catch (const ChunkLightingFailed&) {
            return true;
        }
        return false;
    });
    EXPECT_TRUE(released_by_failure);
    lighter.join();
}

}  // namespace
}  // namespace tress
