#pragma once
// Joint-type selection by BIC over the maximum-likelihood fits of joint_models.hpp.
//
// All candidates are scored against one noise level, since a likelihood comparison needs the
// same noise for every model. The noise is estimated by the types that contain every other
// candidate (cylindrical contains rigid, prismatic, revolute, helical; spherical and planar
// contain revolute and rigid, planar also prismatic): each is fitted with its own REML noise
// estimate (joint_models.hpp), and the shared noise is, per part (rotation, translation), the
// smallest estimate among those that can estimate it (enough effective dof, noise_estimable)
// and explain at least half of the poses (a type that does not hold the motion inflates its
// estimate with its misfit; one that contains the true type estimates the noise without bias).
// The shared noise is isotropic (JointFitOptions::estimate_rotation_shape off): the direction
// dependence of the rotation noise (joint_models.hpp) is estimated by the winner's final refit
// only. A type that does not hold the motion leaves a structured misfit that a shape would
// absorb: with the shape of the maximal types in the shared noise, 19 of 200 simulated ball
// joints (30 degrees, 50 poses, 1 degree / 1 mm) were taken for revolute ones.
// A maximal type that cannot estimate a part still tests it: fitted with the shared noise, its
// REML score statistic (noise_score_z) must not reject it as too large,
//   z_a = (chi2_a - dof_a) / (2 sqrt(I_aa)) >= -3;
// else that type's own estimate replaces the part (if smaller). This is the spherical joint with
// a short lever arm: its free rotations absorb the rotation residuals (nu_r ~ 0.1 for 50 poses
// at a 10 mm lever arm, 1 degree, 1 mm: through that lever arm the translations measure a
// rotation to 5.7 degrees only, so the observed rotations fix the model's almost alone), so
// only cylindrical and planar estimate sigma_r; they do not
// hold a ball joint's motion and report several degrees, which lets a revolute joint explain
// the rotations as noise (78% correct before this test). At that inflated sigma_r the spherical
// fit's rotation residuals are far too small (z from -5.5 to -3.4 over 100 such sequences,
// against -1.9 to 1.1 when it fits a revolute motion with sigma_r right). If a part changed,
// the candidates are fitted again. The types whose own estimate was rejected (it is the
// smallest of the precise ones, or larger) do not hold the motion, and neither does any type
// they contain: had the motion been one of those, the rejected type would have contained it and
// estimated the noise without bias. They are scored but cannot win (`rejected`). (Rejection
// rather than the replaced noise alone decides, because the REML estimate of a part with so
// few effective dof is poor: for a ball joint at 10 mm it spreads from 0 to 4.5 degrees for 1
// degree of true noise, and at its upper end a revolute joint explains the rotations as noise.)
// Every candidate is then fitted with the shared noise and scored
//   BIC = sum_i min(s_i, outlier_cost(N)) + k ln(6N)
// (s_i the whitened squared residual of pose i, an unexplained pose costs its own 6 free pose
// parameters, k of joint_models.hpp, 6N scalar observations).
//
// The lowest BIC, W, wins only if its extra freedoms are both significant and physically
// non-negligible:
// 1. Significant: against every type S nested in W (joint_type_contains) with fewer
//    parameters, the likelihood-ratio statistic must reach the 3-sigma level,
//      chi2(S) - chi2(W) >= q_0.9973(chi^2 with k_W - k_S dof)   (Wilson-Hilferty);
//    else the lowest-BIC such S replaces W (repeated). For one extra parameter (the pitch of
//    helical over revolute) this asks chi^2 to drop by 9 rather than BIC's ln 6N (5.7 at
//    N = 50, where BIC alone takes a revolute joint for helical 1.7% of the time); for the
//    types that add per-pose freedoms BIC's penalty is the stricter one and this changes
//    nothing.
// 2. Non-negligible: if a type with fewer parameters already explains the motion to a
//    physically negligible misfit, the simplest such type wins. BIC's evidence assumes N
//    independent residuals; a real tracker's noise is heavy-tailed and correlated in time (and
//    real mechanisms droop and wobble), so a small systematic deviation, e.g. a few millimetres
//    of drift along a door's axis or a drawer tilting by 2 degrees, buys a chi^2 gain that BIC
//    and the test above take for a pitch or a rotation. The misfit of candidate S is measured
//    on the poses the BIC winner W counts as inliers (I, so that S cannot shed poses it fails
//    to explain) as the RMS displacement of the points of a body the size of the motion,
//   misfit(S) = sqrt( mean_{i in I} |t_res_i|^2 + L^2 mean_{i in I} |rot_res_i|^2 ),
//   L = sqrt( mean_{i in I} |t_i - mean t|^2 )      (spread of A's origin in B: the motion's size)
// (a rotation error e, in radians, moves a point at distance L by e L), and S is adequate when
//   misfit(S) <= kNegligibleMisfit L,   kNegligibleMisfit = 0.05.
// The winner is the adequate type with the fewest parameters k if it has fewer than the type
// left by 1. The 5% tolerance sits between what the real kitchen logs leave (0.8-2.8% of the
// motion for the revolute fit of a door, 1.3-1.7% for the prismatic fit of a drawer, against
// 35-65% for a prismatic fit of a door) and what a wrong simpler type leaves on the simulated
// sequences of the type-selection study (30 degrees, 50 mm, 50 poses, 1 degree / 1 mm: 8.6%
// and more for a revolute fit of a helical motion whose travel is small beside a 200 mm lever
// arm, 14% and more for every other pair). It only ever simplifies: when the motion is at the
// noise level (misfit of the right type comparable with L), no type is adequate and BIC
// decides alone.
//
// The candidates' fits, only scored, end their solves when an iteration lowers chi^2 by less
// than 0.1 (JointFitOptions::chi2_tolerance; fit_joint() alone: 0.01): far below what decides
// here (BIC's ln 6N >= 4 per parameter, the 3-sigma quantile 9.1), and it stops the slow,
// linearly converging Gauss-Newton tail of a type fitted to a motion it does not hold
// (successive decreases shrink by a factor of about 0.45 there). The own-noise fits keep 0.01:
// a weakly determined noise estimate (the ball joint's above) follows their last digits.
// The winner is finally refitted as fit_joint() fits it alone: with its own noise estimate
// unless the noise is given (a type chosen for a negligible misfit takes that misfit as
// noise, so that its outliers are the poses it does not explain), and with its covariance.
#include <vector>

