#pragma once
// Maximum-likelihood fits of every lower-pair joint type (plus rigid) to a pose sequence
// B_from_A, all over the same whitened SE(3) residual of se3_residual.hpp, with a Cauchy
// robust loss and an explicit outlier decision per pose.
//
// Each type is a model pose (R_model(i), t_model(i)) with global parameters and per-pose joint
// variables. Parameter counts k (used by BIC, model_selection.hpp), N = number of poses:
//   rigid        R0, t0                                               k = 6
//   prismatic    R0; direction u (2); line offset t0 perpendicular to u (2); d_i   k = 7 + N
//   revolute     la, lb (2 + 2); ca perpendicular to la (2); cb (3); theta_i   k = 9 + N
//   helical      revolute + pitch h: t += h theta_i lb                         k = 10 + N
//   cylindrical  la, lb; ca, cb each perpendicular to the axis (2 + 2);
//                theta_i, d_i (slide along the axis)                           k = 8 + 2N
//   spherical    ca, cb (3 + 3); R_i free                                      k = 6 + 3N
//   planar       na, nb (plane normal, 2 + 2); offset h = nb . t (1);
//                theta_i about nb and the in-plane translation (2) per pose     k = 5 + 3N
// (the along-axis freedom of the centers is removed from the counts: sliding ca and cb along
// the axis together changes nothing.) Model poses:
//   revolute family  R = Rot(lb, theta) Q(la, lb),  t = cb - R ca + (h theta + d) lb
//   prismatic        R = R0,  t = t0 + d u          rigid  R = R0, t = t0
//   spherical        R = R_i, t = cb - R_i ca       planar R = Rot(nb, theta) Q(na, nb),
//                                                          nb . t = h (in-plane part free)
// where Q(la, lb) is a fixed smooth choice of rotation taking la onto lb.
//
// Output parameters use the keys of `jointscan estimate` (docs/file-formats.md#estimate-json):
// axis_a / axis_b hold the axis (revolute, helical, cylindrical), the translation direction (prismatic) or the plane
// normal (planar), and are zero for rigid and spherical. center_a / center_b hold a point of the
// axis (revolute family: cb is the axis point nearest the mean observed origin of A, ca its
// match, as paper_estimator.hpp), the ball center (spherical), and for rigid, prismatic and
// planar A's origin (center_a = 0) and where it sits in B at zero joint displacement
// (center_b = t0, or h nb for planar).
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "jointscan/estimation/revolute_joint.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/estimation/se3_residual.hpp"

