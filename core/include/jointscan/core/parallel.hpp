#pragma once
// The one thread helper: a parallel loop over [0, n) on `threads` std::threads (1 = inline, in
// order; 0 or less = one per hardware thread). Items are handed out one at a time, so uneven items balance; exceptions propagate
// (the first one thrown is rethrown after every thread has stopped). No spinning worker pool:
// an idle OpenMP team spin-waits and steals the CPU from the busy thread on a loaded machine.
//
// Results do not depend on the thread count when each item writes its own output slot. A loop
// whose items are too small for a thread each (a point of an ICP) runs over `Blocks` instead:
// a partition of [0, n) that depends on n alone, so per-block partial sums, added in block
// order, are the same whatever the number of threads.
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace jointscan {

template <typename Body>
void parallel_for(int n, int threads, const Body& body) {
  if (threads <= 0) threads = static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, std::min(threads, n));
  if (threads == 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      try {
        body(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = n;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// [0, n) in consecutive blocks of `size` items (the last one shorter): block b is
// [begin(b), end(b)). The default size keeps a small range on one thread: a fresh thread costs
// tens of microseconds, and on a loaded machine every join waits for a thread that may not be
// running (an ICP iteration over 2000 points takes 1-3 ms; measured on a 2-core machine shared
// with a compile, splitting it doubled the ICP's time).
struct Blocks {
  static constexpr int kDefaultSize = 4096;
  int n = 0;
  int size = kDefaultSize;

  explicit Blocks(int n, int size = kDefaultSize) : n(n), size(size) {}
  int count() const { return (n + size - 1) / size; }
  int begin(int b) const { return b * size; }
  int end(int b) const { return std::min(n, (b + 1) * size); }
};

// parallel_for over the blocks of [0, n): fn(begin, end, block).
template <typename Fn>
void parallel_for_blocks(const Blocks& blocks, int threads, const Fn& fn) {
  parallel_for(blocks.count(), threads, [&](int b) { fn(blocks.begin(b), blocks.end(b), b); });
}

}  // namespace jointscan
