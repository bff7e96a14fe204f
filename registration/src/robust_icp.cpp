#include "jointscan/registration/robust_icp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "icp_jacobians.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/core/parallel.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/registration/local_geometry.hpp"

namespace jointscan::registration {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// In units of c * sigma (Cauchy weight there: 0.2). Wider (3 c, 7.2 sigma for Cauchy) lets a
// turned third of the points, matched at 5-7 sigma while the pose is still off, drag the
// base of an articulated scan a few degrees.
constexpr double kCutoff = 2.0;

// A coarse stage's tolerance in units of the final one (see the header).
constexpr double kCoarseStageTolerance = 5.0;

// The final residuals are computed out to this many inlier thresholds (3 sigma); beyond, a
// source point is off the target (residual +inf, weight 0; Cauchy would give it < 0.01).
constexpr double kFinalReach = 10.0;

// Robust scale from the lower quartile of |d|: for Gaussian residuals the 25% quantile of |d|
// is 0.3186 sigma. Unlike the MAD (50%) it stays a scale of the overlap when up to 3/4 of the
// source is off the target (partial overlap plus outliers or a moved part).
double low_quantile_scale(std::vector<double> d) {
  if (d.empty()) return 0.0;
  for (double& v : d) v = std::abs(v);
  auto q = d.begin() + d.size() / 4;
  std::nth_element(d.begin(), q, d.end());
  return *q / 0.3186;
}

// A deterministic random subset of at most `max_points` indices (all when max_points <= 0),
// sorted to keep memory access local.
std::vector<int> iteration_subset(std::size_t n, int max_points) {
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  if (max_points <= 0 || n <= static_cast<std::size_t>(max_points)) return all;
  std::mt19937 rng(1);
  for (int i = 0; i < max_points; ++i) {
    std::uniform_int_distribution<std::size_t> pick(i, n - 1);
    std::swap(all[i], all[pick(rng)]);
  }
  all.resize(max_points);
  std::sort(all.begin(), all.end());
  return all;
}

// Correspondences of transformed source points with the target within a search radius, and
// their residuals; a point with no target point within the radius has index -1 and
// residuals +inf.
struct Matches {
  std::vector<int> target_index;
  std::vector<PreparedTarget::Surface> surface;  // at the target point
  std::vector<double> plane;  // n.(Tp - q)
  std::vector<double> disc;   // signed distance to the disc of radius rho about q (header)
};

void match(const std::vector<Eigen::Vector3d>& moved, const PreparedTarget& target, double rho,
           double radius, int threads, Matches* m) {
  std::vector<double> d2;
  target.nearest_within(moved, radius, &m->target_index, &d2, threads);
  target.surfaces_at(m->target_index, &m->surface, threads);
  const int n = static_cast<int>(moved.size());
  m->plane.resize(n);
  m->disc.resize(n);
  const auto& q = target.points();
  for (int i = 0; i < n; ++i) {
    const int j = m->target_index[i];
    if (j < 0) {
      m->plane[i] = m->disc[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    const Eigen::Vector3d& normal = m->surface[i].normal;
    const Eigen::Vector3d e = moved[i] - q[j];
    const double along = normal.dot(e);
    const double tangential = (e - along * normal).norm();
    const double off_disc = std::max(0.0, tangential - rho);
    m->plane[i] = along;
    m->disc[i] = std::copysign(std::sqrt(along * along + off_disc * off_disc), along);
  }
}

// The matches of the start pose, for its robust scale: bounded searches of growing radius
// until a quarter of the points have |d| <= radius - rho. Their d is then exact (a point
// with |d| <= radius - rho has its nearest target point within the radius), and so is the
// 25% quantile of low_quantile_scale. A start far off needs a few rounds; one near the
// answer one.
void match_start(const std::vector<Eigen::Vector3d>& moved, const PreparedTarget& target,
                 double rho, double extent, int threads, Matches* m) {
  for (double radius = 4 * rho;; radius *= 4) {
    match(moved, target, rho, radius, threads, m);
    const auto exact = std::count_if(m->disc.begin(), m->disc.end(),
                                     [&](double d) { return std::abs(d) <= radius - rho; });
    if (static_cast<std::size_t>(exact) > moved.size() / 4 || radius > extent) return;
  }
}

// Weighted Gauss-Newton step (twist: rotation omega, translation dt, about the current pose;
// the residuals' derivatives in icp_jacobians.hpp).
bool solve_step(const std::vector<Eigen::Vector3d>& moved, const PreparedTarget& target,
                const Matches& m, const std::vector<double>& w, ResidualMetric metric,
                int threads, Vector6d* twist) {
  const int n = static_cast<int>(moved.size());
  const Blocks blocks(n);
  std::vector<Matrix6d> A_part(blocks.count(), Matrix6d::Zero());
  std::vector<Vector6d> b_part(blocks.count(), Vector6d::Zero());
  const auto& q = target.points();
  parallel_for_blocks(blocks, threads, [&](int begin, int end, int t) {
    Matrix6d A = Matrix6d::Zero();
    Vector6d b = Vector6d::Zero();
    for (int i = begin; i < end; ++i) {
      if (w[i] <= 0) continue;
      const Eigen::Vector3d& p = moved[i];
      const int j = m.target_index[i];
      if (metric == ResidualMetric::point_to_plane) {
        const Eigen::Vector3d& normal = m.surface[i].normal;
        const Vector6d J = point_to_plane_jacobian(p, normal);
        A.selfadjointView<Eigen::Upper>().rankUpdate(J, w[i]);
        b -= w[i] * m.plane[i] * J;
      } else {
        const Eigen::Matrix<double, 3, 6> J = point_to_point_jacobian(p);
        const Eigen::Vector3d e = p - q[j];
        A.selfadjointView<Eigen::Upper>().rankUpdate(J.transpose(), w[i]);
        b -= w[i] * J.transpose() * e;
      }
    }
    A_part[t] = A;
    b_part[t] = b;
  });
  Matrix6d A = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  for (int t = 0; t < blocks.count(); ++t) A += A_part[t], b += b_part[t];  // block order: deterministic
  A = A.selfadjointView<Eigen::Upper>();
  // A tiny ridge keeps directions the geometry does not constrain (planes, cylinders) fixed.
  A.diagonal().array() += 1e-12 * A.trace() + 1e-300;
  *twist = A.ldlt().solve(b);
  return twist->allFinite();
}

// The diagonal of the box around both point sets: a search radius beyond it is unbounded.
double extent(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  Eigen::AlignedBox3d box;
  for (const auto& p : a) box.extend(p);
  for (const auto& p : b) box.extend(p);
  return box.diagonal().norm();
}

void transform(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& subset,
               const Eigen::Isometry3d& T, int threads, std::vector<Eigen::Vector3d>* out) {
  const int n = static_cast<int>(subset.size());
  out->resize(n);
  parallel_for_blocks(Blocks(n), threads, [&](int begin, int end, int) {
    for (int i = begin; i < end; ++i) (*out)[i] = T * points[subset[i]];
  });
}

// Length scales of a registration, all from the data.
struct LengthScales {
  double rho = 0;                    // disc radius (header)
  double sigma_floor = 0;            // the sensor noise: the robust scale never goes below it
  double translation_tolerance = 0;  // a step below both tolerances ends a stage
  double rotation_tolerance = 0;
};

LengthScales length_scales(const PointCloud& source, const std::vector<int>& subset,
                           const PreparedTarget& target, const RegistrationOptions& options,
                           int threads) {
  LengthScales s;
  // Disc radius: two spacings, so that sampling gaps (beyond the median neighbour distance,
  // e.g. 1 in 16 points of a random sampling) are not mistaken for distance to the surface.
  s.rho = 2.0 * target.point_spacing();
  s.sigma_floor = options.noise_sigma;
  if (s.sigma_floor <= 0) {
    const double noise_source = options.source_noise_sigma > 0
                                    ? options.source_noise_sigma
                                    : estimate_noise_sigma(source.points, 12, 2000, threads);
    s.sigma_floor = std::max(std::hypot(noise_source, target.noise_sigma()), 1e-6 * s.rho);
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const int i : subset) centroid += source.points[i];
  centroid /= static_cast<double>(subset.size());
  double radius2 = 0;
  for (const int i : subset) radius2 += (source.points[i] - centroid).squaredNorm();
  const double radius = std::sqrt(radius2 / subset.size());
  // Point-to-plane steps shrink fast near the optimum, point-to-point ones slowly (linear
  // convergence along the surface): the same pose accuracy needs a smaller step there.
  const double tolerance_spacings = options.metric == ResidualMetric::point_to_plane ? 0.02 : 0.01;
  s.translation_tolerance = tolerance_spacings * target.point_spacing();
  s.rotation_tolerance = s.translation_tolerance / std::max(radius, s.rho);
  return s;
}

// The annealed robust ICP iterations on the subset of source points, from *T (moved to the
// end pose, its rotation re-orthonormalised). Sets result->iterations and result->converged;
// returns the end scale sigma.
double iterate(const PointCloud& source, const std::vector<int>& subset,
               const PreparedTarget& target, const LengthScales& scales,
               const RegistrationOptions& options, int threads, Eigen::Isometry3d* T,
               RegistrationResult* result) {
  const double rho = scales.rho;
  const double sigma_floor = scales.sigma_floor;
  std::vector<Eigen::Vector3d> moved;
  Matches m;
  std::vector<double> w(subset.size());
  double sigma = 0;
  for (int it = 0; it < options.max_iterations; ++it) {
    transform(source.points, subset, *T, threads, &moved);
    // Searches reach rho beyond the current cutoff: a point with |d| <= cutoff has its
    // nearest target point within it, so every weighted pair is found; the others only
    // enter the scale s(d), which cannot come out below sigma from them (their |d| exceeds
    // the cutoff, 15 sigma as a 25% quantile), and sigma never grows: the result is that of
    // unbounded searches.
    if (it == 0)
      match_start(moved, target, rho, extent(moved, target.points()), threads, &m);
    else
      match(moved, target, rho, kCutoff * kernel_constant(options.kernel) * sigma + rho, threads,
            &m);
    const double scale = low_quantile_scale(m.disc);
    sigma = it == 0 ? std::max(sigma_floor, scale) : std::max(sigma_floor, std::min(sigma, scale));
    // Beyond kCutoff kernel constants a correspondence carries no weight: the tails of the
    // Cauchy and Huber kernels would otherwise let many far points (a moved part) bias the pose.
    const double cutoff = kCutoff * kernel_constant(options.kernel) * sigma;
    // Pairs with a target point on the target's edge carry no weight either: a source point
    // beyond the overlap finds its nearest neighbour there (Turk & Levoy's rule).
    for (std::size_t i = 0; i < subset.size(); ++i)
      w[i] = std::abs(m.disc[i]) <= cutoff && !m.surface[i].boundary
                 ? robust_weight(options.kernel, m.disc[i], sigma)
                 : 0.0;
    Vector6d twist;
    if (!solve_step(moved, target, m, w, options.metric, threads, &twist)) break;
    *T = twist_to_pose(twist) * *T;
    result->iterations = it + 1;
    // A coarse stage (sigma above the floor) ends at a kCoarseStageTolerance times larger
    // step: its pose need not be exact, the finer stages move it anyway.
    const double stage = sigma > sigma_floor ? kCoarseStageTolerance : 1.0;
    const bool small_step = twist.head<3>().norm() < stage * scales.rotation_tolerance &&
                            twist.tail<3>().norm() < stage * scales.translation_tolerance;
    if (small_step) {
      if (sigma <= sigma_floor) {
        result->converged = true;
        break;
      }
      sigma = std::max(sigma_floor, sigma * options.anneal_factor);
    }
  }
  T->linear() = Eigen::Quaterniond(T->rotation()).normalized().toRotationMatrix();
  if (result->iterations == 0) sigma = std::max(sigma, sigma_floor);
  return sigma;
}

// Residuals and weights of every source point (or of the iteration subset) at the final
// pose T and scale sigma, out to kFinalReach inlier thresholds, and the inlier figures.
void evaluate_final_pose(const PointCloud& source, const std::vector<int>& subset,
                         const PreparedTarget& target, double rho,
                         const RegistrationOptions& options, int threads,
                         const Eigen::Isometry3d& T, double sigma, RegistrationResult* result) {
  std::vector<int> evaluated(source.size());
  std::iota(evaluated.begin(), evaluated.end(), 0);
  if (!options.residuals_of_all_points) evaluated = subset;
  std::vector<Eigen::Vector3d> moved;
  transform(source.points, evaluated, T, threads, &moved);
  result->T_target_from_source = T;
  result->sigma = sigma;
  result->inlier_threshold = 3.0 * sigma;
  Matches m;
  match(moved, target, rho, kFinalReach * result->inlier_threshold + rho, threads, &m);
  result->residuals.assign(source.size(), std::numeric_limits<double>::infinity());
  result->target_index.assign(source.size(), -1);
  result->weights.assign(source.size(), 0.0);
  double sum2 = 0;
  std::size_t inliers = 0;
  for (std::size_t k = 0; k < evaluated.size(); ++k) {
    const int i = evaluated[k];
    result->residuals[i] = m.disc[k];
    result->target_index[i] = m.target_index[k];
    if (m.target_index[k] >= 0)
      result->weights[i] = robust_weight(options.kernel, m.disc[k], sigma);
    if (std::abs(m.disc[k]) < result->inlier_threshold) {
      sum2 += m.disc[k] * m.disc[k];
      ++inliers;
    }
  }
  result->inlier_fraction = static_cast<double>(inliers) / evaluated.size();
  result->inlier_rmse = inliers > 0 ? std::sqrt(sum2 / inliers) : 0.0;
}

}  // namespace

RegistrationResult register_robust(const PointCloud& source, const PreparedTarget& target,
                                   const Eigen::Isometry3d& T_target_from_source_init,
                                   const RegistrationOptions& options) {
  if (source.size() < 10)
    throw InputError("the source has " + std::to_string(source.size()) +
                     " points; registration needs at least 10");
  const int threads = std::max(1, options.threads);
  const std::vector<int> subset = iteration_subset(source.size(), options.max_iteration_points);
  const LengthScales scales = length_scales(source, subset, target, options, threads);
  RegistrationResult result;
  Eigen::Isometry3d T = T_target_from_source_init;
  const double sigma = iterate(source, subset, target, scales, options, threads, &T, &result);
  evaluate_final_pose(source, subset, target, scales.rho, options, threads, T, sigma, &result);
  return result;
}

RegistrationResult register_robust(const PointCloud& source, const PointCloud& target,
                                   const Eigen::Isometry3d& T_target_from_source_init,
                                   const RegistrationOptions& options) {
  TargetOptions target_options;
  target_options.threads = options.threads;
  return register_robust(source, PreparedTarget(target, target_options),
                         T_target_from_source_init, options);
}

}  // namespace jointscan::registration
