#pragma once
// The joint from the relative part poses: the one place the pipeline calls the estimation
// library, so switching estimators is a change here only.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "jointscan/estimation/rotation.hpp"

namespace jointscan::pipeline {

struct JointEstimate {
  bool determined = false;  // false: the motion cannot determine a joint (type rigid)
  std::string type = "rigid";
  Eigen::Vector3d axis_moving = Eigen::Vector3d::Zero(), axis_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_moving = Eigen::Vector3d::Zero(), center_base = Eigen::Vector3d::Zero();
  std::vector<double> angles_deg;  // per pose, relative to pose 0, about axis_base
  double angle_range_deg = 0;
  double rotation_noise_deg = 0;   // per-axis rotation noise seen in the residuals
  double uncertainty_axis_deg = 0, uncertainty_center = 0;  // 1-sigma
  std::vector<std::string> warnings;
};

// poses_base_from_moving[i] = the moving part seen from the base in scan i (pose 0 is the
// reference). The axis point is chosen nearest `reference_point_base` (base frame).
JointEstimate estimate_joint(const std::vector<RigidPose>& poses_base_from_moving,
                             const Eigen::Vector3d& reference_point_base);

}  // namespace jointscan::pipeline
