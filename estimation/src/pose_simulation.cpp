#include "jointscan/estimation/pose_simulation.hpp"

#include <algorithm>
#include <cmath>

namespace jointscan {

Eigen::Vector3d random_unit_vector(std::mt19937_64& rng) {
  // Archimedes: z uniform in [-1, 1] and azimuth uniform give a uniform point on the sphere.
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double z = 2.0 * unit(rng) - 1.0;
  const double azimuth = 2.0 * M_PI * unit(rng);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return Eigen::Vector3d(r * std::cos(azimuth), r * std::sin(azimuth), z);
}

RevoluteJoint random_revolute_joint(std::mt19937_64& rng, double center_extent) {
  std::uniform_real_distribution<double> coord(-center_extent, center_extent);
  RevoluteJoint j;
  j.axis_a = random_unit_vector(rng);
  j.axis_b = random_unit_vector(rng);
  j.center_a = Eigen::Vector3d(coord(rng), coord(rng), coord(rng));
  j.center_b = Eigen::Vector3d(coord(rng), coord(rng), coord(rng));
  return j;
}

std::vector<RigidPose> revolute_poses(const RevoluteJoint& joint, const std::vector<double>& angles_rad) {
  const Eigen::Matrix3d R_zero = smallest_rotation(joint.axis_a, joint.axis_b);
  std::vector<RigidPose> poses;
  poses.reserve(angles_rad.size());
  for (double phi : angles_rad) {
    RigidPose p;
    p.R = rotation_about(joint.axis_b, phi) * R_zero;
    p.t = joint.center_b - p.R * joint.center_a;
    poses.push_back(p);
  }
  return poses;
}

RigidPose add_pose_noise(const RigidPose& pose, const PoseNoise& noise, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RigidPose noisy = pose;
  const double dt = noise.max_translation * unit(rng);
  noisy.t += dt * random_unit_vector(rng);
  const double dtheta = noise.max_rotation_deg * M_PI / 180.0 * unit(rng);
  noisy.R = rotation_about(random_unit_vector(rng), dtheta) * pose.R;
  return noisy;
}

}  // namespace jointscan
