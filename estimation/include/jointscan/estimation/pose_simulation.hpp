#pragma once
// Synthetic pose sequences of a revolute joint with the noise model of the paper's simulation
// (section 4.2, docs/estimator.md#the-monte-carlo-study). Shared by the Monte Carlo study and the tests.
#include <Eigen/Core>
#include <random>
#include <vector>

#include "jointscan/estimation/revolute_joint.hpp"
#include "jointscan/core/rotation.hpp"

namespace jointscan {

// The paper's noise: t_i += dt, |dt| uniform in [0, max_translation], uniformly random
// direction; R_i = R(l, dtheta) R_i, dtheta uniform in [0, max_rotation_deg] about a uniformly
// random axis l (applied in B's frame, on the left, as in the paper).
struct PoseNoise {
  double max_translation = 10.0;  // input length units (the paper: mm)
  double max_rotation_deg = 5.0;
};

// Uniformly random unit vector.
Eigen::Vector3d random_unit_vector(std::mt19937_64& rng);

// Random joint: la, lb uniform on the sphere; ca, cb uniform in the cube [-center_extent,
// center_extent]^3 around the part origins.
RevoluteJoint random_revolute_joint(std::mt19937_64& rng, double center_extent);

// Noise-free poses B_from_A of `joint` at the given joint angles (radians):
//   R(phi) = rotation_about(lb, phi) * R_zero, R_zero = smallest_rotation(la, lb) (so R la = lb),
//   t(phi) = cb - R(phi) ca  (equations (1) and (2)).
std::vector<RigidPose> revolute_poses(const RevoluteJoint& joint, const std::vector<double>& angles_rad);

// `pose` with the paper's noise added.
RigidPose add_pose_noise(const RigidPose& pose, const PoseNoise& noise, std::mt19937_64& rng);

}  // namespace jointscan
