// A small fixed pool of worker threads for data-parallel loops whose results must not depend on
// how many threads ran them. The work is cut into blocks by the caller (a fixed block size, not
// a share per thread), each block is computed by exactly one thread and writes only its own
// outputs, and any reduction over blocks is done by the caller in block order afterwards: the
// same inputs give the same bits with 1 thread or 16.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace whereami::util {

class ThreadPool {
 public:
  /// `threads` threads in all, the caller's included (so `threads - 1` workers); <= 1: none,
  /// every loop runs on the caller.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Calls `body(b)` for every block b in [0, blocks), spread over the threads, and returns when
  /// all have run. Not reentrant: one loop at a time per pool (the localiser's own thread).
  void forEachBlock(std::size_t blocks, const std::function<void(std::size_t)>& body);

 private:
  void work();
  void runBlocks();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(std::size_t)>* body_ = nullptr;
  std::size_t blocks_ = 0, next_ = 0, finished_ = 0;
  std::size_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
};

}  // namespace whereami::util
