#pragma once
// The joint from the relative part poses: the one place the pipeline calls the estimation
// library, so switching estimators is a change here only. The joint type is selected by BIC
// over the SE(3) maximum-likelihood fits of every lower-pair type (model_selection.hpp); the
// paper's closed form (paper_estimator.hpp) decides whether the motion determines a joint at all.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "jointscan/core/rotation.hpp"
#include "jointscan/estimation/two_pose_joint.hpp"

namespace jointscan::pipeline {

struct JointEstimate {
  bool determined = false;  // false: the motion cannot determine a joint (type rigid)
  std::string type = "rigid";
  // Whether axis_* hold a line: the axis (revolute, helical, cylindrical), the translation
  // direction (prismatic) or the plane normal (planar); false for rigid and spherical.
  bool has_axis = false;
  Eigen::Vector3d axis_moving = Eigen::Vector3d::Zero(), axis_base = Eigen::Vector3d::Zero();
  // A point of the axis (the one nearest the reference point), or the ball center (spherical).
  Eigen::Vector3d center_moving = Eigen::Vector3d::Zero(), center_base = Eigen::Vector3d::Zero();
  std::vector<double> angles_deg;     // per pose, relative to pose 0, about axis_base
  std::vector<double> displacements;  // per pose, relative to pose 0, along axis_base
  double angle_range_deg = 0;         // max - min of angles_deg
  double displacement_range = 0;      // max - min of displacements
  double rotation_noise_deg = 0;      // per-axis rotation noise seen in the residuals
  double uncertainty_axis_deg = 0, uncertainty_center = 0;  // 1-sigma
  std::vector<int> outlier_poses;     // indices of poses the joint does not explain
  // Per pose: how far the fitted joint's pose is from the observed one, the rotation (deg) and
  // the translation of the reference point.
  std::vector<double> rotation_residual_deg, translation_residual;
  std::vector<std::string> warnings;
};

// poses_base_from_moving[i] = the moving part seen from the base in scan i (pose 0 is the
// reference). The axis point is chosen nearest `reference_point_base` (base frame).
// Two poses: the joint from the one relative motion (two_pose_joint.hpp), with
// `covariance_of_second` its covariance (pose 0 taken as exact, the convention of
// se3_residual.hpp) and `moving_part_radius` the moving part's RMS radius about the reference
// point; it has no outliers, and its residuals are those of the second pose.
JointEstimate estimate_joint(const std::vector<RigidPose>& poses_base_from_moving,
                             const Eigen::Vector3d& reference_point_base,
                             const PoseCovariance& covariance_of_second = PoseCovariance::Zero(),
                             double moving_part_radius = 0);

}  // namespace jointscan::pipeline
