#include "jointscan/estimation/se3_residual.hpp"

#include <cmath>

namespace jointscan {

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
