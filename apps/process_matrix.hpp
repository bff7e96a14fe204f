#pragma once
// `bench_process_accuracy --matrix`: `jointscan process` over objects x sensors x scenes x seeds,
// each set simulated, processed (killed after a timeout) and scored against its ground truth
// (simulation/process_score.hpp) with its sensor's acceptance figures; one row per cell
// (docs/testing.md#evaluation-matrix).
//
// usage: bench_process_accuracy --matrix [--seeds N] [--timeout S] [--filter SUBSTRING]
//                                        [--threads N] [--keep]

namespace jointscan::bench {

// argv[0] is "--matrix"; returns the exit code (2 on bad usage).
int process_matrix_main(int argc, char** argv);

}  // namespace jointscan::bench
