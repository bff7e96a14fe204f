// Speed of the paper's simulation study: all 9 conditions x 1000 trials, methods paper and
// method_a (target: under 5 s). Run: build/apps/bench_montecarlo
#include <benchmark/benchmark.h>

#include "jointscan/estimation/montecarlo.hpp"

namespace {

void BM_MonteCarloStudy(benchmark::State& state) {
  jointscan::MonteCarloProtocol protocol;  // 45/90/180 deg x 50/100/200 poses, 1000 trials
  const auto methods = jointscan::builtin_montecarlo_methods();
  for (auto _ : state) {
    auto rows = jointscan::run_montecarlo(protocol, methods, static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(rows);
  }
}

}  // namespace

// Argument: worker threads (0 = all cores).
BENCHMARK(BM_MonteCarloStudy)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK_MAIN();
