#include "jointscan/estimation/model_selection.hpp"

#include <algorithm>
#include <limits>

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

JointSelection select_joint_type(const std::vector<RigidPose>& poses,
                                 const JointSelectionOptions& options) {
  const JointFitStart start = joint_fit_start(poses);
  const int n = static_cast<int>(poses.size());
  JointSelection selection;
  const bool noise_given = options.noise.rotation_rad > 0 && options.noise.translation > 0;
  // Own-noise fits of the types no other candidate contains.
  std::vector<JointFit> own(options.types.size());
  std::vector<bool> has_own(options.types.size(), false);
  if (noise_given) {
    selection.noise = options.noise;
  } else {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    NoiseLevel shared{kInf, kInf};
    JointFitOptions own_options;
    own_options.max_noise_rounds = 3;  // only the noise estimate is used
    for (std::size_t k = 0; k < options.types.size(); ++k) {
      const JointType type = options.types[k];
      const bool maximal = std::none_of(options.types.begin(), options.types.end(), [&](JointType other) {
        return other != type && joint_type_contains(other, type);
      });
      if (!maximal) continue;
      own[k] = fit_joint(type, poses, own_options, &start);
      has_own[k] = true;
      const JointFit& f = own[k];
      if (2 * f.num_outliers > n) continue;
      if (f.noise_estimable[0]) shared.rotation_rad = std::min(shared.rotation_rad, f.noise_estimate.rotation_rad);
      if (f.noise_estimable[1]) shared.translation = std::min(shared.translation, f.noise_estimate.translation);
    }
    if (!(shared.rotation_rad < kInf)) shared.rotation_rad = start.noise.rotation_rad;
    if (!(shared.translation < kInf)) shared.translation = start.noise.translation;
    selection.noise = shared;
  }
  JointFitOptions scored;
  scored.noise = selection.noise;
  scored.estimate_noise = false;
  for (std::size_t k = 0; k < options.types.size(); ++k)
    selection.candidates.push_back(has_own[k] ? refit_joint(own[k], poses, scored)
                                              : fit_joint(options.types[k], poses, scored, &start));
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < selection.candidates.size(); ++k)
    if (selection.candidates[k].bic < best) {
      best = selection.candidates[k].bic;
      selection.winner = static_cast<int>(k);
    }
  return selection;
}

}  // namespace jointscan
