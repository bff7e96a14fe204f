#include "jointscan/estimation/joint_simulation.hpp"

#include <cmath>

#include "jointscan/core/rotation.hpp"

namespace jointscan {
namespace {

Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  // A uniformly random unit quaternion (normalised 4-D Gaussian) is a uniform rotation.
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized().toRotationMatrix();
}

}  // namespace

RigidPose add_gaussian_pose_noise(const RigidPose& pose, const NoiseLevel& noise, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d w = noise.rotation_rad * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  RigidPose noisy = pose;
  if (w.norm() > 0) noisy.R = rotation_about(w.normalized(), w.norm()) * pose.R;
  noisy.t += noise.translation * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  return noisy;
}

SimulatedJoint simulate_joint(const JointSimulation& sim, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  SimulatedJoint out;
  out.type = sim.type;
  RigidPose T_b, T_a;  // joint frame in B and in A
  T_b.R = random_rotation(rng);
  T_a.R = random_rotation(rng);
  T_b.t = sim.center_offset * random_unit_vector(rng);
  T_a.t = sim.center_offset * random_unit_vector(rng);
  out.frame = RevoluteJoint{T_a.R.col(2), T_b.R.col(2), T_a.t, T_b.t};

  const double range = sim.range_deg * M_PI / 180.0;
  const double phi0 = 2.0 * M_PI * unit(rng);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  std::vector<RigidPose> truth;
  for (int k = 0; k < sim.samples; ++k) {
    RigidPose J;  // joint frame motion
    const double theta = phi0 + range * unit(rng);
    switch (sim.type) {
      case JointType::rigid: break;
      case JointType::prismatic: J.t = sim.travel * unit(rng) * z; break;
      case JointType::revolute: J.R = rotation_about(z, theta); break;
      case JointType::helical:
        J.R = rotation_about(z, theta);
        J.t = (range > 0 ? sim.travel / range : 0.0) * (theta - phi0) * z;
        break;
      case JointType::cylindrical:
        J.R = rotation_about(z, theta);
        J.t = sim.travel * unit(rng) * z;
        break;
      case JointType::spherical: {
        const Eigen::Vector3d w = range * Eigen::Vector3d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
        if (w.norm() > 0) J.R = rotation_about(w.normalized(), w.norm());
        break;
      }
      case JointType::planar:
        J.R = rotation_about(z, theta);
        J.t = Eigen::Vector3d(sim.travel * unit(rng), sim.travel * unit(rng), 0.0);
        break;
    }
    if (sim.type != JointType::rigid && sim.type != JointType::prismatic && sim.type != JointType::spherical)
      out.angles_rad.push_back(theta);
    // B_from_A = T_b J T_a^-1.
    RigidPose p;
    p.R = T_b.R * J.R * T_a.R.transpose();
    p.t = T_b.R * (J.R * (-T_a.R.transpose() * T_a.t) + J.t) + T_b.t;
    truth.push_back(p);
  }
  Eigen::Vector3d lo = truth.front().t, hi = truth.front().t;
  for (const auto& p : truth) lo = lo.cwiseMin(p.t), hi = hi.cwiseMax(p.t);
  lo.array() -= sim.center_offset;
  hi.array() += sim.center_offset;
  out.outlier.assign(sim.samples, false);
  for (int k = 0; k < sim.samples; ++k) {
    RigidPose p = sim.gaussian_noise ? add_gaussian_pose_noise(truth[k], sim.gaussian, rng)
                                     : add_pose_noise(truth[k], sim.paper_noise, rng);
    if (unit(rng) < sim.outlier_fraction) {
      out.outlier[k] = true;
      p.R = random_rotation(rng);
      for (int c = 0; c < 3; ++c) p.t[c] = lo[c] + (hi[c] - lo[c]) * unit(rng);
    }
    out.poses.push_back(p);
  }
  return out;
}

}  // namespace jointscan
