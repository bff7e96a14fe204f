#pragma once
// A revolute joint between two rigid parts A and B, in the notation of docs/estimator.md#setting-and-notation.
// Observation i is the pose of A seen from B, q_i = (R_i, t_i): p_B = R_i p_A + t_i.
// For the true joint, for all i:  (1) lb = R_i la   and   (2) cb = R_i ca + t_i.
#include <Eigen/Core>

namespace jointscan {

struct RevoluteJoint {
  Eigen::Vector3d axis_a = Eigen::Vector3d::UnitZ();    // la: unit axis direction, A's frame
  Eigen::Vector3d axis_b = Eigen::Vector3d::UnitZ();    // lb: unit axis direction, B's frame
  Eigen::Vector3d center_a = Eigen::Vector3d::Zero();   // ca: a point on the axis, A's frame
  Eigen::Vector3d center_b = Eigen::Vector3d::Zero();   // cb: a point on the axis, B's frame
};

}  // namespace jointscan
