#include "jointscan/pipeline/joint_estimate.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "jointscan/estimation/model_selection.hpp"
#include "jointscan/estimation/paper_estimator.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/estimation/two_pose_joint.hpp"

namespace jointscan::pipeline {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

// The candidates: the joints of one degree of freedom (and rigid). A scan sequence has one
// joint variable per scan; the multi-DOF types (cylindrical, spherical, planar) add one or two
// free parameters per scan, which with a handful of scans absorb registration error rather
// than motion (on testdata/pliers, 8 scans, spherical and planar beat revolute by BIC).
constexpr std::array<JointType, 4> kScanJointTypes{JointType::rigid, JointType::prismatic,
                                                   JointType::revolute, JointType::helical};

bool is_revolute_family(JointType t) {
  return t == JointType::revolute || t == JointType::helical || t == JointType::cylindrical;
}

// Values relative to the first, and their spread (max - min).
std::vector<double> relative_to_first(const std::vector<double>& v, double scale, double* range) {
  std::vector<double> out;
  for (double x : v) out.push_back(scale * (x - v.front()));
  *range = out.empty() ? 0.0
                       : *std::max_element(out.begin(), out.end()) -
                             *std::min_element(out.begin(), out.end());
  return out;
}

// The poses with both part frames moved to origin c (T' = Tc^-1 T Tc, Tc = translation by c):
// t' = R c + t - c. A registration's pose error is a small rotation about the registered
// part's centroid plus a small translation; about a far-away origin that rotation becomes a
// large translation error correlated with it, which the estimators' independent rotation and
// translation noise does not model (free-rotation types then absorb it and win the selection).
// About the moving part's centroid the two are nearly independent, as modelled.
std::vector<RigidPose> with_origin_at(const std::vector<RigidPose>& poses, const Eigen::Vector3d& c) {
  std::vector<RigidPose> out;
  for (const auto& p : poses) out.push_back({p.R, p.R * c + p.t - c});
  return out;
}

// The joint of two poses (the header): the relative motion D = P1 P0^-1 and its covariance,
// that of P1 (P0 exact).
JointEstimate two_pose_estimate(const RigidPose& first, const RigidPose& second, const PoseCovariance& covariance,
                                const Eigen::Vector3d& reference_point, double moving_part_radius) {
  const Eigen::Matrix3d R = second.R * first.R.transpose();
  const RigidPose motion{R, second.t - R * first.t};
  // t_D = t_1 - R_D t_0 under R_1 <- exp([w]x) R_1, t_1 <- t_1 + v: t_D <- t_D + v + [R_D t_0]x w.
  Eigen::Matrix<double, 6, 6> J = Eigen::Matrix<double, 6, 6>::Identity();
  J.block<3, 3>(3, 0) = skew(R * first.t);
  const PoseCovariance motion_covariance = J * covariance * J.transpose();
  JointEstimate out;
  if (motion_covariance.llt().info() != Eigen::Success || !motion_covariance.allFinite()) {
    out.angle_range_deg = rotation_angle(R) * kDegPerRad;
    out.rotation_noise_deg = std::numeric_limits<double>::infinity();
    out.warnings.push_back("the registrations do not determine the relative pose's uncertainty");
    return out;
  }
  TwoPoseJointOptions options;
  options.reference_point = reference_point;
  options.part_radius = moving_part_radius;
  const TwoPoseJoint j = two_pose_joint(motion, motion_covariance, options);
  out.type = joint_type_name(j.type);
  out.determined = j.type != JointType::rigid;
  out.has_axis = out.determined;
  // The axis in B's frame, and in A's through the first pose.
  out.axis_base = j.axis;
  out.center_base = j.point;
  out.axis_moving = first.R.transpose() * j.axis;
  out.center_moving = first.R.transpose() * (j.point - first.t);
  out.angles_deg = {0.0, j.angle_rad * kDegPerRad};
  out.displacements = {0.0, j.displacement};
  out.angle_range_deg = out.determined ? j.angle_rad * kDegPerRad : rotation_angle(R) * kDegPerRad;
  out.displacement_range = std::abs(j.displacement);
  out.rotation_noise_deg = std::sqrt(motion_covariance.topLeftCorner<3, 3>().trace() / 3.0) * kDegPerRad;
  out.uncertainty_axis_deg = j.axis_sigma_deg;
  out.uncertainty_center = j.point_sigma;
  out.rotation_residual_deg = {0.0, j.rotation_residual_rad * kDegPerRad};
  // The residual translation of the reference point (as the N-pose fit's, about it).
  const Eigen::Vector3d p_observed = R * reference_point + motion.t;
  const Eigen::Vector3d p_model = j.model_motion.R * reference_point + j.model_motion.t;
  out.translation_residual = {0.0, (p_observed - p_model).norm()};
  // One pose is always some screw: nothing checks it against other poses (a wrong part tracking
  // gives a joint too, typically a helical one).
  if (out.determined)
    out.warnings.push_back("two scans: the " + out.type +
                           " joint is the screw of one relative motion, not checked against any other pose");
  return out;
}

}  // namespace

