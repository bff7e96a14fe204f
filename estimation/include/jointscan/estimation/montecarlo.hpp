#pragma once
// The simulation study of the paper's section 4.2 (docs/estimator.md#the-monte-carlo-study):
// random joints, noise-free pose sequences, the paper's noise, estimation, comparison with the
// truth; `trials` times for each condition (rotation range x sample count). Shared by
// `jointscan montecarlo` and the tests.
//
// Protocol choices the paper leaves open (see kMonteCarloProtocolNotes for the user text):
//   - joint angles: `samples` angles drawn independently and uniformly from [phi0, phi0 +
//     range], phi0 uniform in [0, 360) deg (AngleSpread::even, evenly spaced with both ends
//     included, is available; it sits 2-6% below the paper's Table 1 in 16 of 18 cells, while
//     uniform random angles scatter around it within +-5%);
//   - joint: la, lb uniform on the sphere; ca, cb uniform in the cube [-c, c]^3 (c =
//     center_extent, default 10 mm) around each part's origin, i.e. the part frames sit near
//     the joint, so rotation noise reaches the centers only through a short lever arm. The
//     paper's Table 2 scales exactly like translation noise alone, 1/(N (1 - Rbar^2)); a lever
//     arm adds an error that grows the small-range, many-sample cells (c = 50 mm: 45-200 is
//     +16%, c = 100 mm: +36%), while c <= 30 mm stays within 8% everywhere;
//   - errors: axis = angle between the estimated and true lines (deg); center = distance from
//     the estimated center to the true axis line in the same part's frame (mm), because any
//     point of the axis is a valid center.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "jointscan/estimation/joint_models.hpp"
#include "jointscan/estimation/pose_simulation.hpp"
#include "jointscan/estimation/revolute_joint.hpp"
#include "jointscan/core/rotation.hpp"

namespace jointscan {

// Beyond the paper (the defaults keep the paper's study): Gaussian noise
// (se3_residual.hpp) instead of the paper's, centers at a given distance from the part origins
// (uniformly random directions) instead of the cube, a fraction of the poses replaced by random
// poses (joint_simulation.hpp), and other joint types simulated by joint_simulation.hpp.
struct MonteCarloProtocol {
  enum class AngleSpread { even, uniform_random };
  enum class Noise { paper, gaussian };
  std::vector<double> ranges_deg{45, 90, 180};
  std::vector<int> samples{50, 100, 200};
  int trials = 1000;
  std::uint64_t seed = 1;
  PoseNoise noise;                          // the paper's: 10 mm, 5 deg
  AngleSpread spread = AngleSpread::uniform_random;
  double center_extent = 10.0;              // mm
  Noise noise_kind = Noise::paper;
  NoiseLevel gaussian{M_PI / 180.0, 1.0};   // Noise::gaussian: 1 deg per axis, 1 mm per coordinate
  double center_offset = 0;                 // > 0: |ca| = |cb| = center_offset (replaces the cube)
  double outlier_fraction = 0;
  JointType joint = JointType::revolute;    // other types: joint_simulation.hpp
  double travel = 50.0;                     // mm, translation range of the other joint types
};

// Human-readable statement of the protocol choices (for --help and the README).
extern const char* const kMonteCarloProtocolNotes;

// One simulated sequence with its ground truth.
struct SimulatedTrial {
  RevoluteJoint truth;             // other joint types: their joint frame (joint_simulation.hpp)
  std::vector<double> angles_rad;  // true joint angles
  std::vector<RigidPose> poses;    // noisy B_from_A poses
  std::vector<bool> outlier;       // poses replaced by random poses
};

// Trial `trial` of condition (range_deg, samples): deterministic in (protocol.seed,
// range_deg, samples, trial) alone, so results do not depend on threads or on which
// conditions are run.
SimulatedTrial simulate_trial(const MonteCarloProtocol& protocol, double range_deg, int samples,
                              int trial);

// An estimator under study: poses -> joint. A bound instead (`bound` set, `estimate` unused)
// gives per trial the lower bounds of the RMS errors {axis_A, axis_B, center_A, center_B};
// its rows are the RMS over the trials with sd 0.
struct MonteCarloMethod {
  std::string name;
  std::function<RevoluteJoint(const std::vector<RigidPose>&)> estimate;
  std::function<std::vector<double>(const SimulatedTrial&)> bound;
};

// The built-in methods: "paper" (closed-form axis of (9) + centers by (11)) and "method_a"
// (method A's axis + centers by (11)).
std::vector<MonteCarloMethod> builtin_montecarlo_methods();

// The methods beyond the paper: "ml" (the SE(3) maximum-likelihood revolute fit of
// joint_models.hpp, noise estimated, robust) and, with Gaussian noise, "crlb": the numeric
// Fisher-information bound of the full SE(3) model (crlb.hpp) for each trial's truth and angles
// (with the paper's noise, crlb_rows below gives the rotation-only bound instead).
std::vector<MonteCarloMethod> ml_montecarlo_methods(const MonteCarloProtocol& protocol);

// Joint-type selection (model_selection.hpp) on the simulated trials of every condition:
// counts[type] of each selected type, one row per condition.
struct ClassificationRow {
  JointType simulated = JointType::revolute;
  double range_deg = 0;
  int samples = 0;
  std::array<int, kAllJointTypes.size()> counts{};
  int trials = 0;
};
std::vector<ClassificationRow> run_classification(const MonteCarloProtocol& protocol, int threads = 0);

// One output row: mean and sample standard deviation of one error over the trials.
struct MonteCarloRow {
  std::string method;
  double range_deg = 0;
  int samples = 0;
  std::string param;  // axis_A, axis_B (deg), center_A, center_B (mm)
  double mean = 0;
  double sd = 0;
};

// Errors of `estimate` against `truth`: {axis_A, axis_B, center_A, center_B}.
std::vector<double> joint_errors(const RevoluteJoint& estimate, const RevoluteJoint& truth);

// Runs every method on the same simulated trials of every condition. `threads` <= 0: all
// hardware threads. Rows ordered by method, then range, then samples, then param.
std::vector<MonteCarloRow> run_montecarlo(const MonteCarloProtocol& protocol,
                                          const std::vector<MonteCarloMethod>& methods,
                                          int threads = 0);

// Method "crlb": the bound of docs/estimator.md#error-bound as an RMS axis error (deg), sd 0, for axis_A and
// axis_B: sqrt(2 sigma^2 / (N (1 - Rbar^2))), sigma^2 = E[dtheta^2] / 3 = max_rotation^2 / 9
// (per-axis variance of the paper's rotation noise), Rbar = sin(T/2) / (T/2).
std::vector<MonteCarloRow> crlb_rows(const MonteCarloProtocol& protocol);

}  // namespace jointscan
