#pragma once
// Local surface geometry of a scan from its k nearest neighbours: point spacing, normals and
// the sensor noise seen as the scatter of points about their local quadric surface. These set
// every length scale of registration, so scans in metres and in millimetres behave alike.
#include <Eigen/Core>
#include <vector>

namespace jointscan::registration {

// Median distance from a point to its nearest other point, over a deterministic subsample
// of at most `max_samples` points. 0 for fewer than two distinct points.
double estimate_point_spacing(const std::vector<Eigen::Vector3d>& points,
                              int max_samples = 4000);

struct LocalGeometry {
  std::vector<Eigen::Vector3d> normals;  // unit, one per point, facing `viewpoint`
  // Per point: on the edge of the scanned surface (a hole or the silhouette), i.e. the
  // centroid of its neighbours lies more than 0.3 neighbourhood radii away from it in the
  // tangent plane (a half-disc neighbourhood puts it 0.42 radii away, a full one near 0).
  std::vector<char> boundary;
  // The sensor noise sigma: the median RMS residual of quadric surfaces fitted to the k
  // nearest points (at least 10) of a subsample of 4000 points, corrected for the 6 degrees
  // of freedom of the fit (a plane's residual would keep the curvature; local_geometry.cpp).
  double noise_sigma = 0;
};

// PCA normals from the `k` nearest neighbours (the point included), computed with `threads`
// threads; each normal is flipped to face `viewpoint` (the sensor origin for a range scan in
// its own frame). Throws std::invalid_argument for fewer than 3 points.
LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points, int k = 12,
                                      const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero(),
                                      int threads = 2);
// The same with the normals and boundary flags at `queries` only, each from its k nearest
// among `points` (the noise over `points`): a sample of a scan keeps the normals and the
// noise of the whole scan.
LocalGeometry estimate_local_geometry(const std::vector<Eigen::Vector3d>& points,
                                      const std::vector<Eigen::Vector3d>& queries, int k,
                                      const Eigen::Vector3d& viewpoint, int threads);

// LocalGeometry::noise_sigma alone, from quadrics at a deterministic subsample of at most
// `max_samples` points (each over its k nearest among all points).
double estimate_noise_sigma(const std::vector<Eigen::Vector3d>& points, int k = 12,
                            int max_samples = 4000, int threads = 2);

}  // namespace jointscan::registration
