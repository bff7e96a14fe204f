#pragma once
// The robust ICP's residual derivatives (robust_icp.cpp, solve_step) in a twist (rotation vector
// omega, translation dt) applied on the left of the current pose, p' -> exp(omega) p' + dt, at
// the moved source point p'. Internal to the registration library; a header of its own so that
// tests/test_gradients.cpp checks them against finite differences.
#include <Eigen/Core>

namespace jointscan::registration {

// Point-to-plane: r = n.(p' - q), dr/d(omega, dt) = [p' x n; n].
inline Eigen::Matrix<double, 6, 1> point_to_plane_jacobian(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  Eigen::Matrix<double, 6, 1> J;
  J << p.cross(n), n;
  return J;
}

// Point-to-point: e = p' - q, de/d(omega, dt) = [-[p']x, I].
inline Eigen::Matrix<double, 3, 6> point_to_point_jacobian(const Eigen::Vector3d& p) {
  Eigen::Matrix<double, 3, 6> J;
  J << -(Eigen::Matrix3d() << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0).finished(),
      Eigen::Matrix3d::Identity();
  return J;
}

}  // namespace jointscan::registration
