#include "jointscan/simulation/ray_caster.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <limits>

#include "jointscan/core/errors.hpp"

namespace jointscan::sim {

namespace {

constexpr int kLeafSize = 4;
constexpr int kBins = 16;

struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  void grow(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void grow(const Box& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  double area() const {
    if (!(hi.array() >= lo.array()).all()) return 0.0;
    const Eigen::Vector3d d = hi - lo;
    return 2.0 * (d.x() * d.y() + d.y() * d.z() + d.z() * d.x());
  }
};

// Slab test: entry distance of the ray into the box, or +inf when it misses within t_max.
double box_entry(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& inv_dir, double t_max) {
  const Eigen::Array3d t0 = (lo - origin).array() * inv_dir.array();
  const Eigen::Array3d t1 = (hi - origin).array() * inv_dir.array();
  const double t_near = std::max(0.0, t0.min(t1).maxCoeff());
  const double t_far = std::min(t_max, t0.max(t1).minCoeff());
  return t_near <= t_far ? t_near : std::numeric_limits<double>::infinity();
}

}  // namespace

RayCaster::RayCaster(const TriangleMesh& mesh, const std::vector<int>& labels) {
  if (labels.size() != mesh.triangles.size())
    throw std::invalid_argument("RayCaster: one label per triangle needed");
  const std::size_t n = mesh.triangles.size();
  v0_.resize(n);
  e1_.resize(n);
  e2_.resize(n);
  std::vector<Eigen::Vector3d> centroids(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& t = mesh.triangles[i];
    const Eigen::Vector3d a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    v0_[i] = a;
    e1_[i] = b - a;
    e2_[i] = c - a;
    centroids[i] = (a + b + c) / 3.0;
  }
  labels_ = labels;
  order_.resize(n);
  for (std::size_t i = 0; i < n; ++i) order_[i] = static_cast<int>(i);
  if (n == 0) return;
  nodes_.reserve(2 * n / kLeafSize + 1);
  build(0, static_cast<int>(n), centroids, 0);
}

int RayCaster::build(int first, int count, std::vector<Eigen::Vector3d>& centroids, int depth) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Box bounds, centroid_bounds;
  for (int k = first; k < first + count; ++k) {
    const int t = order_[k];
    bounds.grow(v0_[t]);
    bounds.grow(v0_[t] + e1_[t]);
    bounds.grow(v0_[t] + e2_[t]);
    centroid_bounds.grow(centroids[t]);
  }
  nodes_[index].lo = bounds.lo;
  nodes_[index].hi = bounds.hi;
  const Eigen::Vector3d extent = centroid_bounds.hi - centroid_bounds.lo;
  int axis;
  const double width = extent.maxCoeff(&axis);
  if (count <= kLeafSize || width <= 0.0 || depth > 60) {
    nodes_[index].first = first;
    nodes_[index].count = count;
    return index;
  }
  // Binned SAH (Wald 2007): cost of a split = area(left) * n_left + area(right) * n_right.
  std::array<Box, kBins> bin_box;
  std::array<int, kBins> bin_count{};
  auto bin_of = [&](int t) {
    const int b = static_cast<int>(kBins * (centroids[t][axis] - centroid_bounds.lo[axis]) / width);
    return std::clamp(b, 0, kBins - 1);
  };
  for (int k = first; k < first + count; ++k) {
    const int t = order_[k], b = bin_of(t);
    ++bin_count[b];
    bin_box[b].grow(v0_[t]);
    bin_box[b].grow(v0_[t] + e1_[t]);
    bin_box[b].grow(v0_[t] + e2_[t]);
  }
  std::array<double, kBins - 1> left_cost{};
  Box acc;
  int acc_count = 0;
  for (int b = 0; b < kBins - 1; ++b) {
    acc.grow(bin_box[b]);
    acc_count += bin_count[b];
    left_cost[b] = acc.area() * acc_count;
  }
  acc = Box();
  acc_count = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  int best_split = -1;
  for (int b = kBins - 1; b > 0; --b) {
    acc.grow(bin_box[b]);
    acc_count += bin_count[b];
    const double cost = left_cost[b - 1] + acc.area() * acc_count;
    if (cost < best_cost) {
      best_cost = cost;
      best_split = b;
    }
  }
  auto middle = std::partition(order_.begin() + first, order_.begin() + first + count,
                               [&](int t) { return bin_of(t) < best_split; });
  int left_count = static_cast<int>(middle - (order_.begin() + first));
  if (left_count == 0 || left_count == count) {  // degenerate binning: split by count
    left_count = count / 2;
    std::nth_element(order_.begin() + first, order_.begin() + first + left_count,
                     order_.begin() + first + count,
                     [&](int a, int b) { return centroids[a][axis] < centroids[b][axis]; });
  }
  const int left = build(first, left_count, centroids, depth + 1);
  const int right = build(first + left_count, count - left_count, centroids, depth + 1);
  nodes_[index].first = left;
  nodes_[index].count = 0;
  nodes_[index].right = right;
  return index;
}

std::optional<RayHit> RayCaster::intersect(const Eigen::Vector3d& origin,
                                           const Eigen::Vector3d& direction,
                                           double max_distance) const {
  if (nodes_.empty()) return std::nullopt;
  // A zero component would make 0 * inf = NaN in the slab test for rays on a slab plane.
  const Eigen::Vector3d inv_dir =
      direction.unaryExpr([](double d) { return d == 0.0 ? 1e-300 : d; }).cwiseInverse();
  double best_t = max_distance;
  int best = -1;
  std::array<int, 128> stack;
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (box_entry(node.lo, node.hi, origin, inv_dir, best_t) == std::numeric_limits<double>::infinity())
      continue;
    if (node.count > 0) {
      for (int k = node.first; k < node.first + node.count; ++k) {
        const int t = order_[k];
        // Moller-Trumbore: solve origin + s*dir = v0 + u*e1 + v*e2 by Cramer's rule.
        const Eigen::Vector3d p = direction.cross(e2_[t]);
        const double det = e1_[t].dot(p);
        if (det == 0.0) continue;
        const double inv_det = 1.0 / det;
        const Eigen::Vector3d s = origin - v0_[t];
        const double u = s.dot(p) * inv_det;
        if (u < 0.0 || u > 1.0) continue;
        const Eigen::Vector3d q = s.cross(e1_[t]);
        const double v = direction.dot(q) * inv_det;
        if (v < 0.0 || u + v > 1.0) continue;
        const double dist = e2_[t].dot(q) * inv_det;
        if (dist > 0.0 && dist < best_t) {
          best_t = dist;
          best = t;
        }
      }
      continue;
    }
    const int left = node.first, right = node.right;
    const double t_left = box_entry(nodes_[left].lo, nodes_[left].hi, origin, inv_dir, best_t);
    const double t_right = box_entry(nodes_[right].lo, nodes_[right].hi, origin, inv_dir, best_t);
    // Push the farther child first so the nearer one is searched first.
    const bool left_first = t_left <= t_right;
    const int near_child = left_first ? left : right, far_child = left_first ? right : left;
    const double t_near = left_first ? t_left : t_right, t_far = left_first ? t_right : t_left;
    if (t_far != std::numeric_limits<double>::infinity()) stack[top++] = far_child;
    if (t_near != std::numeric_limits<double>::infinity()) stack[top++] = near_child;
  }
  if (best < 0) return std::nullopt;
  RayHit hit;
  hit.distance = best_t;
  hit.triangle = best;
  hit.label = labels_[best];
  hit.normal = e1_[best].cross(e2_[best]).normalized();
  return hit;
}

}  // namespace jointscan::sim
