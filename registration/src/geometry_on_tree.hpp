#pragma once
// local_geometry.hpp's estimates on a k-d tree the caller already has (PreparedTarget builds
// one tree for its searches, normals and spacing), and the plane fit at one point that they
// are made of. Private to registration.
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/core/kd_tree.hpp"

namespace jointscan::registration {

// `tree` must hold exactly `points`.
double estimate_point_spacing(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                              int max_samples = 4000);
LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points,
                                      const KdTree& tree, int k,
                                      const Eigen::Vector3d& viewpoint, int threads);
// Normals and boundary flags at `queries`, each from its k nearest among `points`.
LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                                      const std::vector<Eigen::Vector3d>& queries, int k,
                                      const Eigen::Vector3d& viewpoint, int threads);
double estimate_noise_sigma(const std::vector<Eigen::Vector3d>& points, const KdTree& tree, int k,
                            int max_samples, int threads);

// Every (n / max_samples)-th point: a deterministic, spatially unbiased subsample.
std::vector<Eigen::Vector3d> every_nth(const std::vector<Eigen::Vector3d>& points,
                                       int max_samples);

// The least-squares plane through the k nearest points around a query (LocalGeometry's
// normal and boundary at one point).
struct PlaneFit {
  Eigen::Vector3d normal;  // unit, facing the viewpoint
  bool boundary = false;
};

// Fits planes one query at a time with reused search buffers; one fitter per thread.
class PlaneFitter {
 public:
  // `points` and `tree` must outlive the fitter; 3 <= k <= points.size().
  PlaneFitter(const std::vector<Eigen::Vector3d>& points, const KdTree& tree, int k,
              const Eigen::Vector3d& viewpoint);
  PlaneFit fit(const Eigen::Vector3d& query);

 private:
  const std::vector<Eigen::Vector3d>& points_;
  const KdTree& tree_;
  int k_;
  Eigen::Vector3d viewpoint_;
  std::vector<int> index_;
  std::vector<float> d2_;
};

}  // namespace jointscan::registration
