// The paper's estimator (paper_estimator.hpp) against simulator ground truth and analytic
// cases; the simulation study's building blocks (montecarlo.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>

#include "jointscan/estimation/montecarlo.hpp"
#include "jointscan/estimation/paper_estimator.hpp"
#include "jointscan/estimation/pose_simulation.hpp"

using namespace jointscan;

namespace {

constexpr double kDeg = M_PI / 180.0;

// Evenly spread angles over [start, start + range] (radians).
std::vector<double> angles_over(double start, double range, int n) {
  std::vector<double> a;
  for (int k = 0; k < n; ++k) a.push_back(start + range * k / std::max(1, n - 1));
  return a;
}

// A joint whose centers are `scale` away from the part origins.
RevoluteJoint joint_at_scale(std::uint64_t seed, double scale) {
  std::mt19937_64 rng(seed);
  return random_revolute_joint(rng, scale);
}

std::vector<RigidPose> noisy(std::vector<RigidPose> poses, std::uint64_t seed, PoseNoise noise = {}) {
  std::mt19937_64 rng(seed);
  for (auto& p : poses) p = add_pose_noise(p, noise, rng);
  return poses;
}

// Same line direction, sign ignored, as a vector distance.
double axis_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::min((a - b).norm(), (a + b).norm());
}

bool has_nan(const RevoluteEstimate& e) {
  bool nan = e.joint.axis_a.hasNaN() || e.joint.axis_b.hasNaN() || e.joint.center_a.hasNaN() ||
             e.joint.center_b.hasNaN() || e.center_null_direction.hasNaN() ||
             std::isnan(e.rms_rotation_deg) || std::isnan(e.rms_translation) ||
             std::isnan(e.diagnostics.angle_range_deg) || e.diagnostics.singular_values.hasNaN() ||
             std::isnan(e.diagnostics.singular_value_gap) || std::isnan(e.uncertainty.axis_deg) ||
             std::isnan(e.uncertainty.center_a) || std::isnan(e.uncertainty.center_b) ||
             std::isnan(e.uncertainty.rotation_noise_deg) ||
             std::isnan(e.uncertainty.translation_noise);
  for (const auto& f : e.poses)
    nan = nan || std::isnan(f.angle_deg) || std::isnan(f.rotation_residual_deg) ||
          std::isnan(f.translation_residual);
  return nan;
}

}  // namespace

TEST(PaperEstimator, NoiseFreeSequencesGiveTheJointExactly) {
  for (double scale : {1e-3, 1.0, 1e3}) {
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      const RevoluteJoint truth = joint_at_scale(seed, scale);
      const auto angles = angles_over(0.3 * seed, (20.0 + 30.0 * seed) * kDeg, 7 + seed);
      const auto poses = revolute_poses(truth, angles);
      const RevoluteEstimate e = estimate_revolute(poses);
      ASSERT_TRUE(e.diagnostics.axis_determined);
      EXPECT_LT(axis_distance(e.joint.axis_a, truth.axis_a), 1e-9) << scale << " " << seed;
      EXPECT_LT(axis_distance(e.joint.axis_b, truth.axis_b), 1e-9) << scale << " " << seed;
      // The same point of the line in both frames (2), on the true axis.
      EXPECT_LT(distance_to_line(e.joint.center_a, truth.center_a, truth.axis_a), 1e-9 * scale);
      EXPECT_LT(distance_to_line(e.joint.center_b, truth.center_b, truth.axis_b), 1e-9 * scale);
      EXPECT_LT((poses[0].R * e.joint.center_a + poses[0].t - e.joint.center_b).norm(), 1e-9 * scale);
      // The freedom along the axis: cb is the point of the axis nearest mean_i t_i.
      Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();
      for (const auto& p : poses) mean_t += p.t / poses.size();
      EXPECT_NEAR((mean_t - e.joint.center_b).dot(truth.axis_b), 0.0, 1e-9 * scale);
      // Joint angles relative to pose 0 and residuals.
      const double sign = e.joint.axis_b.dot(truth.axis_b) > 0 ? 1.0 : -1.0;
      for (std::size_t i = 0; i < poses.size(); ++i) {
        EXPECT_NEAR(e.poses[i].angle_deg, sign * (angles[i] - angles[0]) / kDeg, 1e-7);
        EXPECT_LT(e.poses[i].rotation_residual_deg, 1e-7);
        EXPECT_LT(e.poses[i].translation_residual, 1e-9 * scale);
      }
      // Sign convention: the motion from pose 0 is positive.
      EXPECT_GT(e.poses.back().angle_deg, 0.0);
      // The null direction of (11) slides both centers along the axis.
      EXPECT_LT(axis_distance(e.center_null_direction.head<3>() * std::sqrt(2.0), truth.axis_a), 1e-9);
      EXPECT_LT(axis_distance(e.center_null_direction.tail<3>() * std::sqrt(2.0), truth.axis_b), 1e-9);
    }
  }
}

