#pragma once
// A scan as the stages of `jointscan process` (process.hpp) see it, and the selections of its
// points that they share. Internal to the pipeline library.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan::pipeline {

// Fewer points than this: too few for a scan, a part of one, or a part model.
constexpr std::size_t kMinScanPoints = 100;

struct Scan {
  std::string file;
  PointCloud cloud;  // own frame, with unit normals facing the sensor origin
  double spacing = 0, noise = 0;
};

// The points (with normals, where it has them) of `cloud` whose index passes `keep`, in its own
// frame.
template <class Keep>
PointCloud points_where(const PointCloud& cloud, Keep keep) {
  PointCloud out;
  const bool normals = cloud.has_normals();
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    if (!keep(k)) continue;
    out.points.push_back(cloud.points[k]);
    if (normals) out.normals.push_back(cloud.normals[k]);
  }
  return out;
}

// Scan i's points of one part.
PointCloud part_points(const PointCloud& cloud, const std::vector<std::int32_t>& labels,
                       std::int32_t part);
// The points where `mask` is set (points_on's masks).
PointCloud part_points(const PointCloud& cloud, const std::vector<std::uint8_t>& mask);
// Every k-th point (with its normal), k chosen so that at most `max_points` remain.
PointCloud subsample(const PointCloud& cloud, std::size_t max_points);
// `part`'s points and normals, mapped by T, appended to `model`.
void append_points(PointCloud& model, const PointCloud& part, const Eigen::Isometry3d& T);
// Set entries of a mask, points of a part.
std::size_t count_set(const std::vector<std::uint8_t>& mask);
std::size_t count_label(const std::vector<std::int32_t>& labels, std::int32_t part);

// The centroid of a set of points and their RMS distance from it (zero for no points).
struct Spread {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms_radius = 0;
};
Spread spread_of(const std::vector<Eigen::Vector3d>& points);

// Scans in order of distance from the reference (r+1, r-1, r+2, ...), reference excluded,
// and the neighbour of each towards the reference.
std::vector<int> outward_order(int n, int r);
int towards_reference(int i, int r);
// The nearest scan towards the reference from i that is `kept` (the reference always is).
int kept_towards_reference(int i, int r, const std::vector<char>& kept);

// A number in fixed notation, for messages.
std::string fmt(double v, int precision = 2);

}  // namespace jointscan::pipeline
