#include "process_matrix.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "jointscan/simulation/process_score.hpp"

namespace jointscan::bench {

namespace {

namespace fs = std::filesystem;
using sim::ProcessScore;
using sim::ProcessTolerances;

// The sets of simulation/README.md#sets-for-an-evaluation. `{D}` is the shared data folder,
// `{S}` the source tree. Simulated images are 320 x 240 (the README's sets leave the image
// size free) so that a run of the whole matrix fits a working session; the objects still fill
// the view.
struct MatrixObject {
  std::string name;
  std::string options;
  bool needs_shared_data;
  bool real_scans;  // a semi-real bunny set: real laser scans, no sensor, scene or seed of ours
};

const std::string kUrdf = "{D}/cad/sektion/sektion_cabinet_model/urdf/sektion_cabinet_2.urdf";
const std::string kBunny = "--from-scans {D}/stanford-bunny --poses {D}/stanford-bunny/bun.conf "
                           "--scan-files bun000.ply,bun045.ply,bun090.ply,bun180.ply,bun270.ply,bun315.ply ";

const std::vector<MatrixObject> kObjects = {
    {"pliers", "--object builtin:pliers --scans 8", false, false},
    {"laptop", "--object builtin:laptop", false, false},
    {"cabinet", "--object builtin:cabinet", false, false},
    {"dishwasher",
     "--object {S}/tests/data/dishwasher.json --mesh-dir {D} "
     "--angles 0,-11.4286,-22.8571,-34.2857,-45.7143,-57.1429,-68.5714,-80",
     true, false},
    {"sektion_door", "--object " + kUrdf + " --joint door_right_joint --angles 30,38,46,54,62,70,78,86", true, false},
    {"sektion_drawer", "--object " + kUrdf + " --joint drawer_top_joint --angles 0.1,0.13,0.16,0.19,0.22,0.25,0.28,0.3",
     true, false},
    {"bunny_ears",
     kBunny + "--cut plane:0,0.15,0,0,1,0 --hinge -0.045,0.15,-0.02,0,0,1 --angles 0,6,12,18,24,30", true, true},
    {"bunny_head",
     kBunny + "--cut box:-0.2,0.09,-0.2,-0.035,0.3,0.2 --hinge -0.05,0.1,-0.005,0,1,0 --angles 0,8,16,24,32,40", true,
     true},
    {"bunny_slice",
     kBunny + "--cut box:-0.03,0.1,-0.2,0.2,0.3,0.2 --hinge -0.03,0.1,0,0,0,1 --angles 0,3,6,9,12,15", true, true},
};

const std::vector<std::string> kSensors = {"laser", "structured-light", "tof"};

struct Scene {
  std::string name, options;
};
const std::vector<Scene> kScenes = {{"isolated", ""},
                                    {"table", "--reposition --reposition-deg 15 --table"},
                                    {"handheld", "--handheld --floor --walls"}};

struct Options {
  int seeds = 5, timeout_s = 60, threads = 2;
  std::string filter;
  bool keep = false;
};

std::string expand(std::string text, const std::string& key, const std::string& value) {
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + value.size()))
    text.replace(at, key.size(), value);
  return text;
}

