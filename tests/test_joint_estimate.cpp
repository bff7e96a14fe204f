// The pipeline's joint estimate (joint_estimate.hpp) on simulated relative poses of a hinge.
#include <gtest/gtest.h>

#include <random>

#include "jointscan/estimation/pose_simulation.hpp"
#include "jointscan/pipeline/joint_estimate.hpp"

namespace {

using namespace jointscan;

// The hinge: the z axis through the origin in both parts' frames; the part's centroid 0.3 from it.
const RevoluteJoint kHinge;
const Eigen::Vector3d kCentroid(0.3, 0, 0);

// Eight poses of the hinge over 0..70 deg with the noise of a good part tracking (up to
// 0.05 deg and 0.1 % of the part's distance from the axis).
std::vector<RigidPose> hinge_poses() {
  std::vector<double> angles;
  for (int i = 0; i < 8; ++i) angles.push_back(i * 10.0 * M_PI / 180.0);
  std::vector<RigidPose> poses = revolute_poses(kHinge, angles);
  std::mt19937_64 rng(7);
  const PoseNoise noise{0.0003, 0.05};
  for (std::size_t i = 1; i < poses.size(); ++i) poses[i] = add_pose_noise(poses[i], noise, rng);
  return poses;
}

TEST(JointEstimate, AHingeIsRevoluteWithoutWarnings) {
  const std::vector<RigidPose> poses = hinge_poses();
  const pipeline::JointEstimate e = pipeline::estimate_joint(poses, kCentroid);
  EXPECT_EQ(e.type, "revolute");
  EXPECT_LT(line_angle_deg(e.axis_base, kHinge.axis_b), 0.5);
  EXPECT_TRUE(e.outlier_poses.empty());
  EXPECT_TRUE(e.warnings.empty()) << e.warnings.front();
}

// A pose whose part the tracking lost (turned a quarter round about another axis) is left out,
// and the warnings are those of the poses the joint explains: the lost pose is not rotation
// noise that would make the 70 deg of motion "not distinguishable from noise".
TEST(JointEstimate, ALostPoseIsAnOutlierAndNotNoise) {
  std::vector<RigidPose> poses = hinge_poses();
  const int lost = 5;
  poses[lost].R = rotation_about(Eigen::Vector3d::UnitX(), M_PI / 2) * poses[lost].R;
  const pipeline::JointEstimate e = pipeline::estimate_joint(poses, kCentroid);
  EXPECT_EQ(e.type, "revolute");
  EXPECT_LT(line_angle_deg(e.axis_base, kHinge.axis_b), 0.5);
  EXPECT_LT(distance_to_line(e.center_base, kHinge.center_b, kHinge.axis_b), 0.003);
  ASSERT_EQ(e.outlier_poses, std::vector<int>{lost});
  EXPECT_NEAR(e.angle_range_deg, 70.0, 0.5);
  EXPECT_TRUE(e.warnings.empty()) << e.warnings.front();
}

}  // namespace
