// What `jointscan process` costs on sensor-sized input (docs/testing.md#bench_scale): per set,
// the wall seconds of each stage (pipeline::StageSeconds, measured inside process_scan_folder)
// and the run's peak resident memory (getrusage's ru_maxrss of a child process that runs only
// that set), the minimum over --repeat runs. Sweeps of points per scan and of the scan count fit
// the exponent b of time ~ size^b by least squares on the logarithms.
//
// usage: bench_scale [--repeat N] [--threads N] [--timeout S] [--data DIR] SET...
//   SET   a folder of scans, or a simulated set (`jointscan simulate`, made once into DIR,
//         default /tmp/bench_scale_data, and reused):
//     sl-floor       8 structured-light frames 720 x 540 of the cabinet, floor in view (~300k points)
//     laser-1m       8 laser scans 2000 x 1500 of the cabinet (~1M points)
//     sweep-points   8 laser scans of the cabinet at ~30k, 100k, 300k and 1M points
//     sweep-scans    4, 8, 12 and 16 laser scans of the cabinet at ~30k points
// A run over --timeout seconds (default 600) is stopped and shown as T/O, with the stage times
// it had added up (the stage it was in not counted).
#include <poll.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include "jointscan/core/errors.hpp"
#include "jointscan/pipeline/process.hpp"

namespace {

namespace fs = std::filesystem;
using jointscan::pipeline::StageSeconds;

struct Options {
  int repeat = 1, threads = 2;
  double timeout_s = 600;
  fs::path data = "/tmp/bench_scale_data";
};

// One run of process in a child process, as the parent sees it.
struct Run {
  StageSeconds seconds;
  double wall_s = 0;
  long rss_kb = 0;
  int exit = 0;  // 0 joint, 1 no result (or rigid), 2 bad input, -1 crashed or timed out
  bool timed_out = false;
};

// What the child sends back through its pipe.
struct ChildReport {
  StageSeconds seconds;
  double wall_s;
  int exit;
};

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

Run run_once(const fs::path& scans, const Options& opt) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const fs::path out = fs::temp_directory_path() / ("bench_scale_out_" + std::to_string(::getpid()));
  // The child's stage times so far, shared with the parent: a run stopped at the timeout still
  // shows where its time went.
  void* shared = ::mmap(nullptr, sizeof(StageSeconds), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (shared == MAP_FAILED) throw std::runtime_error("mmap failed");
  StageSeconds* running = new (shared) StageSeconds();
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(fds[0]);
    ChildReport report{};
    const auto start = std::chrono::steady_clock::now();
    try {
      jointscan::pipeline::ProcessOptions o;
      o.scan_dir = scans.string();
      o.out_dir = out.string();
      o.threads = opt.threads;
      o.quiet = true;
      o.running_seconds = running;
      const auto outcome = jointscan::pipeline::process_scan_folder(o);
      report.seconds = outcome.seconds;
      report.exit = outcome.no_joint_reason.empty() ? 0 : 1;
    } catch (const jointscan::NoResultError&) {
      report.exit = 1;
    } catch (const std::exception& e) {
      std::cerr << "bench_scale: " << scans << ": " << e.what() << "\n";
      report.exit = 2;
    }
    report.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::error_code ec;
    fs::remove_all(out, ec);
    const ssize_t written = ::write(fds[1], &report, sizeof report);
    ::_exit(written == sizeof report ? 0 : 3);
  }
  ::close(fds[1]);
  Run run;
  pollfd wait_for{fds[0], POLLIN, 0};
  ChildReport report{};
  const int ready = ::poll(&wait_for, 1, static_cast<int>(opt.timeout_s * 1000));
  if (ready == 1 && ::read(fds[0], &report, sizeof report) == sizeof report) {
    run.seconds = report.seconds;
    run.wall_s = report.wall_s;
    run.exit = report.exit;
  } else {
    ::kill(child, SIGKILL);
    run.timed_out = ready == 0;
    run.exit = -1;
    run.wall_s = opt.timeout_s;
    run.seconds = *running;  // up to the stage it was in
  }
  ::close(fds[0]);
  int status = 0;
  rusage usage{};
  ::wait4(child, &status, 0, &usage);
  run.rss_kb = usage.ru_maxrss;
  ::munmap(shared, sizeof(StageSeconds));
  if (run.timed_out) {
    std::error_code ec;
    fs::remove_all(out, ec);
  }
  return run;
}

// The fastest of opt.repeat runs (its stage times), with the largest peak RSS of them.
Run best_of(const fs::path& scans, const Options& opt) {
  Run best;
  long rss = 0;
  for (int k = 0; k < opt.repeat; ++k) {
    const Run run = run_once(scans, opt);
    rss = std::max(rss, run.rss_kb);
    if (k == 0 || run.wall_s < best.wall_s) best = run;
    if (run.timed_out) break;
  }
  best.rss_kb = rss;
  return best;
}

// Scans and average points per scan of a folder, from the PLY headers.
std::pair<int, long> folder_size(const fs::path& dir) {
  int scans = 0;
  long points = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".ply") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::string line;
    while (std::getline(in, line) && line.rfind("end_header", 0) != 0)
      if (line.rfind("element vertex ", 0) == 0) points += std::atol(line.c_str() + 15);
    ++scans;
  }
  return {scans, scans ? points / scans : 0};
}