// jointscan ARGS with its output in LOG; with a timeout, coreutils' timeout(1) kills it (TERM,
// then KILL 5 s later) and the exit code is 124 or 137.
int run_jointscan(const std::string& args, const fs::path& log, int timeout_s = 0) {
  const std::string limit = timeout_s > 0 ? "timeout -k 5 " + std::to_string(timeout_s) + " " : "";
  const std::string cmd = limit + "\"" + JOINTSCAN_EXE + "\" " + args + " >\"" + log.string() + "\" 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool timed_out(int exit_code) { return exit_code == 124 || exit_code == 137; }

struct Cell {
  std::string object, sensor, scene;
  int runs = 0, meets = 0, misses = 0, no_result = 0, timeouts = 0, wrong = 0;
  double total_s = 0, max_s = 0;
};

void print_cell_header() {
  std::printf("%-15s %-16s %-9s %4s %5s %6s %9s %7s %5s %6s %6s\n", "object", "sensor", "scene", "runs", "meets",
              "misses", "no-result", "timeout", "wrong", "mean_s", "max_s");
}

void print_cell(const Cell& c) {
  std::printf("%-15s %-16s %-9s %4d %5d %6d %9d %7d %5d %6.1f %6.1f\n", c.object.c_str(), c.sensor.c_str(),
              c.scene.c_str(), c.runs, c.meets, c.misses, c.no_result, c.timeouts, c.wrong,
              c.runs ? c.total_s / c.runs : 0.0, c.max_s);
  std::fflush(stdout);
}

// One run's figures on stderr, so that stdout holds the table alone.
void print_run(const std::string& cell, int seed, int exit_code, const ProcessScore* score, double wall,
               const char* verdict) {
  if (score && score->has_axis)
    std::fprintf(stderr,
                 "%s seed %d: exit %d, %s, axis %.3f deg, %s %.3f%%, angle %.3f deg, labels %.2f%%, %d scans left "
                 "out, %.1f s: %s\n",
                 cell.c_str(), seed, exit_code, score->type.c_str(), score->axis_error_deg,
                 score->prismatic ? "displacement" : "position",
                 100 * (score->prismatic ? score->max_displacement_error_fraction : score->position_error_fraction),
                 score->max_angle_error_deg, 100 * score->label_accuracy, score->scans_left_out, wall, verdict);
  else
    std::fprintf(stderr, "%s seed %d: exit %d, %s, %.1f s: %s\n", cell.c_str(), seed, exit_code,
                 score ? score->type.c_str() : "no output", wall, verdict);
}

bool parse(int argc, char** argv, Options* o) {
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--keep") {
      o->keep = true;
    } else if ((arg == "--seeds" || arg == "--timeout" || arg == "--filter" || arg == "--threads") && a + 1 < argc) {
      const std::string value = argv[++a];
      if (arg == "--filter") o->filter = value;
      else if (arg == "--seeds") o->seeds = std::atoi(value.c_str());
      else if (arg == "--timeout") o->timeout_s = std::atoi(value.c_str());
      else o->threads = std::atoi(value.c_str());
    } else {
      return false;
    }
  }
  return o->seeds >= 1 && o->timeout_s >= 1 && o->threads >= 1;
}

}  // namespace

