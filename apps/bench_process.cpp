// Benchmark of `jointscan process` (speed target: 8 scans of ~30k points in <= 15 s
// wall on 2 cores). The scans are simulated once (builtin cabinet, door 0..80 deg, object
// repositioned between scans) into a temporary folder; each iteration runs the whole pipeline
// with 2 threads and writes its outputs. Extra argument: a scan folder to time instead.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>

#include "jointscan/pipeline/process.hpp"
#include "jointscan/simulation/articulated_object.hpp"
#include "jointscan/simulation/scan_session.hpp"

namespace {

namespace fs = std::filesystem;
std::string g_scan_dir;

std::string simulated_folder() {
  const fs::path dir = fs::temp_directory_path() / ("bench_process_" + std::to_string(::getpid()));
  const jointscan::sim::ArticulatedObject object = jointscan::sim::builtin_object("cabinet");
  jointscan::sim::ScanPlan plan;
  for (int i = 0; i < 8; ++i) plan.joint_values.push_back(i * 80.0 / 7.0 * M_PI / 180.0);
  plan.reposition = true;
  plan.reposition_yaw_deg = 20.0;
  plan.seed = 3;
  jointscan::sim::PinholeCamera camera;  // 480 x 360: ~30k points on the object (640 x 480: ~52k)
  camera.width = 480;
  camera.height = 360;
  const auto setup = jointscan::sim::default_sensor_setup(object, plan, camera);
  const auto session = jointscan::sim::simulate_session(object, setup, plan, true, true);
  jointscan::sim::SessionOutput out;
  out.dir = dir.string();
  jointscan::sim::write_session(session, object, setup, plan, out);
  std::size_t points = 0;
  for (const auto& s : session.scans) points += s.cloud.size();
  std::cerr << "bench_process: " << session.scans.size() << " scans, " << points / session.scans.size()
            << " points each on average, in " << dir << "\n";
  return dir.string();
}

void BM_Process(benchmark::State& state) {
  const fs::path out = fs::path(g_scan_dir).string() + "_out";
  jointscan::pipeline::ProcessOptions options;
  options.scan_dir = g_scan_dir;
  options.out_dir = out.string();
  options.threads = 2;
  options.quiet = true;
  for (auto _ : state) {
    const auto outcome = jointscan::pipeline::process_scan_folder(options);
    benchmark::DoNotOptimize(outcome.report.joint.axis);
  }
  fs::remove_all(out);
}
BENCHMARK(BM_Process)->Unit(benchmark::kSecond)->Iterations(2)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const bool simulated = argc < 2;
  g_scan_dir = simulated ? simulated_folder() : argv[1];
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (simulated) fs::remove_all(g_scan_dir);
  return 0;
}
