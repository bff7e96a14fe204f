#pragma once
// The paper's revolute-joint estimator (Takamatsu et al.; docs/estimator.md#the-papers-estimator), step by step.
// Input: poses q_i = B_from_A (p_B = R_i p_A + t_i), the pose of part A seen from part B.
//
//   axis     la, lb minimise (9) sum_i (1 - lb^T R_i la). Closed form: (9) = N - lb^T M la with
//            M = sum_i R_i, so the global minimum is the top singular pair of M (la = first
//            right, lb = first left singular vector). The paper's own iterative procedure and
//            the baseline "method A" are here too.
//   rotations R_i is corrected by the smallest rotation taking R_i la onto lb.
//   centers  (11) (sum A_i^T A_i) [ca; cb] = sum A_i^T t_i, A_i = [-R'_i, I], R'_i corrected,
//            solved by SVD. Its null space is [la; lb]/sqrt(2) (sliding both centers along the
//            axis); that freedom is fixed by taking, among all solutions, the one whose cb is the
//            point of the axis (in B's frame) nearest a reference point given in B's frame. The
//            default reference point is the mean of the observed origins of A in B's frame,
//            i.e. mean_i t_i. ca is the matching point of the axis in A's frame.
//
// Frames: the results transform exactly with any change of B's frame and any rotation of A's
// frame. The correction rotates A about A's own origin (the paper leaves t_i as it is), so with
// noisy poses a translation of A's frame changes the centers: rotation noise reaches them
// through the lever arm from A's origin to the axis (docs/estimator.md#the-monte-carlo-study); the
// axis does not change.
//
// Sign convention: (la, lb) and (-la, -lb) are the same joint; the sign is chosen so that the
// mean joint angle relative to the first pose is >= 0 (a door opening from pose 0 turns
// positively, right-handed about lb).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "jointscan/estimation/revolute_joint.hpp"
#include "jointscan/core/rotation.hpp"

