#include "jointscan/registration/local_geometry.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "geometry_on_tree.hpp"
#include "parallel.hpp"

namespace jointscan::registration {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

std::vector<Eigen::Vector3d> every_nth(const std::vector<Eigen::Vector3d>& points,
                                       int max_samples) {
  const std::size_t step = std::max<std::size_t>(1, points.size() / std::max(1, max_samples));
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < points.size(); i += step) out.push_back(points[i]);
  return out;
}

double estimate_point_spacing(const std::vector<Eigen::Vector3d>& points, int max_samples) {
  if (points.size() < 2) return 0.0;
  return estimate_point_spacing(points, KdTree(points), max_samples);
}

double estimate_point_spacing(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                              int max_samples) {
  if (points.size() < 2) return 0.0;
  const std::vector<Eigen::Vector3d> queries = every_nth(points, max_samples);
  const int k = std::min<int>(4, static_cast<int>(points.size()));
  std::vector<int> index;
  std::vector<float> d2;
  tree.knn(queries, k, &index, &d2, 1);
  // The nearest neighbour at a positive distance (the query itself and duplicates are 0).
  std::vector<double> nearest;
  for (std::size_t i = 0; i < queries.size(); ++i)
    for (int j = 0; j < k; ++j)
      if (d2[i * k + j] > 0) {
        nearest.push_back(std::sqrt(static_cast<double>(d2[i * k + j])));
        break;
      }
  return median(nearest);
}

namespace {

// Least-squares planes through the k nearest points of `points` around each query (see
// PlaneFitter), computed with `threads` threads.
void fit_planes(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                const std::vector<Eigen::Vector3d>& queries, int k,
                const Eigen::Vector3d& viewpoint, int threads,
                std::vector<Eigen::Vector3d>* normals, std::vector<double>* plane_rms,
                std::vector<char>* boundary) {
  const int n = static_cast<int>(queries.size());
  normals->resize(n);
  plane_rms->resize(n);
  boundary->resize(n);
  parallel_blocks(n, threads, [&](int begin, int end, int) {
    PlaneFitter fitter(points, tree, k, viewpoint);
    for (int i = begin; i < end; ++i) {
      const PlaneFit f = fitter.fit(queries[i]);
      (*normals)[i] = f.normal;
      (*plane_rms)[i] = f.rms;
      (*boundary)[i] = f.boundary;
    }
  });
}

}  // namespace

PlaneFitter::PlaneFitter(const std::vector<Eigen::Vector3d>& points, const KdTree& tree, int k,
                         const Eigen::Vector3d& viewpoint)
    : points_(points), tree_(tree), k_(k), viewpoint_(viewpoint), result_(k), found_(k),
      index_(k), d2_(k) {}

// The smallest eigenvector of the neighbourhood covariance is the normal (facing the
// viewpoint) and the square root of the smallest eigenvalue the RMS distance of the
// neighbours from the plane.
PlaneFit PlaneFitter::fit(const Eigen::Vector3d& query) {
  tree_.knn(query, &result_, found_.data(), index_.data(), d2_.data());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int j = 0; j < k_; ++j) mean += points_[index_[j]];
  mean /= k_;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int j = 0; j < k_; ++j) {
    const Eigen::Vector3d d = points_[index_[j]] - mean;
    cov += d * d.transpose();
  }
  cov /= k_;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  PlaneFit f;
  f.normal = eig.eigenvectors().col(0);
  if (f.normal.dot(viewpoint_ - query) < 0) f.normal = -f.normal;
  f.rms = std::sqrt(std::max(0.0, eig.eigenvalues()[0]));
  const Eigen::Vector3d offset = mean - query;
  const double radius = std::sqrt(static_cast<double>(d2_[k_ - 1]));
  f.boundary = (offset - offset.dot(f.normal) * f.normal).norm() > 0.3 * radius;
  return f;
}

namespace {

// A plane fitted to k points absorbs 3 degrees of freedom of their scatter.
double noise_from_plane_rms(const std::vector<double>& plane_rms, int k) {
  return median(plane_rms) * std::sqrt(static_cast<double>(k) / std::max(1, k - 3));
}

}  // namespace

LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points, int k,
                                      const Eigen::Vector3d& viewpoint, int threads) {
  if (points.size() < 3) throw std::invalid_argument("local geometry needs at least 3 points");
  return estimate_local_geometry(points, KdTree(points), k, viewpoint, threads);
}

LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points,
                                      const KdTree& tree, int k,
                                      const Eigen::Vector3d& viewpoint, int threads) {
  if (points.size() < 3) throw std::invalid_argument("local geometry needs at least 3 points");
  k = std::clamp<int>(k, 3, static_cast<int>(points.size()));
  LocalGeometry g;
  fit_planes(points, tree, points, k, viewpoint, threads, &g.normals, &g.plane_rms, &g.boundary);
  g.noise_sigma = noise_from_plane_rms(g.plane_rms, k);
  return g;
}

double estimate_noise_sigma(const std::vector<Eigen::Vector3d>& points, int k, int max_samples,
                            int threads) {
  if (points.size() < 3) throw std::invalid_argument("noise estimation needs at least 3 points");
  return estimate_noise_sigma(points, KdTree(points), k, max_samples, threads);
}

double estimate_noise_sigma(const std::vector<Eigen::Vector3d>& points, const KdTree& tree, int k,
                            int max_samples, int threads) {
  if (points.size() < 3) throw std::invalid_argument("noise estimation needs at least 3 points");
  k = std::clamp<int>(k, 3, static_cast<int>(points.size()));
  std::vector<Eigen::Vector3d> normals;
  std::vector<double> plane_rms;
  std::vector<char> boundary;
  fit_planes(points, tree, every_nth(points, max_samples), k, Eigen::Vector3d::Zero(), threads,
             &normals, &plane_rms, &boundary);
  return noise_from_plane_rms(plane_rms, k);
}

}  // namespace jointscan::registration
