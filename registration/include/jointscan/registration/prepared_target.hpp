#pragma once
// A registration target prepared once (k-d tree, normals, spacing, noise) and reused to
// register many sources against it.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan::registration {

struct TargetOptions {
  int normal_neighbours = 12;  // k of the PCA normals (local_geometry.hpp)
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  // normals face it
  bool use_file_normals = true;  // keep the cloud's own normals when it has them
  int threads = 2;
};

class PreparedTarget {
 public:
  // Throws InputError when `target` has fewer than 10 points.
  explicit PreparedTarget(const PointCloud& target, const TargetOptions& options = {});
  ~PreparedTarget();
  PreparedTarget(PreparedTarget&&) noexcept;
  PreparedTarget& operator=(PreparedTarget&&) noexcept;

  const std::vector<Eigen::Vector3d>& points() const;
  const std::vector<Eigen::Vector3d>& normals() const;
  const std::vector<char>& boundary() const;  // LocalGeometry::boundary of the points
  double point_spacing() const;  // estimate_point_spacing of the points
  double noise_sigma() const;    // LocalGeometry::noise_sigma of the points

  // Index of the nearest target point to each query point and the squared distance to it,
  // computed with `threads` threads (exact FLANN k-d tree search).
  void nearest(const std::vector<Eigen::Vector3d>& queries, std::vector<int>* index,
               std::vector<double>* squared_distance, int threads) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace jointscan::registration
