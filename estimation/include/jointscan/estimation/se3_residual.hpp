#pragma once
// The SE(3) residual between an observed pose and a joint model's pose, shared by every
// maximum-likelihood joint fit (joint_models.hpp) and the Cramer-Rao bound (crlb.hpp).
//
// Noise model (the "gaussian" noise of the Monte Carlo study): an observed pose B_from_A is
//   R_obs = exp([w]x) R_model,  w ~ N(0, sigma_r^2 I3)   (rotation noise in B's frame, left)
//   t_obs = t_model + v,        v ~ N(0, sigma_t^2 I3)
// so the whitened residual whose squared norm is -2 log-likelihood (up to a constant) is
//   r = [ log(R_obs R_model^T) / sigma_r ;  (t_obs - t_model) / sigma_t ]   (6 values)
// (with a direction-dependent rotation noise, NoiseLevel below, the rotation part is
// rotation_whitening(noise, R_obs) log(R_obs R_model^T)).
// With the model rotation perturbed on the right, R_model exp([e]x) (e in A's frame), the
// rotation part changes by  d log = -Jr^-1(w) R_model e  (w = log(R_obs R_model^T)), which is
// what the analytic Jacobians of the fits use.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "jointscan/core/rotation.hpp"

namespace jointscan {

// Per-axis rotation noise (radians) and per-coordinate translation noise (input units), and
// the direction dependence of the rotation noise: the rotation residual in A's frame,
//   e_A = R_obs^T log(R_obs R_model^T)   (= e when R_obs = R_model exp([e]x), noise fixed to A),
// has covariance rotation_rad^2 (W^T W)^-1, W = rotation_whitening_a (symmetric, det 1). The
// identity is the isotropic noise above (then e_A and w have the same distribution).
struct NoiseLevel {
  double rotation_rad = 0;
  double translation = 0;
  Eigen::Matrix3d rotation_whitening_a = Eigen::Matrix3d::Identity();
};

// The matrix taking w = log(R_obs R_model^T) to the whitened rotation residual:
// W R_obs^T / sigma_r.
Eigen::Matrix3d rotation_whitening(const NoiseLevel& noise, const Eigen::Matrix3d& R_obs);

// The whitened 6-vector r above.
Eigen::Matrix<double, 6, 1> se3_residual(const Eigen::Matrix3d& R_obs, const Eigen::Vector3d& t_obs,
                                         const Eigen::Matrix3d& R_model, const Eigen::Vector3d& t_model,
                                         const NoiseLevel& noise);

}  // namespace jointscan
