#include "jointscan/pipeline/progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <mutex>

namespace jointscan::pipeline {

namespace {
std::mutex& stderr_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

Progress::Progress(bool quiet)
    : quiet_(quiet), terminal_(::isatty(::fileno(stderr)) != 0), start_(std::chrono::steady_clock::now()) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::report(const std::string& stage, const std::string& message) const {
  if (quiet_) return;
  std::lock_guard<std::mutex> lock(stderr_mutex());
  std::fprintf(stderr, "[%6.1f s] %s: %s\n", elapsed_s(), stage.c_str(), message.c_str());
}

void Progress::scan(const std::string& stage, int i, int n, const std::string& file) const {
  std::string eta;
  if (terminal_ && !quiet_) {
    std::lock_guard<std::mutex> lock(stderr_mutex());
    const auto now = std::chrono::steady_clock::now();
    if (stage != eta_stage_ || eta_started_ >= n) {  // a new stage, or the same one again
      eta_stage_ = stage;
      eta_start_ = now;
      eta_started_ = 0;
    }
    if (eta_started_ > 0) {
      const double per_scan = std::chrono::duration<double>(now - eta_start_).count() / eta_started_;
      eta = ", ETA " + std::to_string(static_cast<int>(std::ceil(per_scan * (n - eta_started_)))) + " s";
    }
    ++eta_started_;
  }
  report(stage, "scan " + std::to_string(i + 1) + " of " + std::to_string(n) + " (" + file + ")" + eta);
}

void Progress::warn(const std::string& message) const {
  std::lock_guard<std::mutex> lock(stderr_mutex());
  std::fprintf(stderr, "warning: %s\n", message.c_str());
}

}  // namespace jointscan::pipeline
