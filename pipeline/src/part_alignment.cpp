#include "part_alignment.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "jointscan/registration/global_alignment.hpp"
#include "jointscan/registration/robust_icp.hpp"
#include "jointscan/core/parallel.hpp"
#include "scan_points.hpp"

namespace jointscan::pipeline {

namespace {

using registration::RegistrationResult;

// An ICP that stops unconverged is continued from where it stopped at most this often.
constexpr int kMaxRegistrationRestarts = 2;
// The global pre-alignment is tried only when the ICP leaves more than 40% of the source off
// the target.
constexpr double kConfidentOverlap = 0.6;
// maximise_overlap: points it scores, its smallest step (in match distances), its budget.
constexpr std::size_t kOverlapPoints = 1000;
constexpr double kOverlapFinalStep = 0.1;
constexpr int kMaxOverlapEvaluations = 150;

// Per point of `source` mapped by T_target_from_source: the squared distance to its nearest
// target point, infinity where the target has none within `max_distance` (every caller only
// asks whether a point is near: the bounded search skips the far ones' long descents).
std::vector<double> nearest_squared_distances(const PointCloud& source, const PreparedTarget& target,
                                              const Eigen::Isometry3d& T_target_from_source,
                                              double max_distance) {
  std::vector<Eigen::Vector3d> queries(source.size());
  for (std::size_t k = 0; k < source.size(); ++k) queries[k] = T_target_from_source * source.points[k];
  std::vector<int> index;
  std::vector<double> d2;
  target.nearest_within(queries, max_distance, &index, &d2, 1);
  return d2;
}

// Fraction of `source` points that T_target_from_source puts within `distance` of a target
// point: the score of an alignment, independent of the ICP's own (annealed) inlier scale.
double matched_fraction(const PointCloud& source, const PreparedTarget& target,
                        const Eigen::Isometry3d& T_target_from_source, double distance) {
  if (source.size() == 0) return 0.0;
  return static_cast<double>(count_set(points_on(source, target, T_target_from_source, distance))) /
         source.size();
}

// Soft overlap of `source` with the target at pose T: sum over source points of
// max(0, 1 - d^2 / D^2), d the distance to the nearest target point, D = `distance`.
double soft_overlap(const PointCloud& source, const PreparedTarget& target,
                    const Eigen::Isometry3d& T_target_from_source, double distance) {
  double score = 0;
  for (double d2 : nearest_squared_distances(source, target, T_target_from_source, distance))
    score += std::max(0.0, 1.0 - d2 / (distance * distance));
  return score;
}

// Pattern search (Hooke-Jeeves style: +-step along each of 3 translations and 3 rotations
// about the source centroid, step halved when no move helps) for the pose of greatest
// soft_overlap near T. The robust ICP drops pairs on the target's edge, so sliding along a
// plane (a flat door) costs it nothing and it stops wherever its start left it; the overlap
// does see a part hanging over an edge, and brings it back.
Eigen::Isometry3d maximise_overlap(const PointCloud& source, const PreparedTarget& target,
                                   Eigen::Isometry3d T, double distance) {
  const PointCloud sample = subsample(source, kOverlapPoints);
  if (sample.size() == 0) return T;
  const Spread spread = spread_of(sample.points);
  const Eigen::Vector3d& centroid = spread.centroid;
  const double radius = std::max(distance, spread.rms_radius);
  double best = soft_overlap(sample, target, T, distance);
  double step = distance;  // translation; rotations by step / radius
  for (int evaluations = 0; step > kOverlapFinalStep * distance && evaluations < kMaxOverlapEvaluations;) {
    bool moved = false;
    for (int axis = 0; axis < 6; ++axis)
      for (double sign : {1.0, -1.0}) {
        Eigen::Isometry3d move = Eigen::Isometry3d::Identity();
        const Eigen::Vector3d c = T * centroid, e = Eigen::Vector3d::Unit(axis % 3);
        if (axis < 3) {
          move.translation() = sign * step * e;
        } else {
          move.linear() = Eigen::AngleAxisd(sign * step / radius, e).toRotationMatrix();
          move.translation() = c - move.linear() * c;
        }
        const Eigen::Isometry3d candidate = move * T;
        const double score = soft_overlap(sample, target, candidate, distance);
        ++evaluations;
        if (score > best) {
          best = score;
          T = candidate;
          moved = true;
        }
      }
    if (!moved) step *= 0.5;
  }
  return T;
}

}  // namespace

registration::TargetOptions target_options(int threads) {
  registration::TargetOptions o;
  o.use_file_normals = true;
  o.threads = threads;
  return o;
}

std::vector<std::uint8_t> points_on(const PointCloud& source, const PreparedTarget& target,
                                    const Eigen::Isometry3d& T_target_from_source, double distance) {
  const std::vector<double> d2 = nearest_squared_distances(source, target, T_target_from_source, distance);
  std::vector<std::uint8_t> on(source.size());
  for (std::size_t k = 0; k < source.size(); ++k) on[k] = d2[k] <= distance * distance;
  return on;
}

SurfaceFit surface_fit(const PointCloud& source, const PointCloud& model, const PreparedTarget& target,
                       const Eigen::Isometry3d& T_model_from_source, double distance) {
  if (source.size() == 0) return {};
  std::vector<Eigen::Vector3d> queries;
  for (const auto& p : source.points) queries.push_back(T_model_from_source * p);
  std::vector<int> index;
  std::vector<double> d2;
  target.nearest_within(queries, distance, &index, &d2, 1);
  std::vector<double> residuals;
  double sum2 = 0;
  for (std::size_t k = 0; k < queries.size(); ++k) {
    if (index[k] < 0) continue;
    residuals.push_back(std::abs(model.normals[index[k]].dot(queries[k] - model.points[index[k]])));
    sum2 += residuals.back() * residuals.back();
  }
  if (residuals.empty()) return {};
  const auto median = residuals.begin() + residuals.size() / 2;
  std::nth_element(residuals.begin(), median, residuals.end());
  return {std::sqrt(sum2 / residuals.size()), 1.4826 * *median,
          static_cast<double>(residuals.size()) / queries.size()};
}

Fit best_registration(const PointCloud& source, double source_noise, const PreparedTarget& target,
                      const std::vector<Eigen::Isometry3d>& starts, double match_distance,
                      Fit best, int threads) {
  registration::RegistrationOptions options;
  options.threads = 1;
  options.source_noise_sigma = source_noise;
  auto run = [&](const Eigen::Isometry3d& start) {
    RegistrationResult r = registration::register_robust(source, target, start, options);
    // From a far start the annealing can use up the iterations while the pose still moves:
    // continue from where it stopped.
    for (int more = 0; more < kMaxRegistrationRestarts && !r.converged; ++more)
      r = registration::register_robust(source, target, r.T_target_from_source, options);
    return Fit{r.T_target_from_source,
               matched_fraction(source, target, r.T_target_from_source, match_distance)};
  };
  const double incoming = best.score;
  std::vector<Fit> fits(starts.size());
  parallel_for(static_cast<int>(starts.size()), threads, [&](int k) { fits[k] = run(starts[k]); });
  for (const Fit& fit : fits)
    if (fit.score > best.score) best = fit;
  if (best.score > incoming) {
    const Fit polished = run(maximise_overlap(source, target, best.T_target_from_source, match_distance));
    if (polished.score >= best.score) best = polished;
  }
  return best;
}

Fit better_with_global(const PointCloud& source, double source_noise, const PointCloud& coarse_source,
                       const PreparedTarget& target, const PointCloud& coarse_target,
                       double match_distance, Fit fit) {
  registration::GlobalAlignmentOptions global;
  global.threads = 1;
  if (fit.score >= kConfidentOverlap) return fit;  // the ICP from the given starts found it
  const auto coarse = registration::align_globally(coarse_source, coarse_target, global);
  if (!coarse.found) return fit;
  return best_registration(source, source_noise, target, {coarse.T_target_from_source}, match_distance, fit);
}

std::vector<Eigen::Isometry3d> contact_turns(const PointCloud& base, const PointCloud& moving,
                                             double contact_distance) {
  if (base.size() < kMinScanPoints || moving.size() < kMinScanPoints) return {};
  const PreparedTarget target(base, target_options(1));
  const std::vector<double> d2 =
      nearest_squared_distances(moving, target, Eigen::Isometry3d::Identity(), contact_distance);
  std::vector<Eigen::Vector3d> contact;
  for (std::size_t k = 0; k < moving.size(); ++k)
    if (std::isfinite(d2[k])) contact.push_back(moving.points[k]);
  if (contact.size() < 3) contact = moving.points;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : contact) c += p;
  c /= static_cast<double>(contact.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : contact) covariance += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  std::vector<Eigen::Isometry3d> turns;
  for (int axis = 0; axis < 3; ++axis)
    for (double deg : {15.0, -15.0, 30.0, -30.0, 45.0, -45.0}) {
      Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
      G.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, eigen.eigenvectors().col(axis)).toRotationMatrix();
      G.translation() = c - G.linear() * c;
      turns.push_back(G);
    }
  return turns;
}

std::vector<Eigen::Isometry3d> turned_link_starts(const PointCloud& cloud_i, const PreparedTarget& target_nb,
                                                  const Eigen::Isometry3d& T_nb_from_i, double spacing,
                                                  double match_distance) {
  const std::vector<std::uint8_t> on = points_on(cloud_i, target_nb, T_nb_from_i, match_distance);
  const PointCloud off = points_where(cloud_i, [&](std::size_t k) { return on[k] == 0; });
  std::vector<Eigen::Isometry3d> starts;
  for (const auto& G : contact_turns(subsample(part_points(cloud_i, on), 4 * kRegistrationPoints),
                                     subsample(off, kRegistrationPoints), 3.0 * spacing))
    starts.push_back(T_nb_from_i * G);
  return starts;
}

}  // namespace jointscan::pipeline
