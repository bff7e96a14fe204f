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

// The state of one selection (model_selection.hpp): the candidates' common start, the own-noise
// fits of the maximal types, the options the candidates are scored with, and the result.
class TypeSelector {
 public:
  TypeSelector(const std::vector<RigidPose>& poses, const JointSelectionOptions& options)
      : poses_(poses),
        options_(options),
        start_(joint_fit_start(poses)),
        n_(static_cast<int>(poses.size())),
        noise_given_(options.noise.rotation_rad > 0 && options.noise.translation > 0),
        own_(options.types.size()),
        has_own_(options.types.size(), false) {}

  JointSelection select() {
    if (noise_given_) {
      selection_.noise = options_.noise;
    } else {
      estimate_shared_noise();
    }
    // Candidates are scored without their covariance; the winner's is computed at the end.
    scored_.noise = selection_.noise;
    scored_.estimate_noise = false;
    scored_.covariance = false;
    scored_.chi2_tolerance = kScoringChi2Tolerance;
    selection_.candidates.resize(options_.types.size());
    fit_candidates();
    selection_.rejected.assign(options_.types.size(), false);
    if (!noise_given_ && replace_rejected_shared_noise()) {
      scored_.noise = selection_.noise;
      fit_candidates();
    }
    choose_lowest_bic();
    selection_.winner = selection_.bic_winner;
    prefer_significant_freedoms();
    prefer_negligible_misfit();
    refit_winner();
    return selection_;
  }

 private:
  // Own-noise fits of the types no other candidate contains (two rounds: only their noise
  // estimates are used), and the shared noise from them.
  void estimate_shared_noise() {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    NoiseLevel shared{kInf, kInf};
    JointFitOptions own_options;
    own_options.max_noise_rounds = 2;
    own_options.covariance = false;  // the estimate is the noise of the last round
    own_options.estimate_rotation_shape = false;  // isotropic shared noise (model_selection.hpp)
    const int num_types = static_cast<int>(options_.types.size());
    for (int k = 0; k < num_types; ++k) {
      const JointType type = options_.types[k];
      has_own_[k] = std::none_of(options_.types.begin(), options_.types.end(), [&](JointType other) {
        return other != type && joint_type_contains(other, type);
      });
    }
    parallel_for(num_types, options_.threads, [&](int k) {
      if (has_own_[k]) own_[k] = fit_joint(options_.types[k], poses_, own_options, &start_);
    });
    for (int k = 0; k < num_types; ++k) {
      const JointFit& f = own_[k];
      if (!has_own_[k] || 2 * f.num_outliers > n_) continue;
      if (f.noise_estimable[0]) shared.rotation_rad = std::min(shared.rotation_rad, f.noise.rotation_rad);
      if (f.noise_estimable[1]) shared.translation = std::min(shared.translation, f.noise.translation);
    }
    if (!(shared.rotation_rad < kInf)) shared.rotation_rad = start_.noise.rotation_rad;
    if (!(shared.translation < kInf)) shared.translation = start_.noise.translation;
    selection_.noise = shared;
  }

  // A maximal type whose own estimate had too few dof tests the shared noise instead (REML
  // score at it, noise_score_z): its information is evaluated.
  bool needs_test(int k) const {
    return has_own_[k] && 2 * own_[k].num_outliers <= n_ &&
           !(own_[k].noise_estimable[0] && own_[k].noise_estimable[1]);
  }

  void fit_candidates() {
    parallel_for(static_cast<int>(options_.types.size()), options_.threads, [&](int k) {
      JointFitOptions o = scored_;
      o.covariance = needs_test(k);
      selection_.candidates[k] = has_own_[k] ? refit_joint(own_[k], poses_, o)
                                             : fit_joint(options_.types[k], poses_, o, &start_);
    });
  }

