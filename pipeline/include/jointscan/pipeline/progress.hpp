#pragma once
// Progress lines on stderr: "[  3.1 s] stage: message", silent with --quiet. On a terminal,
// the per-scan lines of a stage end with an estimate of the time the stage has left.
#include <chrono>
#include <string>

namespace jointscan::pipeline {

class Progress {
 public:
  explicit Progress(bool quiet);
  // One line: elapsed time, stage, message.
  void report(const std::string& stage, const std::string& message) const;
  // "scan i of N (file)" with i counted from 1. On a terminal, from the stage's second scan on,
  // ", ETA 12 s": the stage's time so far per scan started, times the scans left (scans may
  // run in parallel and in any order, so this counts the calls, not i).
  void scan(const std::string& stage, int i, int n, const std::string& file) const;
  // Warnings are printed even with --quiet.
  void warn(const std::string& message) const;
  double elapsed_s() const;

 private:
  bool quiet_;
  bool terminal_;  // stderr is a terminal: ETAs shown
  std::chrono::steady_clock::time_point start_;
  // The stage of the last scan() call, when its first scan() came, and how many came.
  mutable std::string eta_stage_;
  mutable std::chrono::steady_clock::time_point eta_start_;
  mutable int eta_started_ = 0;
};

}  // namespace jointscan::pipeline
