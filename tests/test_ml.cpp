// SE(3) maximum-likelihood revolute fit (joint_models.hpp), its uncertainty and the Cramer-Rao
// bound (crlb.hpp), against simulator ground truth (joint_simulation.hpp).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

#include "jointscan/estimation/crlb.hpp"
#include "jointscan/estimation/joint_models.hpp"
#include "jointscan/estimation/joint_simulation.hpp"
#include "jointscan/estimation/paper_estimator.hpp"
#include "jointscan/estimation/se3_residual.hpp"
#include "test_helpers.hpp"

namespace jointscan {
namespace {

JointSimulation door(int samples, double range_deg, double outliers = 0) {
  JointSimulation s;
  s.type = JointType::revolute;
  s.samples = samples;
  s.range_deg = range_deg;
  s.center_offset = 200;  // part frames far from the joint: the lever arm case
  s.outlier_fraction = outliers;
  return s;
}

TEST(Se3Residual, RightJacobiansInvertEachOtherAndMatchTheExpMap) {
  const Eigen::Vector3d v(0.3, -0.5, 0.8), dv(1e-7, -2e-7, 3e-7);
  EXPECT_LT((so3_right_jacobian(v) * so3_right_jacobian_inverse(v) - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  // exp(v + dv) = exp(v) exp(Jr(v) dv) to first order.
  const Eigen::Matrix3d lhs = so3_exp(v + dv), rhs = so3_exp(v) * so3_exp(so3_right_jacobian(v) * dv);
  EXPECT_LT((lhs - rhs).norm(), 1e-12);
}

TEST(MlRefinement, NoiseFreePosesGiveTheExactJoint) {
  std::mt19937_64 rng(3);
  JointSimulation s = door(30, 60);
  s.gaussian = NoiseLevel{1e-12, 1e-12};
  const SimulatedJoint sim = simulate_joint(s, rng);
  const JointFit f = fit_joint(JointType::revolute, sim.poses);
  EXPECT_LT(line_angle_deg(f.axis_a, sim.frame.axis_a), 1e-5);
  EXPECT_LT(line_angle_deg(f.axis_b, sim.frame.axis_b), 1e-5);
  EXPECT_LT(distance_to_line(f.center_a, sim.frame.center_a, sim.frame.axis_a), 1e-5);
  EXPECT_LT(distance_to_line(f.center_b, sim.frame.center_b, sim.frame.axis_b), 1e-5);
  EXPECT_EQ(f.num_outliers, 0);
}

// Over a few trials: ML error near the bound, better than the paper's closed form, noise
// estimated without bias, and the 1-sigma close to the spread of the error.
TEST(MlRefinement, ReachesTheBoundAndBeatsThePaperWithLeverArm) {
  const NoiseLevel noise{M_PI / 180, 1.0};
  double ml2 = 0, paper2 = 0, bound2 = 0, sigma2 = 0, rot = 0, trans = 0, ml_c2 = 0, paper_c2 = 0;
  const int trials = 40;
  for (int k = 0; k < trials; ++k) {
    std::mt19937_64 rng(100 + k);
    const SimulatedJoint sim = simulate_joint(door(60, 20), rng);
    const JointFit f = fit_joint(JointType::revolute, sim.poses);
    const RevoluteEstimate p = estimate_revolute(sim.poses);
    const RevoluteBound b = revolute_crlb_se3(sim.frame, sim.angles_rad, noise);
    ml2 += std::pow(line_angle_deg(f.axis_a, sim.frame.axis_a), 2);
    paper2 += std::pow(line_angle_deg(p.joint.axis_a, sim.frame.axis_a), 2);
    ml_c2 += std::pow(distance_to_line(f.center_a, sim.frame.center_a, sim.frame.axis_a), 2);
    paper_c2 += std::pow(distance_to_line(p.joint.center_a, sim.frame.center_a, sim.frame.axis_a), 2);
    bound2 += b.axis_a_deg * b.axis_a_deg;
    sigma2 += f.uncertainty.axis_a_deg * f.uncertainty.axis_a_deg;
    rot += f.noise.rotation_rad / trials;
    trans += f.noise.translation / trials;
  }
  EXPECT_NEAR(rot, noise.rotation_rad, 0.05 * noise.rotation_rad);
  EXPECT_NEAR(trans, noise.translation, 0.05 * noise.translation);
  // 40 trials: the RMS is known to about +-11%.
  EXPECT_LT(std::sqrt(ml2 / bound2), 1.3);
  EXPECT_GT(std::sqrt(ml2 / bound2), 0.75);
  EXPECT_LT(ml2, paper2);
  EXPECT_LT(ml_c2, 0.6 * paper_c2);  // the lever arm: centers gain most
  EXPECT_NEAR(std::sqrt(sigma2 / bound2), 1.0, 0.15);
}

// Rotation noise fixed to A with principal sd 2, 2 and 0.1 degrees (a marker's tilts and its
// turn about its normal) about a random basis of A, and 1 mm: the fit estimates that direction
// dependence (se3_residual.hpp) and, weighting by it, finds the axis better than with the
// isotropic noise model; isotropic noise keeps the isotropic model (the test of isotropy).
TEST(MlRefinement, EstimatesADirectionDependentRotationNoiseAndGainsByIt) {
  const int trials = 20;
  const Eigen::Vector3d sd_deg(2.0, 2.0, 0.1);
  double shaped2 = 0, isotropic2 = 0, least_sd = 0, largest_sd = 0, direction_error = 0;
  int isotropic_kept = 0;
  for (int k = 0; k < trials; ++k) {
    std::mt19937_64 rng(300 + k);
    JointSimulation s = door(80, 45);
    s.gaussian = NoiseLevel{1e-12, 1.0};
    SimulatedJoint sim = simulate_joint(s, rng);
    const Eigen::Matrix3d basis = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    std::normal_distribution<double> normal;
    for (RigidPose& p : sim.poses) {
      const Eigen::Vector3d n(normal(rng), normal(rng), normal(rng));
      p.R = p.R * so3_exp(basis * (sd_deg * M_PI / 180).cwiseProduct(n));
    }
    const JointFit shaped = fit_joint(JointType::revolute, sim.poses);
    JointFitOptions isotropic_options;
    isotropic_options.estimate_rotation_shape = false;
    const JointFit isotropic = fit_joint(JointType::revolute, sim.poses, isotropic_options);
    shaped2 += std::pow(line_angle_deg(shaped.axis_b, sim.frame.axis_b), 2);
    isotropic2 += std::pow(line_angle_deg(isotropic.axis_b, sim.frame.axis_b), 2);
    // Principal sd of the estimated rotation noise, sigma_r sqrt(eig(S)), S = (W^T W)^-1.
    const Eigen::Matrix3d& W = shaped.noise.rotation_whitening_a;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig((W.transpose() * W).inverse());
    const Eigen::Vector3d sd = eig.eigenvalues().cwiseSqrt() * shaped.noise.rotation_rad * 180 / M_PI;
    least_sd += sd[0] / trials;
    largest_sd += sd[2] / trials;
    direction_error += line_angle_deg(eig.eigenvectors().col(0), basis.col(2)) / trials;
    const SimulatedJoint plain = simulate_joint(door(80, 45), rng);
    isotropic_kept += fit_joint(JointType::revolute, plain.poses).noise.rotation_whitening_a == Eigen::Matrix3d::Identity();
  }
  EXPECT_NEAR(least_sd, sd_deg[2], 0.2 * sd_deg[2]);
  EXPECT_NEAR(largest_sd, sd_deg[0], 0.2 * sd_deg[0]);
  EXPECT_LT(direction_error, 5.0);
  EXPECT_LT(shaped2, 0.8 * isotropic2);
  EXPECT_GE(isotropic_kept, trials - 2);
  std::printf("axis RMS %.3f deg (isotropic model %.3f); sd %.3f / %.3f deg; direction %.2f deg; isotropic kept %d/%d\n",
              std::sqrt(shaped2 / trials), std::sqrt(isotropic2 / trials), least_sd, largest_sd, direction_error,
              isotropic_kept, trials);
}

TEST(MlRefinement, FlagsRandomOutlierPosesAndStaysAccurate) {
  std::mt19937_64 rng(7);
  const SimulatedJoint sim = simulate_joint(door(80, 45, 0.2), rng);
  const JointFit f = fit_joint(JointType::revolute, sim.poses);
  int true_flagged = 0, false_flagged = 0, outliers = 0;
  for (std::size_t i = 0; i < sim.poses.size(); ++i) {
    outliers += sim.outlier[i];
    true_flagged += sim.outlier[i] && f.outlier[i];
    false_flagged += !sim.outlier[i] && f.outlier[i];
  }
  ASSERT_GT(outliers, 5);
  EXPECT_EQ(true_flagged, outliers);
  EXPECT_LE(false_flagged, 1);
  EXPECT_LT(line_angle_deg(f.axis_a, sim.frame.axis_a), 3.0);
}

// The Levenberg-Marquardt of the iterative models (Schur elimination of the per-pose joint
// variables) converges: started from the data (joint_fit_start) and from the true joint, every
// type reaches the same optimum of its own motion.
TEST(MlRefinement, ConvergesToTheSameOptimumFromTheDataAndFromTheTruth) {
  for (JointType type : {JointType::revolute, JointType::helical, JointType::cylindrical, JointType::planar}) {
    std::mt19937_64 rng(11 + static_cast<int>(type));
    JointSimulation s = door(60, 60);
    s.type = type;
    const SimulatedJoint sim = simulate_joint(s, rng);
    JointFitOptions options;
    options.noise = s.gaussian;
    options.estimate_noise = false;
    options.robust = false;
    options.covariance = false;
    options.chi2_tolerance = 1e-8;
    const JointFit from_data = fit_joint(type, sim.poses, options);
    JointFit truth;
    truth.type = type;
    truth.axis_a = sim.frame.axis_a, truth.axis_b = sim.frame.axis_b;
    truth.center_a = sim.frame.center_a, truth.center_b = sim.frame.center_b;
    truth.outlier.assign(sim.poses.size(), false);
    const JointFit from_truth = refit_joint(truth, sim.poses, options);
    EXPECT_NEAR(from_data.chi2, from_truth.chi2, 1e-4) << joint_type_name(type);
    EXPECT_LT(line_angle_deg(from_data.axis_a, from_truth.axis_a), 1e-4) << joint_type_name(type);
    EXPECT_LT(line_angle_deg(from_data.axis_b, from_truth.axis_b), 1e-4) << joint_type_name(type);
    // An optimum at all: chi^2 near its expectation 6N - k (planar's profiled in-plane
    // translation is among the k and leaves a zero residual).
    const int n = static_cast<int>(sim.poses.size());
    const double dof = 6 * n - joint_parameter_count(type, n);
    EXPECT_NEAR(from_data.chi2, dof, 5 * std::sqrt(2 * dof)) << joint_type_name(type);
  }
}

TEST(Crlb, RotationOnlyBoundMatchesMethodMdForAnEvenSpread) {
  std::vector<double> angles;
  const int n = 2001;
  const double range = M_PI / 2;
  for (int k = 0; k < n; ++k) angles.push_back(range * k / (n - 1));
  const double sigma = 0.01, rbar = std::sin(range / 2) / (range / 2);
  const double expected = std::sqrt(2 * sigma * sigma / (n * (1 - rbar * rbar))) * 180 / M_PI;
  EXPECT_NEAR(revolute_axis_crlb_rotation_only_deg(angles, sigma), expected, 1e-3 * expected);
}

TEST(Crlb, SE3BoundWithoutLeverArmApproachesTheRotationOnlyBoundForPreciseTranslations) {
  // Centers at the part origins and nearly exact translations: the translations carry no
  // information about the axis direction, so the full bound is the rotation-only one.
  std::vector<double> angles;
  for (int k = 0; k < 50; ++k) angles.push_back(0.02 * k);
  RevoluteJoint j{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  const RevoluteBound b = revolute_crlb_se3(j, angles, NoiseLevel{0.01, 1e-3});
  const double rot_only = revolute_axis_crlb_rotation_only_deg(angles, 0.01);
  EXPECT_NEAR(b.axis_a_deg, rot_only, 0.05 * rot_only);
}

}  // namespace
}  // namespace jointscan

namespace jointscan {
namespace {

TEST(CliMontecarloBeyondThePaper, GaussianRowsWithBoundAndConfusionMatrix) {
  const auto r = test::run_jointscan(
      "montecarlo --noise gaussian --center-offset 200 --ranges 45 --samples 20 --trials 6 "
      "--methods paper,ml,crlb --outliers 0.1 --csv --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int rows = 0, crlb = 0;
  for (std::size_t pos = 0; (pos = r.out.find('\n', pos)) != std::string::npos; ++pos) ++rows;
  for (std::size_t pos = 0; (pos = r.out.find("crlb,", pos)) != std::string::npos; ++pos) ++crlb;
  EXPECT_EQ(rows, 1 + 3 * 4);  // header + 3 methods x 4 params
  EXPECT_EQ(crlb, 4);          // gaussian: axis and center bounds
  const auto c = test::run_jointscan("montecarlo --classify --joint all --ranges 40 --samples 30 --trials 2 --csv");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_NE(c.out.find("planar,40,30"), std::string::npos) << c.out;
  EXPECT_EQ(test::run_jointscan("montecarlo --joint hinge").exit_code, 2);
  EXPECT_EQ(test::run_jointscan("montecarlo --noise laplace").exit_code, 2);
}

}  // namespace
}  // namespace jointscan
