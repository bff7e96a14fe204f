#include "jointscan/segmentation/view_depth_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace jointscan::segmentation {

namespace {
constexpr float kNone = std::numeric_limits<float>::infinity();
constexpr int kMaxCells = 4096 * 4096;  // guards memory for a pathological spread of rays
}  // namespace

ViewDepthMap::ViewDepthMap(const std::vector<Eigen::Vector3d>& points, double point_spacing) {
  if (points.size() < 10 || !(point_spacing > 0)) return;
  // Optical axis: the mean ray direction. Every ray must lie well within 80 deg of it, or
  // the origin is not the viewpoint (e.g. points already moved to a common frame).
  Eigen::Vector3d mean_dir = Eigen::Vector3d::Zero();
  std::vector<double> ranges;
  ranges.reserve(points.size());
  for (const auto& p : points) {
    const double r = p.norm();
    if (r <= 0) return;
    mean_dir += p / r;
    ranges.push_back(r);
  }
  if (mean_dir.norm() < 1e-9) return;
  mean_dir.normalize();
  const double cos_limit = std::cos(80.0 * M_PI / 180.0);
  for (const auto& p : points)
    if (p.dot(mean_dir) < cos_limit * p.norm()) return;
  R_view_from_scan_ = Eigen::Quaterniond::FromTwoVectors(mean_dir, Eigen::Vector3d::UnitZ())
                          .toRotationMatrix();
  std::nth_element(ranges.begin(), ranges.begin() + ranges.size() / 2, ranges.end());
  const double median_range = ranges[ranges.size() / 2];
  // A cell twice the angular point spacing, so that a surface leaves no empty cells.
  pixel_ = 2.0 * point_spacing / median_range;

  double u_min = 1e300, v_min = 1e300, u_max = -1e300, v_max = -1e300;
  for (const auto& p : points) {
    const Eigen::Vector3d q = R_view_from_scan_ * p;
    u_min = std::min(u_min, q.x() / q.z());
    u_max = std::max(u_max, q.x() / q.z());
    v_min = std::min(v_min, q.y() / q.z());
    v_max = std::max(v_max, q.y() / q.z());
  }
  u0_ = u_min - 2 * pixel_;
  v0_ = v_min - 2 * pixel_;
  cols_ = static_cast<int>((u_max - u0_) / pixel_) + 3;
  rows_ = static_cast<int>((v_max - v0_) / pixel_) + 3;
  if (static_cast<double>(rows_) * cols_ > kMaxCells) return;
  nearest_range_.assign(static_cast<std::size_t>(rows_) * cols_, kNone);
  valid_ = true;
  for (const auto& p : points) {
    int r, c;
    double range;
    if (!cell_of(p, &r, &c, &range)) continue;
    float& cell = nearest_range_[static_cast<std::size_t>(r) * cols_ + c];
    cell = std::min(cell, static_cast<float>(range));
  }
}

bool ViewDepthMap::cell_of(const Eigen::Vector3d& p_scan, int* row, int* col,
                           double* range) const {
  const Eigen::Vector3d q = R_view_from_scan_ * p_scan;
  if (q.z() <= 0) return false;
  const double u = q.x() / q.z(), v = q.y() / q.z();
  *col = static_cast<int>(std::floor((u - u0_) / pixel_));
  *row = static_cast<int>(std::floor((v - v0_) / pixel_));
  *range = q.norm();
  return *row >= 0 && *row < rows_ && *col >= 0 && *col < cols_;
}

Visibility ViewDepthMap::classify(const Eigen::Vector3d& p_scan, double tolerance) const {
  if (!valid_) return Visibility::unknown;
  int r, c;
  double range;
  if (!cell_of(p_scan, &r, &c, &range)) return Visibility::unknown;
  // A cell without a return inside the scan's view saw nothing up to its maximum range: free.
  bool any_nearer = false, any_at = false;
  for (int dr = -1; dr <= 1; ++dr) {
    for (int dc = -1; dc <= 1; ++dc) {
      const int rr = r + dr, cc = c + dc;
      if (rr < 0 || rr >= rows_ || cc < 0 || cc >= cols_) return Visibility::unknown;
      const float seen = nearest_range_[static_cast<std::size_t>(rr) * cols_ + cc];
      if (seen == kNone) continue;
      if (seen < range - tolerance) any_nearer = true;
      else if (seen <= range + tolerance) any_at = true;
    }
  }
  if (any_at) return Visibility::on_surface;
  if (any_nearer) return Visibility::occluded;
  return Visibility::free_space;
}

}  // namespace jointscan::segmentation
