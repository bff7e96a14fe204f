#include "scan_points.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace jointscan::pipeline {

PointCloud part_points(const PointCloud& cloud, const std::vector<std::int32_t>& labels,
                       std::int32_t part) {
  return points_where(cloud, [&](std::size_t k) { return labels[k] == part; });
}

PointCloud part_points(const PointCloud& cloud, const std::vector<std::uint8_t>& mask) {
  return points_where(cloud, [&](std::size_t k) { return mask[k] == 1; });
}

PointCloud subsample(const PointCloud& cloud, std::size_t max_points) {
  const std::size_t stride = (cloud.size() + max_points - 1) / std::max<std::size_t>(1, max_points);
  if (stride <= 1) return cloud;
  return points_where(cloud, [&](std::size_t k) { return k % stride == 0; });
}

void append_points(PointCloud& model, const PointCloud& part, const Eigen::Isometry3d& T) {
  for (std::size_t k = 0; k < part.size(); ++k) {
    model.points.push_back(T * part.points[k]);
    model.normals.push_back(T.linear() * part.normals[k]);
  }
}

std::size_t count_set(const std::vector<std::uint8_t>& mask) {
  return static_cast<std::size_t>(std::count(mask.begin(), mask.end(), std::uint8_t{1}));
}

std::size_t count_label(const std::vector<std::int32_t>& labels, std::int32_t part) {
  return static_cast<std::size_t>(std::count(labels.begin(), labels.end(), part));
}

Spread spread_of(const std::vector<Eigen::Vector3d>& points) {
  Spread s;
  if (points.empty()) return s;
  for (const auto& p : points) s.centroid += p;
  s.centroid /= static_cast<double>(points.size());
  double radius2 = 0;
  for (const auto& p : points) radius2 += (p - s.centroid).squaredNorm();
  s.rms_radius = std::sqrt(radius2 / points.size());
  return s;
}

std::vector<int> outward_order(int n, int r) {
  std::vector<int> order;
  for (int d = 1; d < n; ++d) {
    if (r + d < n) order.push_back(r + d);
    if (r - d >= 0) order.push_back(r - d);
  }
  return order;
}
int towards_reference(int i, int r) { return i > r ? i - 1 : i + 1; }
int kept_towards_reference(int i, int r, const std::vector<char>& kept) {
  int nb = towards_reference(i, r);
  while (!kept[nb]) nb = towards_reference(nb, r);
  return nb;
}

std::string fmt(double v, int precision) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

}  // namespace jointscan::pipeline