namespace {

// The poses seen with new part frames: p_A = G_A p_A' + g_A, p_B' = G_B p_B + g_B.
struct FrameChange {
  Eigen::Matrix3d G_A = Eigen::Matrix3d::Identity(), G_B = Eigen::Matrix3d::Identity();
  Eigen::Vector3d g_A = Eigen::Vector3d::Zero(), g_B = Eigen::Vector3d::Zero();
  std::vector<RigidPose> apply(const std::vector<RigidPose>& poses) const {
    std::vector<RigidPose> moved;
    for (const auto& p : poses) moved.push_back({G_B * p.R * G_A, G_B * (p.R * g_A + p.t) + g_B});
    return moved;
  }
};

std::vector<FrameChange> frame_changes() {
  const Eigen::Matrix3d G_A = rotation_about(Eigen::Vector3d(1, -2, 0.5).normalized(), 2.1);
  const Eigen::Matrix3d G_B = rotation_about(Eigen::Vector3d(-0.3, 1, 2).normalized(), -1.3);
  const Eigen::Vector3d g_A(300, -50, 20), g_B(-40, 700, 15);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d o = Eigen::Vector3d::Zero();
  return {{G_A, I, o, o}, {I, G_B, o, g_B}, {G_A, G_B, o, g_B}, {I, I, g_A, o}, {G_A, G_B, g_A, g_B}};
}

// e (original frames) and m (moved frames) describe the same joint; `centers` also compares
// the centers point for point (the reference point moved with B's frame).
void expect_same_joint(const RevoluteEstimate& e, const RevoluteEstimate& m, const FrameChange& c,
                       bool centers, const std::string& what) {
  EXPECT_LT((m.joint.axis_a - c.G_A.transpose() * e.joint.axis_a).norm(), 1e-9) << what;
  EXPECT_LT((m.joint.axis_b - c.G_B * e.joint.axis_b).norm(), 1e-9) << what;
  for (std::size_t i = 0; i < e.poses.size(); ++i) {
    EXPECT_NEAR(m.poses[i].angle_deg, e.poses[i].angle_deg, 1e-8) << what;
    EXPECT_NEAR(m.poses[i].rotation_residual_deg, e.poses[i].rotation_residual_deg, 1e-8) << what;
  }
  EXPECT_NEAR(m.uncertainty.axis_deg, e.uncertainty.axis_deg, 1e-9) << what;
  if (!centers) return;
  EXPECT_LT((m.joint.center_a - c.G_A.transpose() * (e.joint.center_a - c.g_A)).norm(), 1e-7) << what;
  EXPECT_LT((m.joint.center_b - (c.G_B * e.joint.center_b + c.g_B)).norm(), 1e-7) << what;
  for (std::size_t i = 0; i < e.poses.size(); ++i)
    EXPECT_NEAR(m.poses[i].translation_residual, e.poses[i].translation_residual, 1e-8) << what;
  EXPECT_NEAR(m.uncertainty.center_b, e.uncertainty.center_b, 1e-8) << what;
}

}  // namespace

TEST(PaperEstimator, NoiseFreeResultIsInvariantUnderAnyChangeOfEitherPartsFrame) {
  const RevoluteJoint truth = joint_at_scale(11, 100.0);
  const auto poses = revolute_poses(truth, angles_over(0.2, 70 * kDeg, 40));
  const Eigen::Vector3d reference_b(10, 20, 30);
  for (const auto& c : frame_changes()) {
    PaperEstimatorOptions options, moved_options;
    options.reference_point_b = reference_b;
    moved_options.reference_point_b = c.G_B * reference_b + c.g_B;
    const RevoluteEstimate e = estimate_revolute(poses, options);
    const RevoluteEstimate m = estimate_revolute(c.apply(poses), moved_options);
    expect_same_joint(e, m, c, true, "noise-free");
  }
}

