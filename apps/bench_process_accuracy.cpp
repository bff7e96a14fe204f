// How often `jointscan process` meets the acceptance figures (docs/testing.md#acceptance-figures):
// each testdata set's simulation (testdata/README.md: the same `jointscan simulate` command)
// with seeds 1..N, every set processed and scored against its ground truth
// (simulation/process_score.hpp), one line per set and the share that meets. testdata/ holds
// seed 1 only, and one set cannot tell a method that holds from one that happens to land in the
// right basin there.
//
// With --two-scans, the two-scan sets instead: each object at two joint values (pliers 0 and 30
// deg, its scan range; cabinet 0 and 60; the dishwasher of tests/data/dishwasher.json, when
// ../shared/data holds its mesh, 0 and -60), scored with the two-scan figures (type right, axis
// within 1 deg and its position within 1% of the object's diagonal).
// Every set also reports the coverage of the reported 1-sigma: how often the axis direction
// error and the position error lie within the report's joint.uncertainty.
//
// usage: bench_process_accuracy [--seeds N] [--object NAME|all] [--two-scans] [--threads N] [--keep]
// (--keep leaves the simulated sets and outputs in the temporary folder it prints), or
//        bench_process_accuracy --score SCAN_DIR OUT_DIR   to score one existing output, or
//        bench_process_accuracy --matrix ...   objects x sensors x scenes (process_matrix.hpp).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "jointscan/simulation/process_score.hpp"
#include "process_matrix.hpp"

