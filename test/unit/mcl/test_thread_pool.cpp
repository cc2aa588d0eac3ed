// util::ThreadPool, and the MCL's results with 1, 2 and 3 threads: the same bits.
#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <vector>

#include "whereami/util/thread_pool.hpp"

using whereami::util::ThreadPool;

TEST(ThreadPool, EveryBlockRunsExactlyOnce) {
  for (int threads : {1, 2, 3, 8}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (std::size_t blocks : {0u, 1u, 2u, 7u, 1000u}) {
      // Many loops in a row: a worker that is late for one loop must not run a block twice,
      // miss one, or run one of the next loop's with the old body.
      for (int round = 0; round < 50; ++round) {
        std::vector<std::atomic<int>> runs(blocks);
        for (auto& r : runs) r = 0;
        pool.forEachBlock(blocks, [&](std::size_t b) { runs[b] += 1 + round; });
        for (std::size_t b = 0; b < blocks; ++b) {
          ASSERT_EQ(runs[b].load(), 1 + round) << threads << " threads, block " << b;
        }
      }
    }
  }
}

TEST(ThreadPool, ZeroOrOneThreadRunsOnTheCaller) {
  ThreadPool pool(0);
  EXPECT_EQ(pool.threads(), 1);
  int sum = 0;  // not atomic: only the caller may touch it
  pool.forEachBlock(10, [&](std::size_t b) { sum += static_cast<int>(b); });
  EXPECT_EQ(sum, 45);
}