int process_matrix_main(int argc, char** argv) {
  Options opt;
  if (!parse(argc, argv, &opt)) {
    std::cerr << "usage: bench_process_accuracy --matrix [--seeds N] [--timeout S] [--filter SUBSTRING] "
                 "[--threads N] [--keep]\n";
    return 2;
  }
  const fs::path shared = JOINTSCAN_SHARED_DATA_DIR;
  const bool have_shared = fs::is_directory(shared / "cad") && fs::is_directory(shared / "stanford-bunny");
  const fs::path root = fs::temp_directory_path() / ("process_matrix_" + std::to_string(::getpid()));
  fs::create_directories(root);
  std::printf("# process matrix: seeds 1..%d (bunny sets: one run, they have no seed), timeout %d s, %d threads\n",
              opt.seeds, opt.timeout_s, opt.threads);
  print_cell_header();
  std::vector<Cell> cells;
  for (const MatrixObject& object : kObjects) {
    const std::vector<std::string> sensors = object.real_scans ? std::vector<std::string>{"laser (real)"} : kSensors;
    const std::vector<Scene> scenes = object.real_scans ? std::vector<Scene>{{"real", ""}} : kScenes;
    for (const std::string& sensor : sensors)
      for (const Scene& scene : scenes) {
        const std::string name = object.name + "/" + sensor + "/" + scene.name;
        if (name.find(opt.filter) == std::string::npos) continue;
        if (object.needs_shared_data && !have_shared) {
          std::printf("# %s skipped: no shared data at %s\n", name.c_str(), shared.c_str());
          continue;
        }
        Cell cell{object.name, sensor, scene.name};
        const ProcessTolerances tolerances = sensor == "structured-light" || sensor == "tof"
                                                 ? sim::kDepthCameraTolerances
                                                 : ProcessTolerances{};
        std::string simulate = expand(expand(object.options, "{D}", shared.string()), "{S}", JOINTSCAN_SOURCE_DIR);
        if (!object.real_scans)
          simulate += " --sensor " + sensor + " " + scene.options + " --width 320 --height 240";
        for (int seed = 1; seed <= (object.real_scans ? 1 : opt.seeds); ++seed) {
          const std::string stem = object.name + "_" + sensor + "_" + scene.name + "_" + std::to_string(seed);
          const fs::path scans = root / stem, out = root / (stem + "_out");
          // A set that cannot be made is the simulator's failure, not a run: noted, not counted.
          if (run_jointscan("simulate " + simulate + " --seed " + std::to_string(seed) + " -o \"" + scans.string() + "\"",
                            root / (stem + "_simulate.log")) != 0) {
            std::printf("# %s seed %d: jointscan simulate failed (--keep keeps its log)\n", name.c_str(), seed);
            continue;
          }
          const auto t0 = std::chrono::steady_clock::now();
          const int exit_code = run_jointscan("process \"" + scans.string() + "\" -o \"" + out.string() +
                                                  "\" --quiet --threads " + std::to_string(opt.threads),
                                              root / (stem + "_process.log"), opt.timeout_s);
          const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          ++cell.runs;
          cell.total_s += wall;
          cell.max_s = std::max(cell.max_s, wall);
          ProcessScore score;
          bool scored = false;
          const char* verdict = "no result";
          if (timed_out(exit_code)) {
            ++cell.timeouts;
            verdict = "no result (timeout)";
          } else if (exit_code == 0) {
            try {
              score = sim::score_process_output(scans.string(), out.string());
              scored = true;
            } catch (const std::exception& e) {
              std::cerr << "bench_process_accuracy: " << e.what() << "\n";
            }
          }
          if (scored && score.has_axis) {
            const bool meets = sim::meets(score, tolerances);
            const bool wrong = !sim::meets(score, sim::widened(tolerances, 2.0));
            cell.meets += meets;
            cell.misses += !meets;
            cell.wrong += wrong;
            verdict = meets ? "meets" : wrong ? "WRONG (beyond twice the figures)" : "misses";
          } else {
            ++cell.no_result;
          }
          print_run(name, seed, exit_code, scored ? &score : nullptr, wall, verdict);
          if (!opt.keep) fs::remove_all(scans), fs::remove_all(out);
        }
        print_cell(cell);
        cells.push_back(cell);
      }
  }
  Cell total{"total", "", ""};
  int cells_at_90 = 0;
  for (const Cell& c : cells) {
    total.runs += c.runs, total.meets += c.meets, total.misses += c.misses, total.no_result += c.no_result;
    total.timeouts += c.timeouts, total.wrong += c.wrong, total.total_s += c.total_s;
    total.max_s = std::max(total.max_s, c.max_s);
    cells_at_90 += 10 * c.meets >= 9 * c.runs;
  }
  print_cell(total);
  std::printf("# meets in %d of %d runs (%.0f%%), %d wrong; %d of %zu cells meet in at least 90%% of their runs\n",
              total.meets, total.runs, total.runs ? 100.0 * total.meets / total.runs : 0.0, total.wrong, cells_at_90,
              cells.size());
  if (opt.keep)
    std::cout << "# sets, outputs and logs kept in " << root << "\n";
  else
    fs::remove_all(root);
  return 0;
}

}  // namespace jointscan::bench
