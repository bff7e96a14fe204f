// The joint from one relative motion and its covariance (two_pose_joint.hpp): the screw of
// exact motions, the type tests, the analytic 1-sigma of simple covariances, and Monte-Carlo
// coverage of the reported 1-sigma under a correlated covariance.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>
#include <stdexcept>

#include "jointscan/estimation/se3_residual.hpp"
#include "jointscan/estimation/two_pose_joint.hpp"

namespace jointscan {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

// The motion of a screw joint (axis u through c, turn theta, slide d along u).
RigidPose screw_motion(const Eigen::Vector3d& u, const Eigen::Vector3d& c, double theta, double d) {
  const Eigen::Matrix3d R = rotation_about(u, theta);
  return {R, c - R * c + d * u};
}

PoseCovariance diagonal_covariance(double sigma_r, double sigma_t) {
  PoseCovariance C = PoseCovariance::Zero();
  C.diagonal() << Eigen::Vector3d::Constant(sigma_r * sigma_r), Eigen::Vector3d::Constant(sigma_t * sigma_t);
  return C;
}

// A correlated covariance: rotation noise sigma_r, translation noise sigma_t, of unequal size per
// direction and correlated between rotation and translation (as a registration's about a
// centroid away from the origin).
PoseCovariance correlated_covariance(double sigma_r, double sigma_t, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix<double, 6, 6> A;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) A(r, c) = g(rng);
  Eigen::Matrix<double, 6, 6> S = Eigen::Matrix<double, 6, 6>::Zero();
  S.diagonal() << Eigen::Vector3d::Constant(sigma_r), Eigen::Vector3d::Constant(sigma_t);
  const Eigen::Matrix<double, 6, 6> M = S * (A * A.transpose() / 6.0 + Eigen::Matrix<double, 6, 6>::Identity()) * S;
  return 0.5 * (M + M.transpose());
}

// A draw of the header's noise model about the true motion.
RigidPose noisy(const RigidPose& truth, const Eigen::Matrix<double, 6, 6>& L, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix<double, 6, 1> z;
  for (int k = 0; k < 6; ++k) z[k] = g(rng);
  const Eigen::Matrix<double, 6, 1> xi = L * z;
  return {so3_exp(xi.head<3>()) * truth.R, truth.t + xi.tail<3>()};
}

TEST(TwoPoseJoint, ExactRevoluteMotionGivesItsAxisPointAndAngle) {
  const Eigen::Vector3d u = Eigen::Vector3d(0.2, 1.0, 0.3).normalized(), c(0.4, -0.1, 2.0);
  const Eigen::Vector3d reference(0.9, 0.5, 2.3);
  TwoPoseJointOptions options;
  options.reference_point = reference;
  const TwoPoseJoint j = two_pose_joint(screw_motion(u, c, 60.0 / kDegPerRad, 0.0), diagonal_covariance(1e-4, 1e-4),
                                        options);
  EXPECT_EQ(j.type, JointType::revolute);
  EXPECT_LT(line_angle_deg(j.axis, u), 1e-6);
  EXPECT_LT(distance_to_line(j.point, c, u), 1e-9);
  EXPECT_NEAR((j.point - reference).dot(u), 0.0, 1e-9);  // the axis point nearest the reference
  EXPECT_NEAR(j.angle_rad * kDegPerRad, 60.0, 1e-6);
  EXPECT_LT(j.translation_residual, 1e-9);
}

TEST(TwoPoseJoint, SignificantSlideAlongTheAxisIsHelical) {
  const Eigen::Vector3d u = Eigen::Vector3d::UnitZ(), c(1.0, 0.0, 0.0);
  const TwoPoseJoint j = two_pose_joint(screw_motion(u, c, 1.0, 0.5), diagonal_covariance(1e-3, 1e-3));
  EXPECT_EQ(j.type, JointType::helical);
  EXPECT_NEAR(j.pitch, 0.5, 1e-9);
  EXPECT_NEAR(j.displacement, 0.5, 1e-9);
  EXPECT_LT(distance_to_line(j.point, c, u), 1e-9);
  // The same slide within its uncertainty (sigma 1) is no pitch.
  EXPECT_EQ(two_pose_joint(screw_motion(u, c, 1.0, 0.5), diagonal_covariance(1e-3, 1.0)).type, JointType::revolute);
}

