#pragma once
// Joint-type selection by BIC over the maximum-likelihood fits of joint_models.hpp.
//
// All candidates are scored against one noise level, since a likelihood comparison needs the
// same noise for every model. The noise is estimated by the types that contain every other
// candidate (cylindrical contains rigid, prismatic, revolute, helical; spherical and planar
// contain revolute and rigid, planar also prismatic): each is fitted with its own unbiased noise
// estimate, and the shared noise is, per part (rotation, translation), the smallest estimate
// among those that can estimate it (enough residual dof) and explain at least half of the
// poses (a type that does not hold the motion inflates its estimate with its misfit; one that
// contains the true type estimates the noise without bias). Every candidate is then fitted
// with that noise and scored
//   BIC = sum_i min(s_i, outlier_cost(N)) + k ln(6N)
// (s_i the whitened squared residual of pose i, an unexplained pose costs its own 6 free pose
// parameters, k of joint_models.hpp, 6N scalar observations). The lowest BIC wins.
#include <vector>

#include "jointscan/estimation/joint_models.hpp"

namespace jointscan {

// Whether every motion of `inner` is a motion of `outer` (the nesting above; reflexive).
bool joint_type_contains(JointType outer, JointType inner);

struct JointSelectionOptions {
  std::vector<JointType> types{kAllJointTypes.begin(), kAllJointTypes.end()};
  // Known sensor noise (both entries > 0): used as the shared noise instead of estimating it.
  NoiseLevel noise;
};

struct JointSelection {
  std::vector<JointFit> candidates;  // in options.types order, scored with `noise`
  int winner = -1;                   // index into candidates
  NoiseLevel noise;                  // the shared noise
  const JointFit& best() const { return candidates.at(winner); }
};

// Needs at least 3 poses with finite entries and a non-empty type list.
JointSelection select_joint_type(const std::vector<RigidPose>& poses_b_from_a,
                                 const JointSelectionOptions& options = {});

}  // namespace jointscan
