// Speed of `jointscan estimate`'s core: 320 poses, all 7 joint types fitted by SE(3) maximum
// likelihood and selected by BIC (target: under 50 ms), plus the coverage study of
// the reported 1-sigma axis uncertainty.
// Run: build/apps/bench_estimate                 (timings, Google Benchmark; the figure is
//                                                  BM_SelectJointType's wall time on an idle machine)
//      build/apps/bench_estimate --coverage [N]  (fraction of N trials, default 1000, whose axis
//                                                  error is within the reported 1-sigma; Gaussian
//                                                  noise 1 deg / 1 mm, centers 200 mm, 80 poses, 90 deg)
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "jointscan/estimation/joint_simulation.hpp"
#include "jointscan/estimation/model_selection.hpp"

namespace {

jointscan::SimulatedJoint sequence(jointscan::JointType type, int samples, int seed) {
  std::mt19937_64 rng(seed);
  jointscan::JointSimulation s;
  s.type = type;
  s.samples = samples;
  s.range_deg = 90;
  return jointscan::simulate_joint(s, rng);
}

// The candidates are fitted on all cores, as `jointscan estimate` does (wall-clock time);
// BM_SelectJointTypeOneThread fits them one after the other (its CPU time is the total work,
// less sensitive to other load on the machine).
void select_benchmark(benchmark::State& state, int threads) {
  const auto sim = sequence(static_cast<jointscan::JointType>(state.range(0)), static_cast<int>(state.range(1)), 1);
  jointscan::JointSelectionOptions options;
  options.threads = threads;
  for (auto _ : state) {
    auto selection = jointscan::select_joint_type(sim.poses, options);
    benchmark::DoNotOptimize(selection);
  }
  state.SetLabel(jointscan::joint_type_name(static_cast<jointscan::JointType>(state.range(0))));
}
void BM_SelectJointType(benchmark::State& state) {
  select_benchmark(state, jointscan::JointSelectionOptions{}.threads);
}
void BM_SelectJointTypeOneThread(benchmark::State& state) { select_benchmark(state, 1); }

void BM_RevoluteMl(benchmark::State& state) {
  const auto sim = sequence(jointscan::JointType::revolute, static_cast<int>(state.range(0)), 1);
  for (auto _ : state) {
    auto fit = jointscan::fit_joint(jointscan::JointType::revolute, sim.poses);
    benchmark::DoNotOptimize(fit);
  }
}

int coverage(int trials) {
  int inside_a = 0, inside_b = 0;
  for (int k = 0; k < trials; ++k) {
    std::mt19937_64 rng(1000 + k);
    jointscan::JointSimulation s;
    s.samples = 80;
    s.range_deg = 90;
    s.center_offset = 200;
    const auto sim = jointscan::simulate_joint(s, rng);
    const auto f = jointscan::fit_joint(jointscan::JointType::revolute, sim.poses);
    inside_a += jointscan::line_angle_deg(f.axis_a, sim.frame.axis_a) <= f.uncertainty.axis_a_deg;
    inside_b += jointscan::line_angle_deg(f.axis_b, sim.frame.axis_b) <= f.uncertainty.axis_b_deg;
  }
  std::printf("coverage of the 1-sigma axis uncertainty over %d trials: axis_A %.1f%%, axis_B %.1f%%\n",
              trials, 100.0 * inside_a / trials, 100.0 * inside_b / trials);
  return 0;
}

}  // namespace

// Arguments: simulated joint type (enum order of joint_models.hpp), poses.
BENCHMARK(BM_SelectJointType)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5, 6}, {320}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SelectJointTypeOneThread)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5, 6}, {320}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RevoluteMl)->Arg(80)->Arg(320)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "--coverage") == 0)
    return coverage(argc >= 3 ? std::stoi(argv[2]) : 1000);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
