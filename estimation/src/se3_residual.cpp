#include "jointscan/estimation/se3_residual.hpp"

#include <cmath>

namespace jointscan {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Vector3d so3_log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& v) {
  const double a = v.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity() + skew(v);
  return Eigen::AngleAxisd(a, v / a).toRotationMatrix();
}

Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& v) {
  const double a2 = v.squaredNorm(), a = std::sqrt(a2);
  const Eigen::Matrix3d S = skew(v);
  // Series below 1e-4 rad: 1/2 - a^2/24 and 1/6 - a^2/120, exact to double precision there.
  const double c1 = a < 1e-4 ? 0.5 - a2 / 24 : (1 - std::cos(a)) / a2;
  const double c2 = a < 1e-4 ? 1.0 / 6 - a2 / 120 : (a - std::sin(a)) / (a2 * a);
  return Eigen::Matrix3d::Identity() - c1 * S + c2 * S * S;
}

Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& v) {
  const double a2 = v.squaredNorm(), a = std::sqrt(a2);
  const Eigen::Matrix3d S = skew(v);
  const double c = a < 1e-4 ? 1.0 / 12 + a2 / 720 : 1 / a2 - (1 + std::cos(a)) / (2 * a * std::sin(a));
  return Eigen::Matrix3d::Identity() + 0.5 * S + c * S * S;
}

Eigen::Matrix3d rotation_whitening(const NoiseLevel& noise, const Eigen::Matrix3d& R_obs) {
  return noise.rotation_whitening_a * R_obs.transpose() / noise.rotation_rad;
}

Eigen::Matrix<double, 6, 1> se3_residual(const Eigen::Matrix3d& R_obs, const Eigen::Vector3d& t_obs,
                                         const Eigen::Matrix3d& R_model, const Eigen::Vector3d& t_model,
                                         const NoiseLevel& noise) {
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = rotation_whitening(noise, R_obs) * so3_log(R_obs * R_model.transpose());
  r.tail<3>() = (t_obs - t_model) / noise.translation;
  return r;
}

}  // namespace jointscan