TEST(PaperEstimator, NoisyResultIsInvariantExceptForCentersWhenAsOriginMoves) {
  // The paper corrects R_i about A's origin (t_i is left as it is), so with noise the centers
  // change when A's origin moves (rotation noise reaches them through the lever arm); every
  // other change of frame, and everything about the axis, leaves the result as it was.
  const RevoluteJoint truth = joint_at_scale(12, 100.0);
  const auto poses = noisy(revolute_poses(truth, angles_over(0.2, 70 * kDeg, 40)), 12);
  const Eigen::Vector3d reference_b(10, 20, 30);
  for (const auto& c : frame_changes()) {
    PaperEstimatorOptions options, moved_options;
    options.reference_point_b = reference_b;
    moved_options.reference_point_b = c.G_B * reference_b + c.g_B;
    const RevoluteEstimate e = estimate_revolute(poses, options);
    const RevoluteEstimate m = estimate_revolute(c.apply(poses), moved_options);
    expect_same_joint(e, m, c, c.g_A.isZero(), "noisy");
    // With the default reference (the mean origin of A, which moves with A's frame) the axis
    // line is still the same one.
    if (c.g_A.isZero()) {
      const RevoluteEstimate d = estimate_revolute(c.apply(poses));
      EXPECT_LT(distance_to_line(d.joint.center_b, m.joint.center_b, m.joint.axis_b), 1e-7);
      EXPECT_LT(distance_to_line(d.joint.center_a, m.joint.center_a, m.joint.axis_a), 1e-7);
    }
  }
}

TEST(PaperEstimator, RotationNoiseReachesTheCentersThroughTheLeverArm) {
  // Far part frames leak rotation noise into the centers (docs/estimator.md#the-monte-carlo-study).
  // Same trials, A's origin moved 500 mm away: the center error grows, the axis error does not change.
  MonteCarloProtocol protocol;
  FrameChange far;
  far.g_A = Eigen::Vector3d(300, -400, 0);
  double near_err = 0, far_err = 0, near_axis = 0, far_axis = 0;
  for (int t = 0; t < 60; ++t) {
    const SimulatedTrial trial = simulate_trial(protocol, 90, 50, t);
    RevoluteJoint far_truth = trial.truth;
    far_truth.center_a -= far.g_A;
    const auto near_e = joint_errors(estimate_revolute(trial.poses).joint, trial.truth);
    const auto far_e = joint_errors(estimate_revolute(far.apply(trial.poses)).joint, far_truth);
    near_err += near_e[3];
    far_err += far_e[3];
    near_axis += near_e[1];
    far_axis += far_e[1];
  }
  EXPECT_GT(far_err, 2.0 * near_err);  // measured: about 2.5x
  EXPECT_NEAR(far_axis, near_axis, 1e-6 * near_axis);
}

TEST(PaperEstimator, ClosedFormEqualsThePapersIterativeProcedureOnNoisyData) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const RevoluteJoint truth = joint_at_scale(100 + seed, 10.0);
    const double range = (30.0 + 25.0 * seed) * kDeg;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, range);
    std::vector<double> angles(30);
    for (auto& a : angles) a = u(rng);
    const auto poses = noisy(revolute_poses(truth, angles), 200 + seed);
    const AxisPair closed = axis_closed_form(poses);
    const AxisPair iterative = axis_paper_iterative(poses);
    const AxisPair init = axis_method_a(poses);
    // Both reach the same minimum of (9) ...
    EXPECT_NEAR(axis_cost(poses, iterative), axis_cost(poses, closed), 1e-10 * poses.size());
    EXPECT_LT(line_angle_deg(iterative.axis_a, closed.axis_a), 1e-5) << seed;
    EXPECT_LT(line_angle_deg(iterative.axis_b, closed.axis_b), 1e-5) << seed;
    // ... which is lower than the initial value's and than any nearby pair of unit vectors.
    EXPECT_LT(axis_cost(poses, closed), axis_cost(poses, init));
    std::mt19937_64 prng(seed);
    for (int k = 0; k < 50; ++k) {
      AxisPair p = closed;
      p.axis_a = (p.axis_a + 1e-3 * random_unit_vector(prng)).normalized();
      p.axis_b = (p.axis_b + 1e-3 * random_unit_vector(prng)).normalized();
      EXPECT_GE(axis_cost(poses, p), axis_cost(poses, closed));
    }
  }
}