namespace jointscan {

enum class JointType { rigid, prismatic, revolute, helical, cylindrical, spherical, planar };

inline constexpr std::array<JointType, 7> kAllJointTypes{
    JointType::rigid,       JointType::prismatic, JointType::revolute, JointType::helical,
    JointType::cylindrical, JointType::spherical, JointType::planar};

const char* joint_type_name(JointType type);
// Parses a name of joint_type_name(); returns false for anything else.
bool parse_joint_type(const std::string& name, JointType* type);

// k of the table above for N poses.
int joint_parameter_count(JointType type, int num_poses);

// The noise is estimated from a fit's inlier residuals by restricted maximum likelihood (REML):
// with S_r, S_t the sums of squared rotation and translation residuals of the m inliers, h_r,
// h_t the traces of the Gauss-Newton hat matrix over the rotation and translation rows (the
// degrees of freedom the fit takes from each part: how the per-pose joint variables split
// between the two depends on the lever arm and on the noise ratio itself, so no fixed count is
// right), the REML equations are
//   sigma_r^2 = S_r / (3 m - h_r),   sigma_t^2 = S_t / (v m - h_t)   (v = 3, planar 1).
// As h depends on the noise, they are solved by Fisher scoring in x_a = log sigma_a^2, one step
// per refit of the model (until the noise changes by less than 1%):
//   x <- x + I^-1 g,   g_a = 1/2 dof_a ln(chi2_a / dof_a)   (chi2_a = S_a / sigma_a^2,
//                                                          dof_a = 3 m - h_r or v m - h_t),
//   I_ab = 1/2 tr(M D_a M D_b)   (M = I - hat of the whitened residuals, D_a the rows of part a),
// g_a being the REML score 1/2 (chi2_a - dof_a) to first order (and the exact fixed point when
// the parts decouple, I = diag(dof) / 2: rigid and prismatic, h_r = 3, h_t = 3 or 4 + m, which
// are solved in closed form). Plain iteration of the equations shrinks the error of a spherical
// model's sigma_r^2 only by the factor 1 / (1 + a) per round, a = sigma_r^2 L^2 / sigma_t^2
// (L the lever arm; 0.97 at 10 mm, 1 degree, 1 mm); the scoring step accounts for how the
// residuals follow the noise. A step is at most a factor 10 in sigma. The effective dof of each
// estimate, nu_a = 2 / (I^-1)_aa, say how well it is determined (for the spherical model with a
// short lever arm the observed rotations fix its free rotations almost alone, and nu_r, of order
// 2 m a^2, is near 0).
// The rotation noise may depend on direction (NoiseLevel::rotation_whitening_a,
// se3_residual.hpp: covariance sigma_r^2 S of the rotation residual in A's frame, det S = 1).
// Each round also re-estimates S from the inliers' rotation residuals against their expected
// scatter sum_i (I - H_i) (updated_rotation_whitening in joint_models.cpp has the equations),
// adopted from the isotropic noise only when the likelihood-ratio test of isotropy rejects at
// the 3-sigma level. Why, and why A's frame: a tracked marker's orientation error is fixed to
// the marker. In the kitchen logs (articulation-logs/kitchen, revolute fit from the positions
// alone), the rotation residuals have sd 0.16 / 0.82 / 1.91 degrees about the principal axes in
// A's frame for M2U00389, the least about the marker's normal (A's z; 0.05-0.11 degrees in
// every log, doors and drawers alike, against 0.25-2.9 about the in-plane axes), and the
// least-noise direction is tighter in A's frame than in B's in 5 of the 7 doors. Most of it is
// systematic, not white: successive poses differ by only 0.07 / 0.25 / 0.27 degrees, and the
// in-plane components drift with the joint angle (by up to 4 degrees over M2U00389's turn), which
// turns the orientations about an axis 2.95 degrees from the normal of the positions' plane.
// Weighted isotropically, the orientations decide that door's axis (2.7 degrees off); with S
// they count mainly through the precise rotation about the normal and the positions decide the
// tilt (1.7 degrees). Simulated isotropic noise is left isotropic by the test.
// Per-pose squared residual s_i = |r_i|^2 (whitened, se3_residual.hpp) above which a pose is an
// outlier: the 99.9% quantile of chi^2 with the residual's size (6 values; 4 for planar).
double outlier_threshold(JointType type);

// What a pose the model does not explain adds to the BIC score: it is explained by its own 6
// free pose parameters, 6 ln(6N). (The chi^2 term is sum_i min(s_i, that).)
double outlier_cost(int num_poses);

struct JointFit {
  JointType type = JointType::rigid;
  Eigen::Vector3d axis_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_b = Eigen::Vector3d::Zero();
  double pitch = 0;          // helical: translation along lb per radian of joint angle
  RigidPose rest;            // rigid, prismatic: R0 (and t0 for rigid)
  // Per pose, in input order: joint angle (rad; revolute family, planar) and displacement
  // (prismatic, cylindrical: along the direction / axis; helical: h theta_i).
  std::vector<double> angles_rad, displacements;
  std::vector<double> rotation_residual_rad;  // |log(R_obs R_model^T)|
  std::vector<double> translation_residual;   // |t_obs - t_model|
  std::vector<double> squared_residual;       // s_i, whitened with `noise`
  std::vector<bool> outlier;                  // s_i > outlier_threshold(type)
  int num_outliers = 0;
  NoiseLevel noise;           // the noise the fit was weighted with (estimated or given)
  NoiseLevel noise_estimate;  // this model's own REML estimate from its inlier residuals (above)
  // Rotation, translation: effective degrees of freedom nu of the noise estimate (above), and
  // whether they suffice to estimate from (nu at least 3, and a tenth of the translation values
  // or 0.3 per pose for the rotation; the spherical model's free rotations leave the rotation
  // noise few when its lever arm is short).
  double noise_dof[2] = {0, 0};
  bool noise_estimable[2] = {false, false};
  // REML score test of the noise the fit was weighted with: z_a = (chi2_a - dof_a) / (2 sqrt(I_aa))
  // (about N(0, 1) when that noise is right; very negative: the residuals are too small for
  // it). Zero when the information was not evaluated. noise_dof and noise_score_z are those of
  // the last evaluation (the noise_estimate with `covariance`, else the last re-estimation).
  double noise_score_z[2] = {0, 0};
  // 1-sigma from the covariance at the optimum (inverse Fisher information of the inlier
  // residuals, per-pose joint variables marginalised): RMS angle error of the axis (deg) and
  // RMS displacement of the axis line perpendicular to itself at the reported centers.
  // Revolute family only (zero for the other types).
  // Residuals correlated in time (a tracker's drift) make them too small: with rho the lag-1
  // autocorrelation of the inliers' whitened rotation residuals over consecutive poses (the one
  // signed residual every model exposes), significant when rho sqrt(3 pairs) >= 3 (3 sigma
  // under independent residuals), they are multiplied by the AR(1) factor
  // sqrt((1 + rho) / (1 - rho)) (rho at most 0.99): the variance of a slowly varying
  // parameter's estimate under AR(1) noise.
  struct Uncertainty {
    double axis_a_deg = 0, axis_b_deg = 0, center_a = 0, center_b = 0;
  } uncertainty;
  double serial_correlation = 0;  // rho above (with `covariance`)
  double chi2 = 0;            // sum_i min(s_i, outlier_cost(N))
  int num_parameters = 0;
  double bic = 0;             // chi2 + k ln(6N)
};

struct JointFitOptions {
  // Start of the noise; when estimate_noise, re-estimated from the inlier residuals until it
  // changes by less than 1% (else used as given). Zero entries: the start's noise.
  NoiseLevel noise;
  bool estimate_noise = true;
  // With estimate_noise: also the direction dependence of the rotation noise (above); else the
  // noise's rotation_whitening_a is kept.
  bool estimate_rotation_shape = true;
  int max_noise_rounds = 8;
  bool robust = true;  // Cauchy loss during the fit, outliers dropped for the final solve
  // Evaluate the Fisher information at the optimum for noise_estimate, noise_estimable,
  // noise_dof, noise_score_z and uncertainty (else noise_estimate and uncertainty keep their
  // defaults, and the others tell the last re-estimation of `noise`, if any: a candidate only
  // scored by BIC needs none).
  bool covariance = true;
  // An iteration of the least-squares solve that lowers chi^2 by less than this ends it (a
  // candidate only scored by BIC needs less: model_selection.hpp).
  double chi2_tolerance = 0.01;
};

// What every fit starts from: the paper's closed-form revolute joint (paper_estimator.hpp)
// refitted on the poses left after dropping those whose rotation, then translation, residual
// exceeds 4 robust (median-based) sigmas, and the noise of its residuals (floored above 0).
struct JointFitStart {
  RevoluteJoint joint;
  std::vector<bool> active;
  NoiseLevel noise;
};
JointFitStart joint_fit_start(const std::vector<RigidPose>& poses_b_from_a);

// The maximum-likelihood fit of one joint type. Needs at least 3 poses with finite entries.
// `start` (from joint_fit_start on the same poses) saves recomputing it for several types.
JointFit fit_joint(JointType type, const std::vector<RigidPose>& poses_b_from_a,
                   const JointFitOptions& options = {}, const JointFitStart* start = nullptr);

// Refits with new options (typically a given noise), warm-started from `previous` (same type
// and poses).
JointFit refit_joint(const JointFit& previous, const std::vector<RigidPose>& poses_b_from_a,
                     const JointFitOptions& options);

}  // namespace jointscan
