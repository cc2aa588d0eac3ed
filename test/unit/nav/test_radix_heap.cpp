// util::RadixHeap, the open list of A* and of DWA's distance grids: against std::sort on seeded
// random monotone workloads (each push at or above the last popped key, as Dijkstra's), ties
// last-pushed first, a key below the last popped taken as equal to it, reuse after clear(),
// and the memory clear() keeps bounded.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <vector>

#include "whereami/util/radix_heap.hpp"

using whereami::util::RadixHeap;

TEST(RadixHeap, PopsInKeyOrderLikeASortOnMonotoneWorkloads) {
  std::mt19937_64 rng(20261222);
  RadixHeap<int> heap;
  for (int trial = 0; trial < 50; ++trial) {
    heap.clear();
    std::multiset<std::uint64_t> reference;
    std::uint64_t last = 0;
    int id = 0;
    const std::uint64_t spread = trial % 2 ? 1000 : (1ull << 40);
    for (int step = 0; step < 2000; ++step) {
      if (reference.empty() || rng() % 3 != 0) {
        const std::uint64_t key = last + rng() % spread;
        heap.push(key, id++);
        reference.insert(key);
      } else {
        ASSERT_FALSE(heap.empty());
        const auto [key, value] = heap.pop();
        ASSERT_EQ(key, *reference.begin()) << "trial " << trial << " step " << step;
        reference.erase(reference.begin());
        ASSERT_GE(key, last);
        last = key;
        (void)value;
      }
      ASSERT_EQ(heap.size(), reference.size());
    }
    while (!heap.empty()) {
      const auto e = heap.pop();
      ASSERT_EQ(e.first, *reference.begin());
      reference.erase(reference.begin());
    }
    EXPECT_TRUE(reference.empty());
  }
}

TEST(RadixHeap, TiesComeLastPushedFirstAndALowKeyIsTakenAsTheLastPopped) {
  RadixHeap<char> heap;
  heap.push(10, 'a');
  heap.push(10, 'b');
  heap.push(12, 'c');
  EXPECT_EQ(heap.pop().second, 'b');
  EXPECT_EQ(heap.pop().second, 'a');
  heap.push(3, 'd');  // below the last popped (10): rounding, popped next, as 10
  const auto e = heap.pop();
  EXPECT_EQ(e.second, 'd');
  EXPECT_EQ(e.first, 10u);
  EXPECT_EQ(heap.pop().second, 'c');
  EXPECT_TRUE(heap.empty());
  heap.clear();  // a new search starts again from key 0
  heap.push(1, 'e');
  EXPECT_EQ(heap.pop().first, 1u);
}

TEST(RadixHeap, ClearKeepsABoundedAmountOfMemory) {
  RadixHeap<int> heap;
  std::mt19937_64 rng(7);
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 1000000; ++i) heap.push(rng() % (1ull << 30), i);
    for (int i = 0; i < 100000; ++i) heap.pop();
    heap.clear();
    EXPECT_LE(heap.capacity(), 65 * RadixHeap<int>::kRetain) << "round " << round;
  }
}
