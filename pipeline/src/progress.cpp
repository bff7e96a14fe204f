#include "jointscan/pipeline/progress.hpp"

#include <cstdio>
#include <mutex>

namespace jointscan::pipeline {

namespace {
std::mutex& stderr_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

Progress::Progress(bool quiet) : quiet_(quiet), start_(std::chrono::steady_clock::now()) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::report(const std::string& stage, const std::string& message) const {
  if (quiet_) return;
  std::lock_guard<std::mutex> lock(stderr_mutex());
  std::fprintf(stderr, "[%6.1f s] %s: %s\n", elapsed_s(), stage.c_str(), message.c_str());
}

void Progress::scan(const std::string& stage, int i, int n, const std::string& file) const {
  report(stage, "scan " + std::to_string(i + 1) + " of " + std::to_string(n) + " (" + file + ")");
}

void Progress::warn(const std::string& message) const {
  std::lock_guard<std::mutex> lock(stderr_mutex());
  std::fprintf(stderr, "warning: %s\n", message.c_str());
}

}  // namespace jointscan::pipeline
