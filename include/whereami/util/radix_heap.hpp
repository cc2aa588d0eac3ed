// A radix heap (Ahuja, Mehlhorn, Orlin & Tarjan 1990): a priority queue of unsigned integer
// keys for searches whose popped keys never decrease - Dijkstra, and A* with a consistent
// heuristic. Bucket 0 holds keys equal to the last popped; bucket i > 0 those whose highest bit
// differing from it is bit i - 1. A push is a few bit operations; a pop empties the lowest
// non-empty bucket into lower ones only when bucket 0 has run out, so each entry moves at most
// 64 times in all and, in practice, once or twice. Against a binary heap's sift through memory
// it made A* on a 1600 x 1200 costmap 2.4 times faster, and a DWA cycle 1.6 (docs/nav.md).
//
// The caller turns its (float) costs into keys by scaling: the order within one key is the
// reverse of pushing (the most recently pushed first), so a search stays within one quantum of
// optimal. A key below the last popped (rounding) is taken as equal to it: popped next.
// Buckets keep their memory between searches, up to a bound (clear()).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace whereami::util {

template <typename T>
class RadixHeap {
 public:
  /// Empty, for the next search. A bucket keeps its memory unless it grew past kRetain
  /// entries: 65 buckets each keeping the most it ever held could keep many times the largest
  /// open list, a process's memory creeping up search after search.
  void clear() {
    for (auto& b : buckets_) {
      if (b.capacity() > kRetain) {
        std::vector<std::pair<std::uint64_t, T>>().swap(b);
      } else {
        b.clear();
      }
    }
    last_ = 0;
    size_ = 0;
  }
  static constexpr std::size_t kRetain = 4096;
  /// Entries the buckets have room for (their memory).
  std::size_t capacity() const {
    std::size_t n = 0;
    for (const auto& b : buckets_) n += b.capacity();
    return n;
  }
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }

  void push(std::uint64_t key, const T& value) {
    key = std::max(key, last_);
    buckets_[bucketOf(key)].emplace_back(key, value);
    ++size_;
  }

  /// The entry with the lowest key (of those equal, the last pushed); the heap must not be
  /// empty.
  std::pair<std::uint64_t, T> pop() {
    if (buckets_[0].empty()) {
      std::size_t i = 1;
      while (buckets_[i].empty()) ++i;
      auto& from = buckets_[i];
      std::uint64_t lowest = from.front().first;
      for (const auto& e : from) lowest = std::min(lowest, e.first);
      last_ = lowest;
      for (const auto& e : from) buckets_[bucketOf(e.first)].push_back(e);
      from.clear();
    }
    const auto e = buckets_[0].back();
    buckets_[0].pop_back();
    --size_;
    return e;
  }

 private:
  std::size_t bucketOf(std::uint64_t key) const {
    return key == last_ ? 0 : 64 - static_cast<std::size_t>(__builtin_clzll(key ^ last_));
  }

  std::array<std::vector<std::pair<std::uint64_t, T>>, 65> buckets_;
  std::uint64_t last_ = 0;
  std::size_t size_ = 0;
};

}  // namespace whereami::util
