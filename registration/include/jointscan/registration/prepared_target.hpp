#pragma once
// A registration target prepared once (k-d tree, spacing, noise) and reused to register many
// sources against it. The surface (normal, edge flag) at a target point is fitted when first
// asked for and kept: an ICP needs it only at the points that are some source point's
// nearest neighbour, often a fraction of the target. All const members are safe to call from
// several threads at once.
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
  // The same, taking over the points (and normals) of a cloud the caller no longer needs
  // instead of copying them.
  explicit PreparedTarget(PointCloud&& target, const TargetOptions& options = {});
  ~PreparedTarget();
  PreparedTarget(PreparedTarget&&) noexcept;
  PreparedTarget& operator=(PreparedTarget&&) noexcept;

  const std::vector<Eigen::Vector3d>& points() const;
  double point_spacing() const;  // estimate_point_spacing of the points
  double noise_sigma() const;    // estimate_noise_sigma of the points

  // The surface at target point j for each j of `indices`: its normal (the file's own with
  // TargetOptions::use_file_normals, else LocalGeometry::normals) and LocalGeometry::boundary
  // flag, fitting only the points not fitted yet (with `threads` threads); an index -1 gives a
  // zero normal on the boundary.
  struct Surface {
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    bool boundary = true;
  };
  void surfaces_at(const std::vector<int>& indices, std::vector<Surface>* surfaces,
                   int threads) const;

  // Index of the nearest target point to each query point and the squared distance to it,
  // computed with `threads` threads (exact search of core's k-d tree).
  void nearest(const std::vector<Eigen::Vector3d>& queries, std::vector<int>* index,
               std::vector<double>* squared_distance, int threads) const;
  // As nearest(), but only target points within `max_distance` count: index -1 and squared
  // distance +inf for a query with none. Much faster for queries far from the target (the
  // search is pruned at the radius): use it when only near matches matter.
  void nearest_within(const std::vector<Eigen::Vector3d>& queries, double max_distance,
                      std::vector<int>* index, std::vector<double>* squared_distance,
                      int threads) const;

 private:
  void estimate_scales(const TargetOptions& options);  // noise_sigma and point_spacing
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace jointscan::registration