JointEstimate estimate_joint(const std::vector<RigidPose>& poses_base_from_moving,
                             const Eigen::Vector3d& reference_point_base, const PoseCovariance& covariance_of_second,
                             double moving_part_radius) {
  if (poses_base_from_moving.size() == 2)
    return two_pose_estimate(poses_base_from_moving[0], poses_base_from_moving[1], covariance_of_second,
                             reference_point_base, moving_part_radius);
  const Eigen::Vector3d& c = reference_point_base;
  const std::vector<RigidPose> poses = with_origin_at(poses_base_from_moving, c);
  PaperEstimatorOptions options;
  options.reference_point_b = Eigen::Vector3d::Zero();
  const RevoluteEstimate paper = estimate_revolute(poses, options);
  JointEstimate out;
  out.warnings = paper.diagnostics.warnings;
  out.rotation_noise_deg = paper.uncertainty.rotation_noise_deg;
  out.angles_deg.assign(poses.size(), 0.0);
  out.displacements.assign(poses.size(), 0.0);
  if (!paper.diagnostics.axis_determined || poses.size() < 3) {
    out.angle_range_deg = paper.diagnostics.angle_range_deg;
    return out;
  }

  JointSelectionOptions selection_options;
  selection_options.types.assign(kScanJointTypes.begin(), kScanJointTypes.end());
  const JointSelection selection = select_joint_type(poses, selection_options);
  const JointFit& fit = selection.best();
  out.type = joint_type_name(fit.type);
  out.determined = fit.type != JointType::rigid;
  if (!out.determined) {
    // Rigid explains the poses as well as any joint: the turn is the paper's measure of it.
    out.angle_range_deg = paper.diagnostics.angle_range_deg;
  }
  out.has_axis = fit.type != JointType::rigid && fit.type != JointType::spherical;
  out.rotation_noise_deg = selection.noise.rotation_rad * kDegPerRad;
  out.axis_moving = fit.axis_a;
  out.axis_base = fit.axis_b;
  out.center_moving = fit.center_a + c;
  out.center_base = fit.center_b + c;
  if (out.has_axis) {
    // Slide the axis point along the axis to the point nearest the reference (the origin of
    // the shifted frames); for the revolute family ca moves with cb (sliding both together
    // changes nothing).
    const double s = -fit.center_b.dot(fit.axis_b);
    out.center_base += s * fit.axis_b;
    if (is_revolute_family(fit.type)) out.center_moving += s * fit.axis_a;
  }
  if (!fit.angles_rad.empty())
    out.angles_deg = relative_to_first(fit.angles_rad, kDegPerRad, &out.angle_range_deg);
  if (!fit.displacements.empty())
    out.displacements = relative_to_first(fit.displacements, 1.0, &out.displacement_range);
  out.uncertainty_axis_deg = fit.uncertainty.axis_b_deg;
  // The fit's center uncertainty holds at its own cb; a distance s along the axis away, the
  // axis direction error adds s times its angle (added in quadrature, correlation ignored).
  const double shift = (out.center_base - fit.center_b).norm();
  out.uncertainty_center = std::hypot(fit.uncertainty.center_b,
                                      shift * fit.uncertainty.axis_b_deg / kDegPerRad);
  for (std::size_t i = 0; i < fit.outlier.size(); ++i)
    if (fit.outlier[i]) out.outlier_poses.push_back(static_cast<int>(i));
  if (!out.outlier_poses.empty()) {
    // The paper estimator's warnings (range, motion against noise) are of the poses the joint
    // explains: a pose it leaves out would count as rotation noise.
    std::vector<RigidPose> explained;
    for (std::size_t i = 0; i < poses.size(); ++i)
      if (!fit.outlier[i]) explained.push_back(poses[i]);
    if (explained.size() >= 3) out.warnings = estimate_revolute(explained, options).diagnostics.warnings;
  }
  for (double r : fit.rotation_residual_rad) out.rotation_residual_deg.push_back(r * kDegPerRad);
  out.translation_residual = fit.translation_residual;
  return out;
}

}  // namespace jointscan::pipeline