TEST(TwoPoseJoint, TranslationWithRotationBelowItsUncertaintyIsPrismatic) {
  const Eigen::Vector3d dir = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  RigidPose slide{rotation_about(Eigen::Vector3d::UnitX(), 2e-4), 0.3 * dir};
  const TwoPoseJoint j = two_pose_joint(slide, diagonal_covariance(1e-3, 1e-3));
  EXPECT_EQ(j.type, JointType::prismatic);
  EXPECT_LT(line_angle_deg(j.axis, dir), 1e-9);
  EXPECT_NEAR(j.displacement, 0.3, 1e-12);
  // A significant but negligible turn (0.1 deg at a part radius of 0.1 moves it 0.2 mm for a
  // 300 mm slide) is no rotation either.
  slide.R = rotation_about(Eigen::Vector3d::UnitX(), 0.1 / kDegPerRad);
  EXPECT_EQ(two_pose_joint(slide, diagonal_covariance(1e-5, 1e-5)).type, JointType::helical);
  TwoPoseJointOptions options;
  options.part_radius = 0.1;
  EXPECT_EQ(two_pose_joint(slide, diagonal_covariance(1e-5, 1e-5), options).type, JointType::prismatic);
}

TEST(TwoPoseJoint, MotionWithinItsUncertaintyIsRigid) {
  const RigidPose still{rotation_about(Eigen::Vector3d::UnitY(), 1e-3), Eigen::Vector3d(1e-3, 0.0, -1e-3)};
  const TwoPoseJoint j = two_pose_joint(still, diagonal_covariance(1e-3, 1e-3));
  EXPECT_EQ(j.type, JointType::rigid);
  EXPECT_LT(j.motion_chi2, 6.0);
  EXPECT_EQ(two_pose_joint(still, diagonal_covariance(1e-4, 1e-4)).type, JointType::revolute);
}

TEST(TwoPoseJoint, OneSigmaOfSimpleCovariancesIsAnalytic) {
  // Rotation noise only: R = exp([dw]x) R_true turns R_true's rotation vector w by Jl^-1(w) dw
  // (left Jacobian of SO(3)), whose part across the axis is dw's times (theta / 2) / sin(theta / 2),
  // so the axis tilts by dw across it over 2 sin(theta / 2). A tilt towards t would slide the
  // motion along the tilted axis (d = u . t), which the exact translation and a revolute joint
  // exclude: only the tilt about t is left, sigma_r / (2 sin(theta / 2)).
  const Eigen::Vector3d u = Eigen::Vector3d::UnitZ(), c(0.0, 1.0, 0.0);
  const double theta = 90.0 / kDegPerRad;
  const RigidPose door = screw_motion(u, c, theta, 0.0);
  const double tilt_deg = 1e-3 / (2 * std::sin(theta / 2)) * kDegPerRad;
  const TwoPoseJoint by_rotation = two_pose_joint(door, diagonal_covariance(1e-3, 1e-9));
  EXPECT_NEAR(by_rotation.axis_sigma_deg, tilt_deg, 1e-3 * tilt_deg);
  EXPECT_NEAR(by_rotation.angle_sigma_rad, 1e-3, 1e-6);
  // With the slide as uncertain as the tilt would make it, both tilts are left: sqrt(2) of that.
  const TwoPoseJoint loose = two_pose_joint(door, diagonal_covariance(1e-3, 1.0));
  EXPECT_NEAR(loose.axis_sigma_deg, std::sqrt(2.0) * tilt_deg, 0.01 * tilt_deg);
  // Translation noise only: c = t / (1 - exp(i theta)) in the plane across the axis, so the
  // point moves by the noise across the axis over |1 - exp(i theta)| = 2 sin(theta / 2).
  const TwoPoseJoint by_translation = two_pose_joint(door, diagonal_covariance(1e-9, 1e-3));
  EXPECT_NEAR(by_translation.point_sigma, std::sqrt(2.0) * 1e-3 / (2 * std::sin(theta / 2)),
              1e-3 * by_translation.point_sigma);
  EXPECT_LT(by_translation.axis_sigma_deg, 1e-3);
}

