// Real tracked kitchen doors and drawers (JOINTSCAN_SHARED_DATA_DIR/articulation-logs/kitchen), checked
// against what the poses themselves show, never against the file names:
// - door or drawer: a door's handle turns with the door, a drawer's keeps its orientation while
//   it travels. The turn is the 99th percentile of the angle between each orientation and the
//   mean orientation (so that the tracker's few outlier poses do not count); every log has a
//   handle travel of decimetres, and a turn either above 10 degrees (door: revolute) or below
//   5 degrees (drawer: prismatic), nothing in between;
// - axis: a door's handle moves in the plane perpendicular to the hinge, so the estimated
//   axis in B's (the camera's) frame must be normal to the plane of the tracked positions
//   (PCA of the positions);
// - outliers: a pose whose orientation or position jumps away from both its neighbours while
//   the neighbours agree with each other is a tracker glitch, and must be flagged.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <filesystem>

#include "jointscan/estimation/model_selection.hpp"
#include "jointscan/estimation/pose_io.hpp"
#include "test_helpers.hpp"

using namespace jointscan;

namespace {

constexpr double kDoorTurnDeg = 10.0, kDrawerTurnDeg = 5.0;
// The kitchen logs' figure. The marker's orientations carry a systematic error fixed to the marker
// (M2U00389's turn about an axis 2.95 degrees from the plane of its positions): the fit weights
// them by the direction-dependent rotation noise it estimates (se3_residual.hpp).
constexpr double kAxisToleranceDeg = 2.0;

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1) + 0.5)];
}

double median(const std::vector<double>& v) { return quantile(v, 0.5); }

// 99th percentile of the angle (deg) between each orientation and the chordal mean orientation.
double turn_deg(const std::vector<RigidPose>& poses) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& p : poses) sum += p.R;
  const Eigen::Matrix3d mean = project_to_rotation(sum);
  std::vector<double> angles;
  for (const auto& p : poses) angles.push_back(rotation_angle(p.R * mean.transpose()) * 180 / M_PI);
  return quantile(angles, 0.99);
}

// Eigen decomposition of the scatter of the positions (ascending: column 0 is the normal).
Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> position_scatter(const std::vector<RigidPose>& poses) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : poses) mean += p.t / static_cast<double>(poses.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : poses) scatter += (p.t - mean) * (p.t - mean).transpose();
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter);
}

// Poses i whose steps to both neighbours exceed 20 times the median step (in rotation or in
// translation) while the neighbours are within half that step of each other.
std::vector<int> glitches(const std::vector<RigidPose>& p) {
  const int n = static_cast<int>(p.size());
  const auto rot = [&](int i, int j) { return rotation_angle(p[i].R.transpose() * p[j].R); };
  const auto trans = [&](int i, int j) { return (p[i].t - p[j].t).norm(); };
  std::vector<double> rot_steps, trans_steps;
  for (int i = 0; i + 1 < n; ++i) rot_steps.push_back(rot(i, i + 1)), trans_steps.push_back(trans(i, i + 1));
  const double rot_step = median(rot_steps), trans_step = median(trans_steps);
  std::vector<int> out;
  for (int i = 1; i + 1 < n; ++i) {
    const double r = std::min(rot(i - 1, i), rot(i, i + 1)), t = std::min(trans(i - 1, i), trans(i, i + 1));
    if ((r > 20 * rot_step && rot(i - 1, i + 1) < r / 2) || (t > 20 * trans_step && trans(i - 1, i + 1) < t / 2))
      out.push_back(i);
  }
  return out;
}

}  // namespace

TEST(KitchenLogs, DoorsAreRevoluteAboutThePlaneNormalDrawersPrismaticGlitchesFlagged) {
  const std::string dir = test::shared_data("articulation-logs/kitchen");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/articulation-logs/kitchen is absent";
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    if (entry.path().extension() == ".log") files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  int doors = 0, drawers = 0, glitches_seen = 0;
  for (const auto& file : files) {
    const std::string name = std::filesystem::path(file).filename().string();
    const std::vector<RigidPose> poses = read_pose_file(file).poses;
    const double turn = turn_deg(poses);
    const auto scatter = position_scatter(poses);
    const double travel = 2 * std::sqrt(scatter.eigenvalues()[2] / poses.size());  // 2 sd along the motion
    const bool door = turn > kDoorTurnDeg;
    ASSERT_TRUE(door || turn < kDrawerTurnDeg)
        << name << ": turn " << turn << " deg is neither a door's nor a drawer's";
    // The handle travels far beyond the scatter of the positions across their plane.
    ASSERT_GT(std::sqrt(scatter.eigenvalues()[2]), 20 * std::sqrt(scatter.eigenvalues()[0])) << name;
    doors += door, drawers += !door;

    const JointFit fit = select_joint_type(poses).best();
    EXPECT_EQ(joint_type_name(fit.type), std::string(door ? "revolute" : "prismatic")) << name;
    double axis_angle = 0;
    if (door) {
      axis_angle = line_angle_deg(fit.axis_b, scatter.eigenvectors().col(0));
      EXPECT_LT(axis_angle, kAxisToleranceDeg) << name;
    }
    const std::vector<int> jumps = glitches(poses);
    glitches_seen += static_cast<int>(jumps.size());
    for (int i : jumps) EXPECT_TRUE(fit.outlier[i]) << name << ": glitch at pose " << i << " not flagged";
    std::printf("%s: %zu poses, turn %.1f deg, travel %.3f: %s, axis vs plane normal %.2f deg (1-sigma %.2f, "
                "serial correlation %.2f), %zu glitches, %d outliers\n",
                name.c_str(), poses.size(), turn, travel, joint_type_name(fit.type), axis_angle,
                fit.uncertainty.axis_b_deg, fit.serial_correlation, jumps.size(), fit.num_outliers);
  }
  EXPECT_GE(doors, 1);
  EXPECT_GE(drawers, 1);
  EXPECT_GE(glitches_seen, 1);
}
