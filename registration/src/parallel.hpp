#pragma once
// Fork-join over an index range with std::thread: [0, n) split into `threads` contiguous
// blocks, fn(begin, end, block) on each. No spinning worker pool (an idle OpenMP team
// spin-waits and steals the CPU from the busy thread on a loaded 2-core machine), and a
// fixed partition, so per-block partial sums combine in a deterministic order.
#include <algorithm>
#include <thread>
#include <vector>

namespace jointscan::registration {

// Items below which a range stays on one thread: a fresh thread costs tens of microseconds,
// and on a loaded machine every join waits for a thread that may not be running. An ICP
// iteration over 2000 points (1-3 ms: measured on a 2-core machine shared with a compile,
// splitting it doubled the ICP's time) runs on the calling thread.
constexpr int kMinBlock = 4096;

template <typename Fn>
void parallel_blocks(int n, int threads, Fn&& fn) {
  threads = std::max(1, std::min(threads, n / kMinBlock + 1));
  if (threads == 1) {
    fn(0, n, 0);
    return;
  }
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t)
    pool.emplace_back([&, t] { fn(static_cast<int>(static_cast<long long>(n) * t / threads),
                                  static_cast<int>(static_cast<long long>(n) * (t + 1) / threads), t); });
  fn(0, static_cast<int>(static_cast<long long>(n) / threads), 0);
  for (auto& th : pool) th.join();
}

}  // namespace jointscan::registration
