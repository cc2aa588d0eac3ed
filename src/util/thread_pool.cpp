#include "whereami/util/thread_pool.hpp"

namespace whereami::util {

ThreadPool::ThreadPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { work(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::forEachBlock(std::size_t blocks, const std::function<void(std::size_t)>& body) {
  if (blocks == 0) return;
  if (workers_.empty() || blocks == 1) {
    for (std::size_t b = 0; b < blocks; ++b) body(b);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    body_ = &body;
    blocks_ = blocks;
    next_ = finished_ = 0;
    ++generation_;
  }
  start_.notify_all();
  runBlocks();
  std::unique_lock<std::mutex> lock(mutex_);
  // Every block finished, and no worker still inside this loop (it would read body_).
  done_.wait(lock, [this] { return finished_ == blocks_ && busy_ == 0; });
  body_ = nullptr;
}

// Takes blocks until none is left; called by the caller and by every worker.
void ThreadPool::runBlocks() {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto* body = body_;
  ++busy_;
  while (next_ < blocks_) {
    const std::size_t b = next_++;
    lock.unlock();
    (*body)(b);
    lock.lock();
    ++finished_;
  }
  --busy_;
  if (finished_ == blocks_ && busy_ == 0) done_.notify_all();
}

void ThreadPool::work() {
  std::size_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stop_ || (generation_ != seen && body_ != nullptr); });
      if (stop_) return;
      seen = generation_;
    }
    runBlocks();
  }
}

}  // namespace whereami::util