namespace {

namespace fs = std::filesystem;

struct SimulatedSet {
  std::string object;
  std::string simulate_options;  // testdata/README.md's command for this set, without seed and folder
};

const std::vector<SimulatedSet> kSets = {
    {"pliers", "--object builtin:pliers --scans 8 --reposition --reposition-deg 15 --width 400 --height 300"},
    {"cabinet", "--object builtin:cabinet --angles 0,18,36,54,72,90 --reposition --reposition-deg 15 "
                "--width 240 --height 180"},
};

const std::string kDishwasherMesh = std::string(JOINTSCAN_SHARED_DATA_DIR) + "/cad/dishwasher/ktc_dishwasher.stl";
const std::vector<SimulatedSet> kTwoScanSets = {
    {"pliers", "--object builtin:pliers --angles 0,30 --reposition --reposition-deg 15 --width 400 --height 300"},
    {"cabinet", "--object builtin:cabinet --angles 0,60 --reposition --reposition-deg 15 --width 240 --height 180"},
    {"dishwasher", "--object \"" + std::string(JOINTSCAN_SOURCE_DIR) + "/tests/data/dishwasher.json\" --mesh-dir \"" +
                       std::string(JOINTSCAN_SHARED_DATA_DIR) + "\" --angles 0,-60 --reposition --reposition-deg 20 "
                       "--reposition-shift 0.05"},
};

// The two-scan figures: the right type, the axis within 1 deg, its position within 1% of the
// object's diagonal.
bool meets_two_scan(const jointscan::sim::ProcessScore& s) {
  return s.type == s.true_type && s.has_axis && s.axis_error_deg <= 1.0 && s.position_error_fraction <= 0.01;
}

int run(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string("\"") + JOINTSCAN_EXE + "\" " + args + " >\"" + log.string() + "\" 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void usage() {
  std::cerr << "usage: bench_process_accuracy [--seeds N] [--object NAME|all] [--two-scans] [--threads N] [--keep]\n"
               "       bench_process_accuracy --score SCAN_DIR OUT_DIR\n";
}

void print_header() {
  std::printf("%-10s %4s %4s %-10s %8s %8s %9s %9s %9s %8s %8s  %s\n", "object", "seed", "exit", "type",
              "axis_deg", "sigma", "position%", "sigma%", "angle_deg", "labels%", "wall_s", "meets");
}

// One row: the score's figures, or what there is without an axis.
void print_row(const std::string& object, int seed, int exit_code, const jointscan::sim::ProcessScore* score,
               double wall, bool meets) {
  if (score && score->has_axis)
    std::printf("%-10s %4d %4d %-10s %8.3f %8.3f %9.3f %9.3f %9.3f %8.2f %8.1f  %s\n", object.c_str(), seed,
                exit_code, score->type.c_str(), score->axis_error_deg, score->axis_sigma_deg,
                100 * score->position_error_fraction, 100 * score->point_sigma / score->object_diagonal,
                score->max_angle_error_deg, 100 * score->label_accuracy, wall, meets ? "yes" : "no");
  else
    std::printf("%-10s %4d %4d %-10s %8s %8s %9s %9s %9s %8.2f %8.1f  no\n", object.c_str(), seed, exit_code,
                score ? score->type.c_str() : "no output", "-", "-", "-", "-", "-",
                score ? 100 * score->label_accuracy : 0.0, wall);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "--matrix") return jointscan::bench::process_matrix_main(argc - 1, argv + 1);
  if (argc == 4 && std::string(argv[1]) == "--score") {
    try {
      const jointscan::sim::ProcessScore score = jointscan::sim::score_process_output(argv[2], argv[3]);
      if (score.has_axis)
        std::printf("%s: axis %.3f deg, position %.3f%% of %.4f, worst angle %.3f deg, labels %.2f%%: %s\n",
                    argv[3], score.axis_error_deg, 100 * score.position_error_fraction, score.object_diagonal,
                    score.max_angle_error_deg, 100 * score.label_accuracy,
                    jointscan::sim::meets(score) ? "meets the acceptance figures"
                                                 : "does not meet the acceptance figures");
      else
        std::printf("%s: %s, no axis, labels %.2f%%: does not meet the acceptance figures\n", argv[3],
                    score.type.c_str(), 100 * score.label_accuracy);
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "bench_process_accuracy: " << e.what() << "\n";
      return 1;
    }
  }
  int seeds = 8, threads = 2;
  std::string which = "all";
  bool keep = false, two_scans = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--keep") {
      keep = true;
    } else if (arg == "--two-scans") {
      two_scans = true;
    } else if ((arg == "--seeds" || arg == "--object" || arg == "--threads") && a + 1 < argc) {
      const std::string value = argv[++a];
      if (arg == "--object") which = value;
      else if (arg == "--seeds") seeds = std::atoi(value.c_str());
      else threads = std::atoi(value.c_str());
    } else {
      usage();
      return 2;
    }
  }
  const std::vector<SimulatedSet>& sets = two_scans ? kTwoScanSets : kSets;
  bool known = which == "all";
  for (const SimulatedSet& set : sets) known |= which == set.object;
  if (seeds < 1 || threads < 1 || !known) {
    usage();
    return 2;
  }
  const fs::path root = fs::temp_directory_path() / ("bench_process_accuracy_" + std::to_string(::getpid()));
  fs::create_directories(root);
  print_header();
  for (const SimulatedSet& set : sets) {
    if (which != "all" && which != set.object) continue;
    if (set.object == "dishwasher" && !fs::exists(kDishwasherMesh)) {
      std::printf("%-10s skipped: %s is absent\n", set.object.c_str(), kDishwasherMesh.c_str());
      continue;
    }
    int met = 0, results = 0, right_type = 0, axis_covered = 0, point_covered = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      const fs::path scans = root / (set.object + "_" + std::to_string(seed)), out = scans.string() + "_out";
      if (run("simulate " + set.simulate_options + " --seed " + std::to_string(seed) + " -o \"" + scans.string() + "\"",
              root / "simulate.log") != 0) {
        std::cerr << "bench_process_accuracy: jointscan simulate failed, see " << (root / "simulate.log") << "\n";
        return 1;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const int exit_code = run("process \"" + scans.string() + "\" -o \"" + out.string() + "\" --quiet --threads " +
                                    std::to_string(threads),
                                scans.string() + "_process.log");
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      jointscan::sim::ProcessScore score;
      bool scored = false;
      try {
        score = jointscan::sim::score_process_output(scans.string(), out.string());
        scored = true;
      } catch (const std::exception& e) {
        std::cerr << "bench_process_accuracy: " << e.what() << "\n";
      }
      const bool meets = scored && (two_scans ? meets_two_scan(score) : jointscan::sim::meets(score));
      met += meets;
      results += scored && score.has_axis;
      right_type += scored && score.type == score.true_type;
      if (scored && score.has_axis) {
        axis_covered += score.axis_error_deg <= score.axis_sigma_deg;
        point_covered += score.position_error <= score.point_sigma;
      }
      print_row(set.object, seed, exit_code, scored ? &score : nullptr, wall, meets);
    }
    std::printf("%-10s meets %s in %d of %d seeds (%d with an axis, %d of the right type); within 1 reported "
                "sigma: axis %d, position %d of %d\n",
                set.object.c_str(), two_scans ? "the two-scan figures" : "the acceptance figures", met, seeds, results,
                right_type, axis_covered, point_covered, results);
  }
  if (keep)
    std::cout << "sets and outputs kept in " << root << "\n";
  else
    fs::remove_all(root);
  return 0;
}
