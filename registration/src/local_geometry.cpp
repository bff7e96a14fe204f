#include "jointscan/registration/local_geometry.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "geometry_on_tree.hpp"
#include "jointscan/core/parallel.hpp"

namespace jointscan::registration {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The centroid and principal axes of points[index[0 .. k)]: the eigenvectors of their
// covariance, by increasing variance (column 0 is the least-squares plane's normal).
struct PrincipalAxes {
  Eigen::Vector3d mean;
  Eigen::Matrix3d frame;
};

PrincipalAxes principal_axes(const std::vector<Eigen::Vector3d>& points, const int* index, int k) {
  PrincipalAxes a;
  a.mean = Eigen::Vector3d::Zero();
  for (int j = 0; j < k; ++j) a.mean += points[index[j]];
  a.mean /= k;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = points[index[j]] - a.mean;
    cov += d * d.transpose();
  }
  cov /= k;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  a.frame = eig.eigenvectors();
  return a;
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
                std::vector<Eigen::Vector3d>* normals, std::vector<char>* boundary) {
  const int n = static_cast<int>(queries.size());
  normals->resize(n);
  boundary->resize(n);
  parallel_for_blocks(Blocks(n), threads, [&](int begin, int end, int) {
    PlaneFitter fitter(points, tree, k, viewpoint);
    for (int i = begin; i < end; ++i) {
      const PlaneFit f = fitter.fit(queries[i]);
      (*normals)[i] = f.normal;
      (*boundary)[i] = f.boundary;
    }
  });
}

}  // namespace

PlaneFitter::PlaneFitter(const std::vector<Eigen::Vector3d>& points, const KdTree& tree, int k,
                         const Eigen::Vector3d& viewpoint)
    : points_(points), tree_(tree), k_(k), viewpoint_(viewpoint), index_(k), d2_(k) {}

PlaneFit PlaneFitter::fit(const Eigen::Vector3d& query) {
  tree_.knn(query, k_, index_.data(), d2_.data());
  const PrincipalAxes axes = principal_axes(points_, index_.data(), k_);
  PlaneFit f;
  f.normal = axes.frame.col(0);
  if (f.normal.dot(viewpoint_ - query) < 0) f.normal = -f.normal;
  const Eigen::Vector3d offset = axes.mean - query;
  const double radius = std::sqrt(static_cast<double>(d2_[k_ - 1]));
  f.boundary = (offset - offset.dot(f.normal) * f.normal).norm() > 0.3 * radius;
  return f;
}

