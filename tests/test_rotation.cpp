#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "jointscan/core/rotation.hpp"

using namespace jointscan;

TEST(Rotation, AngleOfRotationAboutIsTheAngleOverTheWholeRange) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (double angle : {0.0, 1e-9, 1e-4, 0.3, 1.5, 3.0, M_PI - 1e-7, M_PI}) {
    const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    EXPECT_NEAR(rotation_angle(rotation_about(axis, angle)), angle, 1e-9) << angle;
  }
}

TEST(Rotation, SmallestRotationMapsFromOntoToAndFixesTheirNormal) {
  const Eigen::Vector3d from = Eigen::Vector3d(1, 2, 3).normalized();
  const Eigen::Vector3d to = Eigen::Vector3d(-2, 0.5, 1).normalized();
  const Eigen::Matrix3d R = smallest_rotation(from, to);
  EXPECT_LT((R * from - to).norm(), 1e-12);
  const Eigen::Vector3d normal = from.cross(to).normalized();
  EXPECT_LT((R * normal - normal).norm(), 1e-12);
  EXPECT_NEAR(rotation_angle(R), std::acos(from.dot(to)), 1e-12);
}

TEST(Rotation, LineAngleIgnoresDirection) {
  const Eigen::Vector3d a(0, 0, 1);
  const Eigen::Vector3d b = Eigen::Vector3d(0, std::sin(0.1), -std::cos(0.1));
  EXPECT_NEAR(angle_between_deg(a, b), 180.0 - 0.1 * 180 / M_PI, 1e-9);
  EXPECT_NEAR(line_angle_deg(a, b), 0.1 * 180 / M_PI, 1e-9);
}

TEST(Rotation, ProjectToRotationRecoversANoisyRotation) {
  const Eigen::Matrix3d R = rotation_about(Eigen::Vector3d(1, 1, 0).normalized(), 0.7);
  const Eigen::Matrix3d P = project_to_rotation(R + 1e-3 * Eigen::Matrix3d::Ones());
  EXPECT_NEAR(P.determinant(), 1.0, 1e-12);
  EXPECT_LT((P * P.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT(rotation_angle(P.transpose() * R), 2e-3);
}