TEST(PaperEstimator, IterativeOptionGivesTheSameJoint) {
  const RevoluteJoint truth = joint_at_scale(9, 10.0);
  const auto poses = noisy(revolute_poses(truth, angles_over(1.0, 90 * kDeg, 25)), 10);
  PaperEstimatorOptions options;
  options.axis_method = PaperEstimatorOptions::AxisMethod::paper_iterative;
  const RevoluteEstimate a = estimate_revolute(poses);
  const RevoluteEstimate b = estimate_revolute(poses, options);
  EXPECT_LT((a.joint.axis_a - b.joint.axis_a).norm(), 1e-7);
  EXPECT_LT((a.joint.center_b - b.joint.center_b).norm(), 1e-5);
}

TEST(MethodA, UsesThePairClosestTo90DegreesAndIsExactWithoutNoise) {
  const RevoluteJoint truth = joint_at_scale(21, 10.0);
  const std::vector<double> angles{0.0, 10 * kDeg, 50 * kDeg, 97 * kDeg, 140 * kDeg};
  const auto poses = revolute_poses(truth, angles);
  const auto [i, j] = pair_closest_to_90deg(poses);
  EXPECT_EQ(i, 2);  // 50 -> 140: exactly 90 degrees apart
  EXPECT_EQ(j, 4);
  const AxisPair a = axis_method_a(poses);
  EXPECT_LT(axis_distance(a.axis_a, truth.axis_a), 1e-9);
  EXPECT_LT(axis_distance(a.axis_b, truth.axis_b), 1e-9);
}

TEST(MethodA, IsWorseThanThePapersMethodAndDoesNotImproveWithSamples) {
  MonteCarloProtocol protocol;
  protocol.ranges_deg = {90};
  protocol.samples = {20, 80};
  protocol.trials = 150;
  const auto rows = run_montecarlo(protocol, builtin_montecarlo_methods(), 2);
  auto mean = [&](const std::string& method, int n) {
    for (const auto& r : rows)
      if (r.method == method && r.samples == n && r.param == "axis_A") return r.mean;
    return -1.0;
  };
  EXPECT_GT(mean("method_a", 20), 1.5 * mean("paper", 20));
  EXPECT_GT(mean("method_a", 80), 3.0 * mean("paper", 80));
  // The paper's method improves like 1/sqrt(N); method A does not.
  EXPECT_NEAR(mean("paper", 20) / mean("paper", 80), 2.0, 0.3);
  EXPECT_NEAR(mean("method_a", 20) / mean("method_a", 80), 1.0, 0.25);
}

TEST(PaperEstimator, DegenerateMotionGivesADiagnosticNeverNaN) {
  const RevoluteJoint truth = joint_at_scale(31, 10.0);
  struct Case {
    std::string name;
    std::vector<RigidPose> poses;
    bool determined;
  };
  std::vector<RigidPose> same(10, revolute_poses(truth, {0.4})[0]);
  std::vector<RigidPose> translated = same;  // pure translation: a drawer
  for (std::size_t i = 0; i < translated.size(); ++i) translated[i].t.x() += 5.0 * i;
  std::vector<Case> cases{
      {"none", {}, false},
      {"one pose", revolute_poses(truth, {0.3}), false},
      {"all alike", same, false},
      {"pure translation", translated, false},
      {"two poses", revolute_poses(truth, {0.0, 0.5}), true},
      {"range 2 deg", revolute_poses(truth, angles_over(0, 2 * kDeg, 20)), true},
      {"noise only", noisy(same, 5), true},
  };
  for (const auto& c : cases) {
    const RevoluteEstimate e = estimate_revolute(c.poses);
    EXPECT_FALSE(has_nan(e)) << c.name;
    EXPECT_EQ(e.diagnostics.axis_determined, c.determined) << c.name;
    EXPECT_FALSE(e.diagnostics.warnings.empty()) << c.name;
    EXPECT_EQ(e.diagnostics.num_poses, static_cast<int>(c.poses.size()));
    EXPECT_EQ(e.poses.size(), c.poses.size());
    EXPECT_NEAR(e.joint.axis_a.norm(), 1.0, 1e-12) << c.name;
    EXPECT_NEAR(e.joint.axis_b.norm(), 1.0, 1e-12) << c.name;
  }
  // A well-determined sequence warns about nothing.
  const RevoluteEstimate good = estimate_revolute(noisy(revolute_poses(truth, angles_over(0, 60 * kDeg, 30)), 3));
  EXPECT_TRUE(good.diagnostics.axis_determined);
  EXPECT_TRUE(good.diagnostics.warnings.empty());
  EXPECT_NEAR(good.diagnostics.angle_range_deg, 60.0, 5.0);
}

