#include "jointscan/estimation/model_selection.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "jointscan/core/parallel.hpp"

namespace jointscan {

bool joint_type_contains(JointType outer, JointType inner) {
  using T = JointType;
  if (outer == inner || inner == T::rigid) return true;
  switch (outer) {
    case T::helical: return inner == T::revolute;
    case T::cylindrical: return inner == T::prismatic || inner == T::revolute || inner == T::helical;
    case T::spherical: return inner == T::revolute;
    case T::planar: return inner == T::revolute || inner == T::prismatic;
    default: return false;
  }
}

double chi2_quantile_3sigma(int dof) {
  // Wilson-Hilferty: chi^2_k / k ~ (1 - a + z sqrt(a))^3, a = 2 / (9 k), at the normal quantile z.
  constexpr double z = 2.782;  // standard normal 99.73% quantile
  const double a = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

namespace {

// chi^2 tolerance of the solves whose fits are only scored (model_selection.hpp).
constexpr double kScoringChi2Tolerance = 0.1;

// |z| of the REML score test above which a maximal type rejects the shared noise.
constexpr double kNoiseRejection = 3.0;

// misfit(S) / L of model_selection.hpp for every candidate, on the inliers of `reference`.
std::vector<double> relative_misfits(const std::vector<JointFit>& candidates, const std::vector<RigidPose>& poses,
                                     const JointFit& reference) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int m = 0;
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!reference.outlier[i]) mean += poses[i].t, ++m;
  // No motion of A's origin to compare with: no type's misfit is negligible.
  std::vector<double> misfit(candidates.size(), std::numeric_limits<double>::infinity());
  if (m == 0) return misfit;
  mean /= m;
  double spread2 = 0;
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!reference.outlier[i]) spread2 += (poses[i].t - mean).squaredNorm() / m;
  if (!(spread2 > 0)) return misfit;
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    double t2 = 0, r2 = 0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (reference.outlier[i]) continue;
      t2 += std::pow(candidates[k].translation_residual[i], 2) / m;
      r2 += std::pow(candidates[k].rotation_residual_rad[i], 2) / m;
    }
    misfit[k] = std::sqrt(t2 / spread2 + r2);
  }
  return misfit;
}

}  // namespace

