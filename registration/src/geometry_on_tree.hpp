#pragma once
// local_geometry.hpp's estimates on a k-d tree the caller already has (PreparedTarget builds
// one tree for its searches, normals and spacing). Private to registration.
#include "jointscan/registration/local_geometry.hpp"
#include "kd_tree.hpp"

namespace jointscan::registration {

// `tree` must hold exactly `points`.
double estimate_point_spacing(const std::vector<Eigen::Vector3d>& points, const KdTree& tree,
                              int max_samples = 4000);
LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points,
                                      const KdTree& tree, int k,
                                      const Eigen::Vector3d& viewpoint, int threads);

}  // namespace jointscan::registration
