#pragma once
// Progress lines on stderr: "[  3.1 s] stage: message", silent with --quiet.
#include <chrono>
#include <string>

namespace jointscan::pipeline {

class Progress {
 public:
  explicit Progress(bool quiet);
  // One line: elapsed time, stage, message.
  void report(const std::string& stage, const std::string& message) const;
  // "scan i of N (file)" with i counted from 1.
  void scan(const std::string& stage, int i, int n, const std::string& file) const;
  // Warnings are printed even with --quiet.
  void warn(const std::string& message) const;
  double elapsed_s() const;

 private:
  bool quiet_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace jointscan::pipeline
