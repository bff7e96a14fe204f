#pragma once
// The joint from one relative motion and its covariance: two states of an articulated object
// (a door closed and open, a drawer in and out).
//
// D = (R, t) is the motion of part A seen from part B between the two states, p' = R p + t in
// B's frame (A's frame taken equal to B's at the first state, so that the axis and its point
// are the same in both). Its 6x6 covariance is in the tangent convention of se3_residual.hpp:
// the observed motion is the true one perturbed as
//   R = exp([w]x) R_true,  t = t_true + v,   (w, v) ~ N(0, covariance)
// (w the rotation vector in B's frame, radians, first; v in B's frame, input units).
//
// Screw decomposition (Chasles): w_D = log R = theta u (|u| = 1, theta in [0, pi]), the slide
// along the axis d = u . t, pitch h = d / theta, and the axis point c of (I - R) c = t - d u,
//   c0 = (t_perp + cot(theta / 2) u x t_perp) / 2,   t_perp = t - d u
// (the solution perpendicular to u), moved along the axis to the point nearest a reference
// point. The type is chosen by significance tests at the 3-sigma level (chi^2 quantiles,
// model_selection.hpp's chi2_quantile_3sigma), simplest first:
//   rigid      the whole motion within its uncertainty: xi^T C^-1 xi < q(6), xi = (w_D, t);
//   prismatic  the rotation within its own:  w_D^T C_ww^-1 w_D < q(3), or physically negligible
//              (theta times the part's radius at most kNegligibleMisfit of the motion, as
//              model_selection.hpp's second rule);
//   revolute   the slide along the axis not significant, d^2 / var(d) < q(1), or negligible
//              (|d| at most kNegligibleMisfit of the motion);
//   helical    otherwise.
// (The motion's size is the displacement of the reference point, |R p + t - p|.)
// Under a revolute (prismatic) joint the estimate is the screw's conditioned on its constraint,
// to first order: x <- x - C_xd C_dd^-1 d with covariance C_xx - C_xd C_dd^-1 C_dx (d the slide,
// for prismatic the rotation vector), the best linear estimate of the joint given that the
// true motion has no slide (no rotation).
// 1-sigma: the covariance of the decomposition by first-order propagation (the Jacobian by
// central differences along the columns of a square root of the covariance); the axis as the
// RMS angle of its direction error (radians to degrees), the point as the RMS displacement of
// the axis line perpendicular to itself at the reported point, as JointFit::Uncertainty.
#include <Eigen/Core>

#include "jointscan/estimation/joint_models.hpp"
#include "jointscan/core/rotation.hpp"

namespace jointscan {

using PoseCovariance = Eigen::Matrix<double, 6, 6>;

struct TwoPoseJointOptions {
  // The axis point is reported nearest this point (B's frame); also where the motion's size is
  // measured.
  Eigen::Vector3d reference_point = Eigen::Vector3d::Zero();
  // RMS distance of the moving part's points from the reference point (the lever arm of its
  // rotation for the prismatic negligibility test); 0: no such test.
  double part_radius = 0;
};

struct TwoPoseJoint {
  JointType type = JointType::rigid;
  // Axis direction (revolute, helical) or translation direction (prismatic); zero for rigid.
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  // A point of the axis nearest the reference point (revolute, helical); the reference point
  // for prismatic and rigid.
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double angle_rad = 0;     // turn about `axis` (revolute, helical)
  double displacement = 0;  // along `axis`: the slide (prismatic, helical)
  double pitch = 0;         // helical: displacement per radian
  // Test statistics of the header: the whole motion, its rotation, the slide along the axis.
  double motion_chi2 = 0, rotation_chi2 = 0, slide_chi2 = 0;
  // 1-sigma of the selected type's estimate (header).
  double axis_sigma_deg = 0, point_sigma = 0, angle_sigma_rad = 0, displacement_sigma = 0;
  // The selected joint's motion, and how far the observed one is from it (rotation angle in
  // radians, translation of B's origin).
  RigidPose model_motion;
  double rotation_residual_rad = 0, translation_residual = 0;
};

// Needs a finite motion and a symmetric positive definite covariance (throws
// std::invalid_argument otherwise).
TwoPoseJoint two_pose_joint(const RigidPose& motion, const PoseCovariance& covariance,
                            const TwoPoseJointOptions& options = {});

}  // namespace jointscan