TEST(TwoPoseJoint, ReportedOneSigmaCoversTheTruthAsOften) {
  // Per trial the fraction of draws whose error lies within the reported 1-sigma: a 2-D
  // Gaussian error (axis direction, axis line across itself) lies within its RMS with
  // probability 63% (isotropic) to 68% (one direction), a 1-D one (angle) 68%.
  std::mt19937_64 rng(17);
  const Eigen::Vector3d u = Eigen::Vector3d(0.1, 0.9, -0.2).normalized(), c(0.3, 0.2, 1.5);
  const RigidPose truth = screw_motion(u, c, 45.0 / kDegPerRad, 0.0);
  TwoPoseJointOptions options;
  options.reference_point = Eigen::Vector3d(0.6, 0.1, 1.4);
  const Eigen::Vector3d true_point = c + (options.reference_point - c).dot(u) * u;
  const PoseCovariance C = correlated_covariance(2e-3, 2e-3, rng);
  const Eigen::Matrix<double, 6, 6> L = C.llt().matrixL();
  const int trials = 2000;
  int revolute = 0, axis_in = 0, point_in = 0, angle_in = 0;
  for (int k = 0; k < trials; ++k) {
    const TwoPoseJoint j = two_pose_joint(noisy(truth, L, rng), C, options);
    if (j.type != JointType::revolute) continue;
    ++revolute;
    axis_in += line_angle_deg(j.axis, u) <= j.axis_sigma_deg;
    point_in += distance_to_line(true_point, j.point, j.axis) <= j.point_sigma;
    angle_in += std::abs(j.angle_rad - 45.0 / kDegPerRad) <= j.angle_sigma_rad;
  }
  EXPECT_GE(revolute, 0.99 * trials);  // the slide test's 3-sigma level: 0.27% helical
  EXPECT_NEAR(static_cast<double>(axis_in) / revolute, 0.66, 0.05);
  EXPECT_NEAR(static_cast<double>(point_in) / revolute, 0.66, 0.05);
  EXPECT_NEAR(static_cast<double>(angle_in) / revolute, 0.683, 0.03);
}

TEST(TwoPoseJoint, PrismaticDirectionOneSigmaCoversTheTruth) {
  std::mt19937_64 rng(29);
  const Eigen::Vector3d dir = Eigen::Vector3d(0.3, 0.1, 1.0).normalized();
  const RigidPose truth{Eigen::Matrix3d::Identity(), 0.2 * dir};
  const PoseCovariance C = correlated_covariance(1e-3, 2e-3, rng);
  const Eigen::Matrix<double, 6, 6> L = C.llt().matrixL();
  const int trials = 2000;
  int prismatic = 0, axis_in = 0;
  for (int k = 0; k < trials; ++k) {
    const TwoPoseJoint j = two_pose_joint(noisy(truth, L, rng), C);
    if (j.type != JointType::prismatic) continue;
    ++prismatic;
    axis_in += line_angle_deg(j.axis, dir) <= j.axis_sigma_deg;
  }
  EXPECT_GE(prismatic, 0.99 * trials);
  EXPECT_NEAR(static_cast<double>(axis_in) / prismatic, 0.66, 0.05);
}

TEST(TwoPoseJoint, BadCovarianceIsRejected) {
  const RigidPose door = screw_motion(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero(), 1.0, 0.0);
  PoseCovariance C = diagonal_covariance(1e-3, 1e-3);
  C(0, 0) = -1.0;
  EXPECT_THROW(two_pose_joint(door, C), std::invalid_argument);
  RigidPose bad = door;
  bad.t.x() = std::nan("");
  EXPECT_THROW(two_pose_joint(bad, diagonal_covariance(1e-3, 1e-3)), std::invalid_argument);
}

}  // namespace
}  // namespace jointscan