namespace {

// The sensor noise sigma from a deterministic subsample of at most `max_samples` points: about
// each, the quadric height field h = a + b u + c v + d u^2 + e uv + f v^2 over the tangent
// plane (u, v) of its k nearest points (PCA frame) is fitted by least squares, and
// sigma = median(RMS residual) sqrt(k / (k - 6)) (the fit absorbs 6 degrees of freedom).
// A plane instead leaves the surface's curvature in the residual: on the Stanford bunny the
// plane estimate grows by 40% when every other point is dropped (the quadric's by 10%), and
// the floor it gives for one half of a scan against the other is 1.5 times the residual scale
// actually seen there (the quadric's: 0.92-0.97 times). On simulated scans (pliers, noise
// along the ray) the quadric estimate is 0.97-1.0 times the median noise along the normal.
// At least 10 neighbours (k is raised to it); 0 for fewer than 7 points. When that median is
// below kQuantisedNoiseFraction of the median neighbourhood radius (most neighbourhoods fit
// exactly, as on the depth steps of a quantised sensor), the median over the neighbourhoods that
// do not fit exactly instead. On simulated structured-light frames of a cabinet 2.7 m away (29
// depth levels 2 cm apart on the object) the median was 0 in 12 of 16 scans of 320 x 240 and
// in every scan of 720 x 540, and every noise-scaled test downstream with it (the floor was not
// found: its plane's inlier band, 4 noise sigmas, shrank to half a point spacing).
constexpr double kQuantisedNoiseFraction = 1e-6;
double quadric_noise_sigma(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                           int k, int max_samples, int threads) {
  k = std::min<int>(std::max(k, 10), static_cast<int>(points.size()));
  if (k < 7) return 0.0;
  const std::vector<Eigen::Vector3d> queries = every_nth(points, max_samples);
  std::vector<double> rms(queries.size()), radius(queries.size());
  parallel_for_blocks(Blocks(static_cast<int>(queries.size())), threads, [&](int begin, int end, int) {
    std::vector<int> index(k);
    std::vector<float> d2(k);
    std::vector<Eigen::Vector3d> local(k);
    std::vector<Eigen::Matrix<double, 6, 1>> rows(k);
    for (int i = begin; i < end; ++i) {
      tree.knn(queries[i], k, index.data(), d2.data());
      const PrincipalAxes axes = principal_axes(points, index.data(), k);
      for (int j = 0; j < k; ++j) local[j] = points[index[j]] - axes.mean;
      const Eigen::Matrix3d& frame = axes.frame;  // column 0: the normal
      // Tangent coordinates in units of the neighbourhood radius keep the 6x6 system
      // well conditioned whatever the units of the scan.
      const double scale = 1.0 / std::max(std::sqrt(static_cast<double>(d2[k - 1])), 1e-300);
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      for (int j = 0; j < k; ++j) {
        const Eigen::Vector3d l = frame.transpose() * local[j];
        const double u = l[1] * scale, v = l[2] * scale;
        rows[j] << 1, u, v, u * u, u * v, v * v;
        // A += r r^T on the upper triangle (Eigen's rankUpdate computes the same products,
        // at several times the cost for one 6-vector).
        for (int c = 0; c < 6; ++c)
          for (int r = 0; r <= c; ++r) A(r, c) += rows[j][r] * rows[j][c];
        b += l[0] * rows[j];
      }
      A = A.selfadjointView<Eigen::Upper>();
      const Eigen::Matrix<double, 6, 1> c = A.ldlt().solve(b);
      double sum2 = 0;
      for (int j = 0; j < k; ++j) {
        const double r = frame.col(0).dot(local[j]) - rows[j].dot(c);
        sum2 += r * r;
      }
      rms[i] = std::isfinite(sum2) ? std::sqrt(sum2 / k) : 0.0;
      radius[i] = std::sqrt(static_cast<double>(d2[k - 1]));
    }
  });
  const double dof = std::sqrt(static_cast<double>(k) / (k - 6));
  const double exact = kQuantisedNoiseFraction * median(radius);
  const double sigma = median(rms);
  if (sigma > exact) return sigma * dof;
  // Most neighbourhoods fit exactly: depth quantised in steps (a structured-light camera's
  // disparity levels at a few metres) puts most of them on one step. The noise is then what the
  // neighbourhoods that straddle steps show: the median over those that do not fit exactly.
  std::vector<double> straddling;
  for (double r : rms)
    if (r > exact) straddling.push_back(r);
  return straddling.empty() ? 0.0 : median(straddling) * dof;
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
  return estimate_local_geometry(points, tree, points, k, viewpoint, threads);
}

LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points,
                                      const std::vector<Eigen::Vector3d>& queries, int k,
                                      const Eigen::Vector3d& viewpoint, int threads) {
  if (points.size() < 3) throw std::invalid_argument("local geometry needs at least 3 points");
  return estimate_local_geometry(points, KdTree(points), queries, k, viewpoint, threads);
}

LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                                      const std::vector<Eigen::Vector3d>& queries, int k,
                                      const Eigen::Vector3d& viewpoint, int threads) {
  if (points.size() < 3) throw std::invalid_argument("local geometry needs at least 3 points");
  k = std::clamp<int>(k, 3, static_cast<int>(points.size()));
  LocalGeometry g;
  fit_planes(points, tree, queries, k, viewpoint, threads, &g.normals, &g.boundary);
  g.noise_sigma = quadric_noise_sigma(points, tree, k, 4000, threads);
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
  return quadric_noise_sigma(points, tree, k, max_samples, threads);
}

}  // namespace jointscan::registration