namespace jointscan {

// The unit axis direction in both parts' frames: what cost (9) determines.
struct AxisPair {
  Eigen::Vector3d axis_a = Eigen::Vector3d::UnitZ();  // la, A's frame
  Eigen::Vector3d axis_b = Eigen::Vector3d::UnitZ();  // lb, B's frame
};

// Cost (9): sum_i (1 - lb^T R_i la).
double axis_cost(const std::vector<RigidPose>& poses_b_from_a, const AxisPair& axis);

// Closed-form global minimiser of (9): top singular pair of M = sum_i R_i.
// Fewer than one pose gives the default AxisPair. Sign not normalised.
AxisPair axis_closed_form(const std::vector<RigidPose>& poses_b_from_a);

// Indices (i, j), i < j, of the pose pair whose relative rotation R_i^T R_j has the angle
// closest to 90 degrees (the paper's initial value and method A). {0, 0} for < 2 poses.
std::pair<int, int> pair_closest_to_90deg(const std::vector<RigidPose>& poses_b_from_a);

// Baseline "method A": la = axis of R_i^T R_j for the pair closest to 90 degrees, lb = R_i la.
AxisPair axis_method_a(const std::vector<RigidPose>& poses_b_from_a);

// The paper's procedure: initial value from method A's pair, then iterative minimisation of
// (9) on the product of two unit spheres (Ceres, SphereManifold; (9) is written as the
// equivalent least squares 1/2 sum_i |R_i la - lb|^2, identical on unit vectors).
AxisPair axis_paper_iterative(const std::vector<RigidPose>& poses_b_from_a);

// R corrected by the smallest rotation taking R la onto lb: the returned R' has R' la = lb.
Eigen::Matrix3d corrected_rotation(const Eigen::Matrix3d& R_b_from_a, const AxisPair& axis);

// Solution of (11) with the along-axis freedom fixed as described at the top of this file.
struct CenterSolution {
  Eigen::Vector3d center_a = Eigen::Vector3d::Zero();  // ca, A's frame
  Eigen::Vector3d center_b = Eigen::Vector3d::Zero();  // cb, B's frame: nearest to reference
  // Unit null-space direction of (11) as [d_a; d_b] (= [la; lb]/sqrt(2) up to sign when the
  // motion determines the joint): adding s * null_direction to [ca; cb] fits equally well.
  Eigen::Matrix<double, 6, 1> null_direction = Eigen::Matrix<double, 6, 1>::Zero();
  // Singular values of sum A_i^T A_i, descending; the last is ~0 (the null space). A fifth
  // one near 0 means the centers are not determined.
  Eigen::Matrix<double, 6, 1> singular_values = Eigen::Matrix<double, 6, 1>::Zero();
};

// Solves (11) for `corrected_poses` (rotations already corrected so R'_i la = lb).
CenterSolution solve_centers(const std::vector<RigidPose>& corrected_poses_b_from_a,
                             const AxisPair& axis, const Eigen::Vector3d& reference_point_b);

// Per-pose fit of a revolute joint.
struct PoseFit {
  double angle_deg = 0;             // joint angle about lb relative to pose 0, in (-180, 180]
  double rotation_residual_deg = 0; // angle of the correction of R_i (off-axis rotation error)
  double translation_residual = 0;  // |R'_i ca + t_i - cb|, residual of (2), input units
};

// Joint angles and residuals of each pose for a given joint (any estimator's result).
std::vector<PoseFit> fit_poses(const std::vector<RigidPose>& poses_b_from_a,
                               const RevoluteJoint& joint);

// Spread of angles on the circle, degrees: the angles are cut open at the largest gap between
// them, then floor(trim_fraction * N) angles are dropped at each end (0: 360 minus the
// largest gap).
double circular_range_deg(const std::vector<double>& angles_deg, double trim_fraction = 0.0);

// The share of poses dropped at each end of the joint-angle range in
// MotionDiagnostics::angle_range_deg, so that a few outlier poses (real trackers have them)
// do not fake a large motion; no pose is dropped from fewer than 100.
constexpr double kAngleRangeTrimFraction = 0.01;

// Can the motion determine the axis?
struct MotionDiagnostics {
  int num_poses = 0;
  double angle_range_deg = 0;  // circular spread of the joint angles, trimmed by
                               // kAngleRangeTrimFraction at each end
  Eigen::Vector3d singular_values = Eigen::Vector3d::Zero(); // of M = sum R_i, descending
  double singular_value_gap = 0;  // (s1 - s2) / N: 0 for no motion, ~1 - sin(T/2)/(T/2) else
  bool axis_determined = false;   // false: too few poses or no rotation seen (result unusable)
  // Also set when determined but weakly: < 3 poses, range < 5 deg, or joint angles whose
  // spread (standard deviation) is below 3x the rotation noise (motion indistinguishable from
  // noise, e.g. a drawer).
  std::vector<std::string> warnings;
};

// 1-sigma uncertainties from the residual noise.
struct EstimateUncertainty {
  // Noise estimated from the residuals: per-axis rotation noise sigma = sqrt(sum theta_i^2 /
  // (2N - 4)) (theta_i = rotation residuals, two off-axis components each, four axis DoF fitted)
  // and per-coordinate translation noise sigma_t = sqrt(sum |r_i|^2 / (3N - 5)).
  double rotation_noise_deg = 0;
  double translation_noise = 0;
  // Axis: RMS angular error of la (and of lb) by the bound of docs/estimator.md#error-bound,
  //   E|d la|^2 = 2 sigma^2 / (N (1 - Rbar^2)),
  // with Rbar = |mean_i exp(i phi_i)| computed from the observed joint angles phi_i (equal to
  // sin(T/2)/(T/2) for an even spread over T). Capped at 90 degrees.
  double axis_deg = 0;
  // Centers: first-order propagation of sigma_t through (11) (pseudo-inverse of
  // sum A_i^T A_i without its null space): RMS distance of the estimated center from the true
  // axis line (the component along the axis is the fixed freedom). Rotation noise reaching the
  // centers through the lever arm is counted only as far as it shows in the translation
  // residuals. +infinity when the centers are not determined.
  double center_a = 0;
  double center_b = 0;
};

struct PaperEstimatorOptions {
  enum class AxisMethod { closed_form, paper_iterative, method_a };
  AxisMethod axis_method = AxisMethod::closed_form;
  // Reference point in B's frame fixing the along-axis freedom; default mean_i t_i.
  std::optional<Eigen::Vector3d> reference_point_b;
};

struct RevoluteEstimate {
  RevoluteJoint joint;  // la, lb, ca, cb (sign convention above)
  Eigen::Matrix<double, 6, 1> center_null_direction = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<PoseFit> poses;  // one per input pose, in input order
  double rms_rotation_deg = 0; // RMS of poses[i].rotation_residual_deg
  double rms_translation = 0;  // RMS of poses[i].translation_residual
  MotionDiagnostics diagnostics;
  EstimateUncertainty uncertainty;
};

// The whole estimator. Never throws on degenerate motion and never returns NaN: it returns
// finite values with diagnostics.axis_determined == false and a warning instead (callers such
// as `jointscan estimate` turn that into exit 1). Input poses must have finite entries.
RevoluteEstimate estimate_revolute(const std::vector<RigidPose>& poses_b_from_a,
                                   const PaperEstimatorOptions& options = {});

}  // namespace jointscan