TEST(PaperEstimator, SingularValuesOfTheRotationSumMeasureTheSpread) {
  // M = sum R_i has singular values N, N Rbar, N Rbar with Rbar = |mean exp(i phi)|.
  const RevoluteJoint truth = joint_at_scale(41, 10.0);
  const auto angles = angles_over(0.0, 120 * kDeg, 13);
  const RevoluteEstimate e = estimate_revolute(revolute_poses(truth, angles));
  std::complex<double> z = 0;
  for (double a : angles) z += std::polar(1.0, a);
  const double rbar = std::abs(z) / angles.size();
  EXPECT_NEAR(e.diagnostics.singular_values(0), 13.0, 1e-9);
  EXPECT_NEAR(e.diagnostics.singular_values(1), 13.0 * rbar, 1e-9);
  EXPECT_NEAR(e.diagnostics.singular_values(2), 13.0 * rbar, 1e-9);
  EXPECT_NEAR(e.diagnostics.singular_value_gap, 1.0 - rbar, 1e-9);
}

TEST(CircularRange, IgnoresWrapAroundAndTrimsOutliers) {
  EXPECT_NEAR(circular_range_deg({170, -170, 175}), 20.0, 1e-12);
  EXPECT_NEAR(circular_range_deg({0, 90, 180, 270}), 270.0, 1e-12);
  EXPECT_NEAR(circular_range_deg({5}), 0.0, 1e-12);
  std::vector<double> angles = angles_over(0, 30, 200);
  angles.push_back(120.0);  // an outlier pose
  EXPECT_NEAR(circular_range_deg(angles), 120.0, 1e-9);
  EXPECT_NEAR(circular_range_deg(angles, 0.01), 30.0 * 196 / 199, 1e-9);  // 2 dropped each end
}

TEST(PaperEstimator, UncertaintiesMatchTheActualErrorSpread) {
  // The reported 1-sigma figures are RMS errors: compare them with the simulator's truth.
  MonteCarloProtocol protocol;
  const int trials = 200;
  double sum_axis_err2 = 0, sum_axis_sigma = 0, sum_center_err2 = 0, sum_center_sigma = 0;
  double sum_rot_noise = 0, sum_trans_noise = 0;
  for (int t = 0; t < trials; ++t) {
    const SimulatedTrial trial = simulate_trial(protocol, 90, 100, t);
    const RevoluteEstimate e = estimate_revolute(trial.poses);
    const auto err = joint_errors(e.joint, trial.truth);
    sum_axis_err2 += err[1] * err[1];
    sum_center_err2 += err[3] * err[3];
    sum_axis_sigma += e.uncertainty.axis_deg;
    sum_center_sigma += e.uncertainty.center_b;
    sum_rot_noise += e.uncertainty.rotation_noise_deg;
    sum_trans_noise += e.uncertainty.translation_noise;
  }
  // The paper's noise: per-axis sigma^2 = max^2 / 9.
  EXPECT_NEAR(sum_rot_noise / trials, 5.0 / 3.0, 0.1);
  EXPECT_NEAR(sum_trans_noise / trials, 10.0 / 3.0, 0.2);
  EXPECT_NEAR(sum_axis_sigma / trials / std::sqrt(sum_axis_err2 / trials), 1.0, 0.15);
  EXPECT_NEAR(sum_center_sigma / trials / std::sqrt(sum_center_err2 / trials), 1.0, 0.2);
}

