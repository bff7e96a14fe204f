#pragma once
// Robust ICP in the spirit of Wheeler & Ikeuchi's 3-D template matching: iteratively
// reweighted least squares on point-to-plane residuals with M-estimator weights whose scale
// sigma is annealed from coarse to fine.
//
// Residual of source point p (at the current pose T) against its nearest target point q with
// normal n: the distance from T p to the small disc of radius rho = 2 target point spacings about
// q in the tangent plane of n,  d = sqrt((n.(Tp - q))^2 + max(0, |tangential| - rho)^2),
// signed by the side of n. It is the point-to-plane distance where T p lies over the sampled
// surface and grows like the point-to-point distance where it does not (beyond a scan's edge,
// moved parts), so those points lose weight. Weight w = robust_weight(kernel, d, sigma); in
// the iterations (not in the reported weights) w = 0 beyond |d| > 2 c sigma, c the kernel's
// constant, so that the long tails of Cauchy/Huber do not let a moved part bias the pose,
// and for pairs whose target point lies on the target's edge (PreparedTarget::boundary).
// Each iteration solves the 6x6 normal equations of sum w (n.(Tp - q))^2 (point-to-plane,
// linearised about the current pose) or sum w |Tp - q|^2 (point-to-point) for a small twist.
//
// Scale schedule (sigma):
//   s(d)         = (25% quantile of |d|) / 0.3186, a robust Gaussian scale (like the MAD,
//                  but valid with up to 3/4 of the source off the target: partial overlap,
//                  outliers, a moved part);
//   sigma_0      = s(d) at the initial pose;
//   each step    sigma <- max(sigma_floor, min(sigma, s(d)))  (never grows);
//   when the pose change falls below tolerance at sigma > sigma_floor, the scale is forced
//   down: sigma <- max(sigma_floor, sigma * anneal_factor);
//   sigma_floor  = sqrt(noise_source^2 + noise_target^2), the sensor noise of both scans
//                  (LocalGeometry::noise_sigma), unless RegistrationOptions::noise_sigma > 0.
// Termination: converged when the pose change is below tolerance at sigma == sigma_floor;
// otherwise stops after max_iterations (converged = false). Tolerances: translation
// 0.02 * point spacing for point-to-plane (its steps shrink fast near the optimum; 0.01 cost a
// `process` run a third of its time in the tail) and 0.01 for point-to-point (linear
// convergence along the surface), rotation that divided by the source's RMS radius; a coarse stage
// (sigma > sigma_floor) ends at 5 times these (its pose need not be exact: the finer stages
// move it anyway), which saves a third of the iterations at the same final accuracy.
//
// Nearest neighbours are searched within rho plus the current weight cutoff (all that can
// carry weight; see robust_icp.cpp for why the scale is unaffected), the start's within a
// radius grown until a quarter of the points are matched; the final residuals of all
// source points out to 10 inlier thresholds. Target normals are fitted only at the target
// points that are matched (PreparedTarget::surfaces_at).
#include <Eigen/Geometry>
#include <vector>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/registration/prepared_target.hpp"
#include "jointscan/core/robust_kernel.hpp"

namespace jointscan::registration {

enum class ResidualMetric { point_to_plane, point_to_point };

struct RegistrationOptions {
  ResidualMetric metric = ResidualMetric::point_to_plane;
  RobustKernel kernel = RobustKernel::cauchy;
  int max_iterations = 100;
  double anneal_factor = 0.5;  // forced scale reduction per converged stage, in (0, 1)
  double noise_sigma = 0;      // > 0: sigma_floor in the units of the scans; 0: estimated
  // > 0 (and noise_sigma == 0): the source's own sensor noise, known to the caller (e.g.
  // LocalGeometry::noise_sigma), which spares estimating it on every call; 0: estimated.
  double source_noise_sigma = 0;
  // The iterations use a deterministic random subset of at most this many source points
  // (0: all); the final residuals and weights are computed for every source point (unless
  // residuals_of_all_points is false).
  int max_iteration_points = 4000;
  // false: the final residuals and weights only of the iteration subset (the others as off
  // the target; inlier_rmse and inlier_fraction over the subset), for a caller that needs
  // only the pose and those two figures: the full-resolution residuals fit target normals at
  // every point they reach (about 40% of `jointscan register`'s work on the bunny pairs).
  bool residuals_of_all_points = true;
  int threads = 2;
};

struct RegistrationResult {
  Eigen::Isometry3d T_target_from_source = Eigen::Isometry3d::Identity();
  // Per source point, out to 10 inlier thresholds from the target surface (farther points,
  // and with residuals_of_all_points = false those outside the iteration subset, are off the
  // target: residual +inf, weight 0, target_index -1):
  std::vector<double> residuals;  // signed disc distance d (see above)
  std::vector<double> weights;    // robust weight at the final sigma
  std::vector<int> target_index;  // its nearest target point
  double sigma = 0;               // final scale (sigma_floor when converged)
  double inlier_threshold = 0;    // |d| below this is an inlier: 3 * final sigma
  double inlier_rmse = 0;         // RMS of d over inliers
  double inlier_fraction = 0;     // inliers / source points
  int iterations = 0;
  bool converged = false;
};

// Aligns `source` to the prepared target starting from `T_target_from_source_init`.
// Throws InputError when the source has fewer than 10 points.
RegistrationResult register_robust(const PointCloud& source, const PreparedTarget& target,
                                   const Eigen::Isometry3d& T_target_from_source_init,
                                   const RegistrationOptions& options = {});

// Convenience: prepares `target` (default TargetOptions, options.threads) and registers.
RegistrationResult register_robust(const PointCloud& source, const PointCloud& target,
                                   const Eigen::Isometry3d& T_target_from_source_init,
                                   const RegistrationOptions& options = {});

}  // namespace jointscan::registration
