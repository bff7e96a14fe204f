#include "jointscan/pipeline/joint_estimate.hpp"

#include "jointscan/estimation/paper_estimator.hpp"

namespace jointscan::pipeline {

JointEstimate estimate_joint(const std::vector<RigidPose>& poses_base_from_moving,
                             const Eigen::Vector3d& reference_point_base) {
  PaperEstimatorOptions options;
  options.reference_point_b = reference_point_base;
  const RevoluteEstimate e = estimate_revolute(poses_base_from_moving, options);
  JointEstimate out;
  out.determined = e.diagnostics.axis_determined;
  out.type = out.determined ? "revolute" : "rigid";
  out.axis_moving = e.joint.axis_a;
  out.axis_base = e.joint.axis_b;
  out.center_moving = e.joint.center_a;
  out.center_base = e.joint.center_b;
  for (const auto& p : e.poses) out.angles_deg.push_back(p.angle_deg);
  out.angle_range_deg = e.diagnostics.angle_range_deg;
  out.rotation_noise_deg = e.uncertainty.rotation_noise_deg;
  out.uncertainty_axis_deg = e.uncertainty.axis_deg;
  out.uncertainty_center = e.uncertainty.center_b;
  out.warnings = e.diagnostics.warnings;
  return out;
}

}  // namespace jointscan::pipeline