#include "jointscan/estimation/joint_models.hpp"

namespace jointscan {

// Whether every motion of `inner` is a motion of `outer` (the nesting above; reflexive).
bool joint_type_contains(JointType outer, JointType inner);

struct JointSelectionOptions {
  std::vector<JointType> types{kAllJointTypes.begin(), kAllJointTypes.end()};
  // Known sensor noise (both entries > 0): used as the shared noise instead of estimating it.
  NoiseLevel noise;
  // Candidates fitted in parallel (0: all cores); the result does not depend on it.
  int threads = 0;
};

// The 99.73% (one-sided 3-sigma) quantile of chi^2 with `dof` degrees of freedom, by the
// Wilson-Hilferty cube-root approximation (9.1 for 1 dof against 9.0 exact).
double chi2_quantile_3sigma(int dof);

// Fraction of the motion's size below which a simpler type's misfit is negligible (above).
inline constexpr double kNegligibleMisfit = 0.05;

struct JointSelection {
  std::vector<JointFit> candidates;  // in options.types order, scored with `noise`
  // misfit(S) / L of each candidate (above), on the BIC winner's inliers; infinite when L = 0.
  std::vector<double> relative_misfit;
  // Per candidate: it does not hold the motion by the noise test above (it cannot win).
  std::vector<bool> rejected;
  int bic_winner = -1;               // index of the lowest BIC (among those not rejected)
  int winner = -1;                   // index into candidates: the selected type (above), fitted
                                     // with its covariance (the others without)
  NoiseLevel noise;                  // the shared noise
  JointFit selected;                 // candidates[winner] refitted with its own noise (above)
  const JointFit& best() const { return selected; }
};

// Needs at least 3 poses with finite entries and a non-empty type list.
JointSelection select_joint_type(const std::vector<RigidPose>& poses_b_from_a,
                                 const JointSelectionOptions& options = {});

}  // namespace jointscan