TEST(MonteCarlo, TrialsAreDeterministicAndIndependentOfThreads) {
  MonteCarloProtocol protocol;
  protocol.ranges_deg = {45, 180};
  protocol.samples = {10};
  protocol.trials = 40;
  const auto one = run_montecarlo(protocol, builtin_montecarlo_methods(), 1);
  const auto two = run_montecarlo(protocol, builtin_montecarlo_methods(), 2);
  ASSERT_EQ(one.size(), 2u * 2u * 4u);
  for (std::size_t k = 0; k < one.size(); ++k) {
    EXPECT_EQ(one[k].mean, two[k].mean);
    EXPECT_EQ(one[k].sd, two[k].sd);
  }
  // A trial depends on its condition and index only, not on which others are run.
  MonteCarloProtocol only_180 = protocol;
  only_180.ranges_deg = {180};
  const auto single = run_montecarlo(only_180, builtin_montecarlo_methods(), 1);
  EXPECT_EQ(single[0].mean, one[4].mean);
  // Different seeds give different trials.
  MonteCarloProtocol other = protocol;
  other.seed = 2;
  EXPECT_NE(run_montecarlo(other, builtin_montecarlo_methods(), 1)[0].mean, one[0].mean);
}

TEST(MonteCarlo, SimulatedTrialFollowsTheProtocol) {
  MonteCarloProtocol protocol;
  const SimulatedTrial t = simulate_trial(protocol, 45, 50, 3);
  ASSERT_EQ(t.poses.size(), 50u);
  ASSERT_EQ(t.angles_rad.size(), 50u);
  EXPECT_LE(t.truth.center_a.cwiseAbs().maxCoeff(), protocol.center_extent);
  EXPECT_LE(t.truth.center_b.cwiseAbs().maxCoeff(), protocol.center_extent);
  const auto clean = revolute_poses(t.truth, t.angles_rad);
  const double lo = *std::min_element(t.angles_rad.begin(), t.angles_rad.end());
  const double hi = *std::max_element(t.angles_rad.begin(), t.angles_rad.end());
  EXPECT_LE(hi - lo, 45 * kDeg);
  for (std::size_t i = 0; i < clean.size(); ++i) {
    EXPECT_LE((t.poses[i].t - clean[i].t).norm(), 10.0 + 1e-12);
    EXPECT_LE(rotation_angle(t.poses[i].R * clean[i].R.transpose()), 5 * kDeg + 1e-12);
  }
}

TEST(MonteCarlo, BoundScalesWithSamplesAndRange) {
  MonteCarloProtocol protocol;
  const auto rows = crlb_rows(protocol);
  ASSERT_EQ(rows.size(), 18u);
  auto bound = [&](double range, int n) {
    for (const auto& r : rows)
      if (r.range_deg == range && r.samples == n) return r.mean;
    return -1.0;
  };
  EXPECT_NEAR(bound(90, 50) / bound(90, 200), 2.0, 1e-9);
  EXPECT_GT(bound(45, 100), bound(90, 100));
  EXPECT_GT(bound(90, 100), bound(180, 100));
  // Small-noise estimator efficiency: the mean error of a 2-D Gaussian error is
  // sqrt(pi/4) x RMS; the closed form sits within a few percent of the bound.
  protocol.ranges_deg = {90};
  protocol.samples = {100};
  protocol.trials = 300;
  const auto paper = run_montecarlo(protocol, {builtin_montecarlo_methods()[0]}, 2);
  EXPECT_NEAR(paper[0].mean / (std::sqrt(M_PI / 4) * bound(90, 100)), 1.0, 0.08);
}

TEST(MonteCarlo, EvenSpreadSpacesTheAnglesEvenlyOverTheRange) {
  MonteCarloProtocol protocol;
  protocol.spread = MonteCarloProtocol::AngleSpread::even;
  const SimulatedTrial t = simulate_trial(protocol, 90, 10, 0);
  ASSERT_EQ(t.angles_rad.size(), 10u);
  for (std::size_t k = 1; k < t.angles_rad.size(); ++k)
    EXPECT_NEAR(t.angles_rad[k] - t.angles_rad[k - 1], 10 * kDeg, 1e-12);
}
