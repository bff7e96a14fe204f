#pragma once
// Synthetic pose sequences of every joint type of joint_models.hpp, for the Monte Carlo study
// (`montecarlo --joint`, `--classify`) and the tests.
//
// The joint moves a joint frame J(q) about / along its z axis; the pose B_from_A is
//   T_B * J(q) * T_A^-1,
// T_B, T_A the joint frame in B and in A: uniformly random rotations, origins at distance
// center_offset in uniformly random directions. Joint variables per pose, for a rotation range
// Theta and a travel L (a translation range):
//   rigid        nothing                      prismatic   d uniform in [0, L] along z
//   revolute     theta uniform in [phi0, phi0 + Theta], phi0 uniform in [0, 360)
//   helical      theta as revolute, d = pitch theta (pitch = L / Theta: the travel over the range)
//   cylindrical  theta as revolute, d uniform in [0, L] independently
//   spherical    rotation vector uniform in the cube [-Theta/2, Theta/2]^3
//   planar       theta as revolute about z, (x, y) uniform in [0, L]^2 in the plane z = 0
// Noise: the paper's (pose_simulation.hpp) or Gaussian (se3_residual.hpp), and optionally a
// fraction of the poses replaced by random poses (uniform rotation, translation uniform in the
// bounding box of the sequence's true translations grown by center_offset each way).
#include <random>
#include <vector>

#include "jointscan/estimation/joint_models.hpp"
#include "jointscan/estimation/pose_simulation.hpp"
#include "jointscan/estimation/revolute_joint.hpp"

namespace jointscan {

struct JointSimulation {
  JointType type = JointType::revolute;
  int samples = 50;
  double range_deg = 90;
  double travel = 50;          // input units (the protocol's mm)
  double center_offset = 200;  // distance of the joint frame's origin from each part's origin
  bool gaussian_noise = true;
  NoiseLevel gaussian{M_PI / 180.0, 1.0};
  PoseNoise paper_noise;       // when !gaussian_noise
  double outlier_fraction = 0;
};

struct SimulatedJoint {
  JointType type = JointType::revolute;
  // The joint frame's z axis and origin in A's and B's frames: the axis / direction / normal
  // and the center of the joint types that have them.
  RevoluteJoint frame;
  std::vector<double> angles_rad;  // revolute family and planar: true joint angles
  std::vector<RigidPose> poses;    // noisy B_from_A
  std::vector<bool> outlier;       // poses replaced by random ones
};

SimulatedJoint simulate_joint(const JointSimulation& simulation, std::mt19937_64& rng);

// Gaussian pose noise of se3_residual.hpp added to `pose`.
RigidPose add_gaussian_pose_noise(const RigidPose& pose, const NoiseLevel& noise, std::mt19937_64& rng);

}  // namespace jointscan
