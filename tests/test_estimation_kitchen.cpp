// Real tracked kitchen doors and drawers (../shared/data/articulation-logs/kitchen): for every
// log with a clear rotation, the estimated axis in B's (the camera's) frame must be normal to
// the plane in which the tracked handle moved (independent truth: PCA of the positions).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <filesystem>

#include "jointscan/estimation/paper_estimator.hpp"
#include "jointscan/estimation/pose_io.hpp"
#include "test_helpers.hpp"

using namespace jointscan;

TEST(KitchenLogs, AxisIsNormalToThePlaneOfTheTrackedPositions) {
  const std::string dir = test::shared_data("articulation-logs/kitchen");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/articulation-logs/kitchen is absent";
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    if (entry.path().extension() == ".log") files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  int rotating = 0;
  for (const auto& file : files) {
    const PoseFile poses = read_pose_file(file);
    const RevoluteEstimate e = estimate_revolute(poses.poses);
    // The observed rotation range, robust to the few outlier poses of the tracker.
    if (e.diagnostics.angle_range_deg <= 20.0) continue;
    ++rotating;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : poses.poses) mean += p.t / poses.poses.size();
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const auto& p : poses.poses) scatter += (p.t - mean) * (p.t - mean).transpose();
    const Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(0);
    const double angle = line_angle_deg(e.joint.axis_b, normal);
    EXPECT_LT(angle, 5.0) << file << " (range " << e.diagnostics.angle_range_deg << " deg)";
    std::printf("%s: %zu poses, range %.1f deg, axis vs plane normal %.2f deg\n",
                std::filesystem::path(file).filename().c_str(), poses.poses.size(),
                e.diagnostics.angle_range_deg, angle);
  }
  EXPECT_GE(rotating, 1);
}