// `jointscan simulate` of the cabinet into opt.data/name (made once; a folder holding
// .complete is reused).
fs::path simulated(const std::string& name, const std::string& options, const Options& opt) {
  const fs::path dir = opt.data / name;
  if (fs::exists(dir / ".complete")) return dir;
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cmd = std::string("\"") + JOINTSCAN_EXE + "\" simulate --object builtin:cabinet --reposition " +
                          options + " -o \"" + dir.string() + "\" >/dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("simulation failed: " + cmd);
  std::ofstream(dir / ".complete") << options << "\n";
  return dir;
}

// The laser set of about `points` points per scan (the cabinet fills about 10% of the image at
// the simulator's default distance for 8 scans).
fs::path laser_set(long points, int scans, const Options& opt) {
  const double pixels = points / 0.10;
  const int width = static_cast<int>(std::lround(std::sqrt(pixels * 4.0 / 3.0)));
  const int height = width * 3 / 4;
  return simulated("laser_" + std::to_string(scans) + "x" + std::to_string(width) + "x" + std::to_string(height),
                   "--scans " + std::to_string(scans) + " --width " + std::to_string(width) + " --height " +
                       std::to_string(height),
                   opt);
}

void print_header() {
  std::printf("%-34s %5s %8s %6s %6s %6s %6s %6s %6s %6s %6s %6s %6s %7s %6s %7s %4s  %s\n", "set", "scans", "points",
              "read", "geom", "backgr", "align", "segmnt", "track", "refine", "estim", "mesh", "write", "total",
              "chains", "rss_MB", "exit", "load (1, 5, 15 min)");
}

Run print_row(const std::string& label, const fs::path& dir, const Options& opt) {
  const auto [scans, points] = folder_size(dir);
  const Run r = best_of(dir, opt);
  const StageSeconds& s = r.seconds;
  std::printf("%-34s %5d %8ld %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %7.2f %6d %7.0f %4s  %s\n",
              label.c_str(), scans, points, s.read, s.geometry, s.background, s.align, s.segment, s.track, s.refine,
              s.estimate, s.mesh, s.write, r.wall_s, s.chains, r.rss_kb / 1024.0,
              r.timed_out ? "T/O" : std::to_string(r.exit).c_str(), load_average().c_str());
  std::fflush(stdout);
  return r;
}

// Least-squares slope of log(time) over log(size).
double growth_exponent(const std::vector<double>& size, const std::vector<double>& time) {
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < size.size(); ++k) mx += std::log(size[k]), my += std::log(time[k]);
  mx /= size.size(), my /= size.size();
  double sxy = 0, sxx = 0;
  for (std::size_t k = 0; k < size.size(); ++k) {
    const double dx = std::log(size[k]) - mx;
    sxy += dx * (std::log(time[k]) - my);
    sxx += dx * dx;
  }
  return sxx > 0 ? sxy / sxx : 0.0;
}

void sweep(const std::string& what, const std::vector<std::pair<long, int>>& sets, bool over_points,
           const Options& opt) {
  std::vector<double> size, time;
  for (const auto& [points, scans] : sets) {
    const fs::path dir = laser_set(points, scans, opt);
    const Run r = print_row(dir.filename().string(), dir, opt);
    if (r.exit < 0) continue;
    const auto [n, per_scan] = folder_size(dir);
    size.push_back(over_points ? per_scan : n);
    time.push_back(r.wall_s);
  }
  if (size.size() >= 2)
    std::printf("growth exponent of the total time in %s: %.2f (fit over %zu sets)\n", what.c_str(),
                growth_exponent(size, time), size.size());
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  std::vector<std::string> sets;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if ((arg == "--repeat" || arg == "--threads" || arg == "--timeout" || arg == "--data") && a + 1 < argc) {
      const std::string value = argv[++a];
      if (arg == "--repeat") opt.repeat = std::max(1, std::atoi(value.c_str()));
      if (arg == "--threads") opt.threads = std::max(1, std::atoi(value.c_str()));
      if (arg == "--timeout") opt.timeout_s = std::atof(value.c_str());
      if (arg == "--data") opt.data = value;
    } else if (!arg.empty() && arg[0] != '-') {
      sets.push_back(arg);
    } else {
      std::cerr << "usage: bench_scale [--repeat N] [--threads N] [--timeout S] [--data DIR] "
                   "SET... (a scan folder, sl-floor, laser-1m, sweep-points, sweep-scans)\n";
      return 2;
    }
  }
  std::printf("bench_scale: %d thread(s), best of %d run(s); stage wall seconds; load at start %s\n", opt.threads,
              opt.repeat, load_average().c_str());
  print_header();
  for (const std::string& set : sets) {
    if (set == "sl-floor")
      print_row(set, simulated("sl_floor_8x720x540", "--sensor structured-light --floor --scans 8 --width 720 --height 540", opt), opt);
    else if (set == "laser-1m")
      print_row(set, laser_set(1000000, 8, opt), opt);
    else if (set == "sweep-points")
      sweep("points per scan", {{30000, 8}, {100000, 8}, {300000, 8}, {1000000, 8}}, true, opt);
    else if (set == "sweep-scans")
      sweep("scans", {{30000, 4}, {30000, 8}, {30000, 12}, {30000, 16}}, false, opt);
    else if (fs::is_directory(set))
      print_row(fs::path(set).filename().string(), set, opt);
    else {
      std::cerr << "bench_scale: " << set << " is neither a folder nor a known set\n";
      return 2;
    }
  }
  return 0;
}