JointSelection select_joint_type(const std::vector<RigidPose>& poses,
                                 const JointSelectionOptions& options) {
  const JointFitStart start = joint_fit_start(poses);
  const int n = static_cast<int>(poses.size());
  JointSelection selection;
  const bool noise_given = options.noise.rotation_rad > 0 && options.noise.translation > 0;
  // Own-noise fits of the types no other candidate contains (two rounds: only their noise
  // estimates are used).
  std::vector<JointFit> own(options.types.size());
  std::vector<bool> has_own(options.types.size(), false);
  if (noise_given) {
    selection.noise = options.noise;
  } else {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    NoiseLevel shared{kInf, kInf};
    JointFitOptions own_options;
    own_options.max_noise_rounds = 2;
    own_options.covariance = false;  // the estimate is the noise of the last round
    own_options.estimate_rotation_shape = false;  // isotropic shared noise (model_selection.hpp)
    const int num_types = static_cast<int>(options.types.size());
    for (int k = 0; k < num_types; ++k) {
      const JointType type = options.types[k];
      has_own[k] = std::none_of(options.types.begin(), options.types.end(), [&](JointType other) {
        return other != type && joint_type_contains(other, type);
      });
    }
    parallel_for(num_types, options.threads, [&](int k) {
      if (has_own[k]) own[k] = fit_joint(options.types[k], poses, own_options, &start);
    });
    for (int k = 0; k < num_types; ++k) {
      const JointFit& f = own[k];
      if (!has_own[k] || 2 * f.num_outliers > n) continue;
      if (f.noise_estimable[0]) shared.rotation_rad = std::min(shared.rotation_rad, f.noise.rotation_rad);
      if (f.noise_estimable[1]) shared.translation = std::min(shared.translation, f.noise.translation);
    }
    if (!(shared.rotation_rad < kInf)) shared.rotation_rad = start.noise.rotation_rad;
    if (!(shared.translation < kInf)) shared.translation = start.noise.translation;
    selection.noise = shared;
  }
  // Candidates are scored without their covariance; the winner's is computed at the end.
  JointFitOptions scored;
  scored.noise = selection.noise;
  scored.estimate_noise = false;
  scored.covariance = false;
  scored.chi2_tolerance = kScoringChi2Tolerance;
  selection.candidates.resize(options.types.size());
  // A maximal type whose own estimate had too few dof tests the shared noise instead (REML
  // score at it, noise_score_z): its information is evaluated.
  const auto needs_test = [&](int k) {
    return has_own[k] && 2 * own[k].num_outliers <= n && !(own[k].noise_estimable[0] && own[k].noise_estimable[1]);
  };
  const auto fit_candidates = [&]() {
    parallel_for(static_cast<int>(options.types.size()), options.threads, [&](int k) {
      JointFitOptions o = scored;
      o.covariance = needs_test(k);
      selection.candidates[k] = has_own[k] ? refit_joint(own[k], poses, o)
                                           : fit_joint(options.types[k], poses, o, &start);
    });
  };
  fit_candidates();
  // A part of the shared noise that such a type's residuals reject as too large (z < -3) takes
  // that type's own estimate instead; the types that gave the rejected value (or more) do not
  // hold the motion, nor does any type they contain (model_selection.hpp).
  selection.rejected.assign(options.types.size(), false);
  if (!noise_given) {
    bool changed = false;
    for (std::size_t j = 0; j < options.types.size(); ++j) {
      if (!needs_test(static_cast<int>(j))) continue;
      const JointFit& c = selection.candidates[j];
      for (int part = 0; part < 2; ++part) {
        const auto value = [part](const NoiseLevel& e) { return part == 0 ? e.rotation_rad : e.translation; };
        double& shared = part == 0 ? selection.noise.rotation_rad : selection.noise.translation;
        const double own_estimate = value(own[j].noise);
        if (own[j].noise_estimable[part] || !(c.noise_score_z[part] < -kNoiseRejection) || !(own_estimate < shared))
          continue;
        for (std::size_t k = 0; k < options.types.size(); ++k) {
          if (k == j || !has_own[k] || !own[k].noise_estimable[part] || value(own[k].noise) < shared) continue;
          for (std::size_t inner = 0; inner < options.types.size(); ++inner)
            if (joint_type_contains(options.types[k], options.types[inner])) selection.rejected[inner] = true;
        }
        shared = own_estimate;
        changed = true;
      }
    }
    if (changed) {
      scored.noise = selection.noise;
      fit_candidates();
    }
  }
  const auto allowed = [&](std::size_t k) { return !selection.rejected[k]; };
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < selection.candidates.size(); ++k)
    if (allowed(k) && selection.candidates[k].bic < best) {
      best = selection.candidates[k].bic;
      selection.bic_winner = static_cast<int>(k);
    }
  // Extra freedoms must be significant (model_selection.hpp): the best nested simpler type
  // whose chi^2 the winner does not beat by the 3-sigma quantile.
  selection.winner = selection.bic_winner;
  for (bool simplified = true; simplified;) {
    simplified = false;
    const JointFit& w = selection.candidates[selection.winner];
    int best_nested = -1;
    for (std::size_t k = 0; k < selection.candidates.size(); ++k) {
      const JointFit& c = selection.candidates[k];
      if (!allowed(k) || c.num_parameters >= w.num_parameters || !joint_type_contains(w.type, c.type)) continue;
      if (c.chi2 - w.chi2 >= chi2_quantile_3sigma(w.num_parameters - c.num_parameters)) continue;
      if (best_nested < 0 || c.bic < selection.candidates[best_nested].bic) best_nested = static_cast<int>(k);
    }
    if (best_nested >= 0) selection.winner = best_nested, simplified = true;
  }
  // Then the simplest type with a physically negligible misfit, if simpler still.
  selection.relative_misfit = relative_misfits(selection.candidates, poses, selection.candidates[selection.bic_winner]);
  for (std::size_t k = 0; k < selection.candidates.size(); ++k)
    if (allowed(k) && selection.relative_misfit[k] <= kNegligibleMisfit &&
        selection.candidates[k].num_parameters < selection.candidates[selection.winner].num_parameters)
      selection.winner = static_cast<int>(k);
  // The winner is refitted as fit_joint() fits it alone: with its own noise estimate unless the
  // noise is given (a type chosen for a negligible misfit takes that misfit as noise, so its
  // outliers are the poses it does not explain), and with its covariance.
  scored.estimate_noise = !noise_given;
  scored.covariance = true;
  scored.chi2_tolerance = JointFitOptions{}.chi2_tolerance;
  selection.selected = refit_joint(selection.candidates[selection.winner], poses, scored);
  return selection;
}

}  // namespace jointscan
