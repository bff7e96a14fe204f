#pragma once
// Joint-constrained refinement of the part poses: every scan's base pose, its joint value and
// the joint's axis fitted together to the surfaces of both parts.
//
// Registered one scan at a time, a part whose surface leaves a motion free slides along it: a
// flat door along its plane, a box seen on two faces along their common edge. Constrained by
// the joint, the moving part's pose in scan i is the base pose followed by the joint motion,
//   T_ref_from_moving_i = M(phi_i, d_i) T_ref_from_base_i,
//   M(phi, d) x = R(u, phi) (x - c) + c + (d + h phi) u        (u unit axis, c a point of it),
// so that what one part leaves free the other fixes (the door's plane fixes the box's slide
// along its edge; the box fixes the door's slide in its plane through the hinge), and every
// scan's joint value is fixed by the axis common to all scans.
// Families: revolute (d = 0, h = 0), helical (d = 0, pitch h shared), cylindrical (d free,
// h = 0), prismatic (phi = 0, c unused).
//
// Each round matches every scan's part points to the other scans' points of the same part
// (leave-one-out, so that a scan's own points do not hold it where it is), then minimises
//   sum over scans i, parts P, points p:  rho( (n_q . (T_P,i p - q))^2 )
// (point to plane, q and n_q the nearest other-scan point of part P and its normal, rho the
// Cauchy loss at `residual_scale`) over the base poses, joint values and axis by
// Levenberg-Marquardt on the iteratively reweighted normal equations (weights rho'), with
// analytic derivatives of each residual in left updates of the poses, the joint values, a turn
// of the axis about its point and a move of the point across the axis (its position along the
// axis moves nothing). The reference scan fixes the gauge: its base pose is the identity and
// its joint value zero. Rounds stop when no pose moves by 1% of the match distance.
#include <Eigen/Geometry>
#include <vector>

#include "jointscan/estimation/two_pose_joint.hpp"
#include "jointscan/io/point_cloud.hpp"

namespace jointscan::pipeline {

enum class ScrewFamily { revolute, helical, cylindrical, prismatic };

// A joint of one of the screw families, in the reference (base model) frame.
struct ScrewJoint {
  ScrewFamily family = ScrewFamily::revolute;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();   // unit
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // on the axis (not used by prismatic)
  double pitch = 0;                                  // helical: translation along axis per radian
};

// One scan's points of each part (own frame, with unit normals): a subsample is enough.
struct PartSamples {
  PointCloud base, moving;
};

struct JointRefinementOptions {
  double match_distance = 0;   // nearest points farther than this are no match
  double residual_scale = 0;   // Cauchy scale of the point-to-plane residuals
  int rounds = 15;             // match-and-solve rounds (fewer when the poses stop moving)
  int threads = 1;
};

struct JointRefinement {
  ScrewJoint joint;
  std::vector<Eigen::Isometry3d> T_ref_from_base, T_ref_from_moving;
  std::vector<double> angles_rad, displacements;  // per scan: phi_i, and d_i + h phi_i
  int rounds = 0;
};

// M(phi, d) of the header as an isometry.
Eigen::Isometry3d screw_motion(const ScrewJoint& joint, double phi, double d = 0.0);

// Refines from the tracked poses (T_ref_from_base[reference] is the identity) and a joint
// estimate of them: the initial joint values are those of the tracked relative motions.
JointRefinement refine_with_joint(const std::vector<PartSamples>& parts, int reference,
                                  const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                  const std::vector<Eigen::Isometry3d>& T_ref_from_moving,
                                  const ScrewJoint& initial, const JointRefinementOptions& options);

// The same rounds without the joint: each part's poses refined on their own (the reference's
// poses fixed), every scan against all others at once. For an estimate of the joint from
// poses that scatter as the scans do (the joint's error bars need that scatter). Returns the
// number of rounds.
int refine_parts_together(const std::vector<PartSamples>& parts, int reference,
                          const JointRefinementOptions& options, std::vector<Eigen::Isometry3d>* T_ref_from_base,
                          std::vector<Eigen::Isometry3d>* T_ref_from_moving);

// The uncertainty of one registered pose T_ref_from_part of a scan: the Gauss-Newton matrix of
// its point-to-plane residuals at the poses given (its points matched to the other scans' points
// of the part, leave-one-out as the rounds, Cauchy weights w at residual_scale),
// H = sum_k w_k J_k J_k^T, J_k = (x_k x n_k, n_k), scaled by the measured residual variance
// sigma^2 = sum w r^2 / (sum w - 6) and inflated by kappa for correlated neighbouring
// residuals: kappa = 1 + sum over pairs of residuals within one match distance of each other of
// w r w' r' / sum (w r)^2, the lag sum of an effective sample size over the neighbour graph (a
// residual shares its matched point and that point's noise with its neighbours). Covariance
// kappa sigma^2 H^-1 of the left update T <- Exp(xi) T, xi = (rotation vector, translation) in
// the reference frame.
struct PoseUncertainty {
  PoseCovariance covariance = PoseCovariance::Zero();
  double residual_sigma = 0, inflation = 1;
  std::size_t residuals = 0;
  bool determined = false;  // enough matches and H invertible
};
struct PartPoseUncertainty {
  PoseUncertainty base, moving;
};

// Per scan, at the poses given (typically those of refine_parts_together); the reference's
// poses are the gauge (zero covariance, determined false).
std::vector<PartPoseUncertainty> part_pose_uncertainties(const std::vector<PartSamples>& parts, int reference,
                                                         const JointRefinementOptions& options,
                                                         const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                                         const std::vector<Eigen::Isometry3d>& T_ref_from_moving);

// The covariance of the moving part seen from the base, P = T_ref_from_base T_ref_from_moving^-1,
// by first-order propagation of the two poses' independent covariances (above), in the
// convention of se3_residual.hpp (R_P = exp([w]x) R_P_true, t_P = t_P_true + v; (w, v)).
PoseCovariance relative_pose_covariance(const Eigen::Isometry3d& T_ref_from_base,
                                        const Eigen::Isometry3d& T_ref_from_moving,
                                        const PoseCovariance& base, const PoseCovariance& moving);

}  // namespace jointscan::pipeline