  // A part of the shared noise that such a type's residuals reject as too large (z < -3) takes
  // that type's own estimate instead; the types that gave the rejected value (or more) do not
  // hold the motion, nor does any type they contain (model_selection.hpp). Returns whether a
  // part changed.
  bool replace_rejected_shared_noise() {
    bool changed = false;
    for (std::size_t j = 0; j < options_.types.size(); ++j) {
      if (!needs_test(static_cast<int>(j))) continue;
      const JointFit& c = selection_.candidates[j];
      for (int part = 0; part < 2; ++part) {
        const auto value = [part](const NoiseLevel& e) { return part == 0 ? e.rotation_rad : e.translation; };
        double& shared = part == 0 ? selection_.noise.rotation_rad : selection_.noise.translation;
        const double own_estimate = value(own_[j].noise);
        if (own_[j].noise_estimable[part] || !(c.noise_score_z[part] < -kNoiseRejection) || !(own_estimate < shared))
          continue;
        for (std::size_t k = 0; k < options_.types.size(); ++k) {
          if (k == j || !has_own_[k] || !own_[k].noise_estimable[part] || value(own_[k].noise) < shared) continue;
          for (std::size_t inner = 0; inner < options_.types.size(); ++inner)
            if (joint_type_contains(options_.types[k], options_.types[inner])) selection_.rejected[inner] = true;
        }
        shared = own_estimate;
        changed = true;
      }
    }
    return changed;
  }

  bool allowed(std::size_t k) const { return !selection_.rejected[k]; }

  void choose_lowest_bic() {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < selection_.candidates.size(); ++k)
      if (allowed(k) && selection_.candidates[k].bic < best) {
        best = selection_.candidates[k].bic;
        selection_.bic_winner = static_cast<int>(k);
      }
  }

  // Extra freedoms must be significant (model_selection.hpp): the best nested simpler type
  // whose chi^2 the winner does not beat by the 3-sigma quantile.
  void prefer_significant_freedoms() {
    for (bool simplified = true; simplified;) {
      simplified = false;
      const JointFit& w = selection_.candidates[selection_.winner];
      int best_nested = -1;
      for (std::size_t k = 0; k < selection_.candidates.size(); ++k) {
        const JointFit& c = selection_.candidates[k];
        if (!allowed(k) || c.num_parameters >= w.num_parameters || !joint_type_contains(w.type, c.type)) continue;
        if (c.chi2 - w.chi2 >= chi2_quantile_3sigma(w.num_parameters - c.num_parameters)) continue;
        if (best_nested < 0 || c.bic < selection_.candidates[best_nested].bic) best_nested = static_cast<int>(k);
      }
      if (best_nested >= 0) selection_.winner = best_nested, simplified = true;
    }
  }

  // Then the simplest type with a physically negligible misfit, if simpler still.
  void prefer_negligible_misfit() {
    selection_.relative_misfit =
        relative_misfits(selection_.candidates, poses_, selection_.candidates[selection_.bic_winner]);
    for (std::size_t k = 0; k < selection_.candidates.size(); ++k)
      if (allowed(k) && selection_.relative_misfit[k] <= kNegligibleMisfit &&
          selection_.candidates[k].num_parameters < selection_.candidates[selection_.winner].num_parameters)
        selection_.winner = static_cast<int>(k);
  }

  // The winner is refitted as fit_joint() fits it alone: with its own noise estimate unless the
  // noise is given (a type chosen for a negligible misfit takes that misfit as noise, so its
  // outliers are the poses it does not explain), and with its covariance.
  void refit_winner() {
    scored_.estimate_noise = !noise_given_;
    scored_.covariance = true;
    scored_.chi2_tolerance = JointFitOptions{}.chi2_tolerance;
    selection_.selected = refit_joint(selection_.candidates[selection_.winner], poses_, scored_);
  }

  const std::vector<RigidPose>& poses_;
  const JointSelectionOptions& options_;
  const JointFitStart start_;
  const int n_;
  const bool noise_given_;
  std::vector<JointFit> own_;  // own-noise fits, where has_own_
  std::vector<bool> has_own_;  // the type is maximal: no other candidate contains it
  JointFitOptions scored_;     // the options the candidates are fitted with
  JointSelection selection_;
};

}  // namespace

JointSelection select_joint_type(const std::vector<RigidPose>& poses,
                                 const JointSelectionOptions& options) {
  return TypeSelector(poses, options).select();
}

}  // namespace jointscan
