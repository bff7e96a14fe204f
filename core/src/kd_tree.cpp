#include "jointscan/core/kd_tree.hpp"

#include <algorithm>

namespace jointscan {

namespace {

// Points per leaf at most: a leaf is scanned linearly (contiguous, 16 bytes a point), so a few
// more points per leaf cost less than another level of branching.
constexpr int kLeafSize = 10;

std::array<float, 3> to_float3(const Eigen::Vector3d& p) {
  return {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
}

// The k nearest so far, nearest first, in the caller's arrays (index: tree positions until
// the search ends).
struct Nearest {
  int k;
  int* index;
  float* d2;
  int count = 0;
  float worst = std::numeric_limits<float>::infinity();  // the k-th distance once there are k
  float bound() const { return worst; }
  void add(float d, int i) {
    int j = count < k ? count++ : k - 1;
    for (; j > 0 && d2[j - 1] > d; --j) d2[j] = d2[j - 1], index[j] = index[j - 1];
    d2[j] = d, index[j] = i;
    if (count == k) worst = d2[k - 1];
  }
};

// The nearest point closer than a fixed squared radius.
struct NearestWithin {
  float r2;
  int index = -1;
  float bound() const { return r2; }
  void add(float d, int i) { r2 = d, index = i; }
};

// Every point closer than a fixed squared radius.
struct AllWithin {
  float r2;
  std::vector<int>* index;
  float bound() const { return r2; }
  void add(float, int i) { index->push_back(i); }
};

}  // namespace

KdTree::KdTree(const std::vector<Eigen::Vector3d>& points) {
  const int n = static_cast<int>(points.size());
  entries_.resize(n);
  for (int i = 0; i < n; ++i) entries_[i] = {to_float3(points[i]), i};
  if (n == 0) return;
  lo_ = hi_ = entries_[0].p;
  for (const Entry& e : entries_)
    for (int c = 0; c < 3; ++c) lo_[c] = std::min(lo_[c], e.p[c]), hi_[c] = std::max(hi_[c], e.p[c]);
  nodes_.reserve(n / 3 + 1);  // middle splits leave 7 points a leaf on average: 2n/7 nodes
  build(0, n, lo_, hi_);
}

int KdTree::build(int begin, int end, Point lo, Point hi) {
  const int n = static_cast<int>(nodes_.size());
  nodes_.push_back({begin, end, 0, 0, 0.0f, 0.0f});
  if (end - begin <= kLeafSize) return n;
  // The widest axis of the cell [lo, hi] (which bounds the points, tightly along the axes
  // already cut) whose points' own extent is not empty; their exact extent along it.
  int axis = -1;
  float low = 0, high = 0;
  for (int tries = 0; tries < 3; ++tries) {
    axis = 0;
    for (int c = 1; c < 3; ++c)
      if (hi[c] - lo[c] > hi[axis] - lo[axis]) axis = c;
    low = high = entries_[begin].p[axis];
    for (int i = begin + 1; i < end; ++i) {
      const float v = entries_[i].p[axis];
      low = v < low ? v : low;
      high = v > high ? v : high;
    }
    lo[axis] = low, hi[axis] = high;
    if (high > low) break;
  }
  if (!(high > low)) return n;  // all points coincide: one leaf
  // Split at the middle of that extent (cells stay compact whatever the density); at the
  // median if rounding leaves a side empty.
  const float middle = 0.5f * (low + high);
  const auto first = entries_.begin() + begin;
  int mid = begin + static_cast<int>(std::partition(first, entries_.begin() + end,
                                                    [&](const Entry& e) {
                                                      return e.p[axis] < middle;
                                                    }) -
                                     first);
  if (mid == begin || mid == end) {
    mid = begin + (end - begin) / 2;
    std::nth_element(first, entries_.begin() + mid, entries_.begin() + end,
                     [axis](const Entry& a, const Entry& b) { return a.p[axis] < b.p[axis]; });
  }
  float low_max = entries_[begin].p[axis], high_min = entries_[mid].p[axis];
  for (int i = begin + 1; i < mid; ++i) low_max = std::max(low_max, entries_[i].p[axis]);
  for (int i = mid + 1; i < end; ++i) high_min = std::min(high_min, entries_[i].p[axis]);
  nodes_[n].axis = axis;
  nodes_[n].low_max = low_max;
  nodes_[n].high_min = high_min;
  Point low_hi = hi, high_lo = lo;  // the children's cells
  low_hi[axis] = low_max;
  high_lo[axis] = high_min;
  build(begin, mid, lo, low_hi);  // = n + 1
  const int high_child = build(mid, end, high_lo, hi);
  nodes_[n].high = high_child;
  return n;
}

template <typename Results>
void KdTree::search(const Point& q, Results& results) const {
  if (nodes_.empty()) return;
  // Squared distance from q to the box of all points, per coordinate and summed.
  Point offsets;
  float cell_d2 = 0;
  for (int c = 0; c < 3; ++c) {
    const float d = q[c] < lo_[c] ? lo_[c] - q[c] : q[c] > hi_[c] ? q[c] - hi_[c] : 0.0f;
    offsets[c] = d * d;
    cell_d2 += offsets[c];
  }
  if (cell_d2 <= results.bound()) search_node(0, q, cell_d2, offsets, results);
}

template <typename Results>
void KdTree::search_node(int n, const Point& q, float cell_d2, Point& offsets,
                         Results& results) const {
  const Node& node = nodes_[n];
  if (node.high == 0) {
    for (int i = node.begin; i < node.end; ++i) {
      const Point& p = entries_[i].p;
      const float dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
      const float d = dx * dx + dy * dy + dz * dz;
      if (d < results.bound()) results.add(d, i);
    }
    return;
  }
  const float v = q[node.axis];
  // The nearer child first; the farther one's cell is at least `cut` away along the axis.
  const bool low_first = (v - node.low_max) + (v - node.high_min) < 0;
  const float gap = low_first ? node.high_min - v : v - node.low_max;
  search_node(low_first ? n + 1 : node.high, q, cell_d2, offsets, results);
  const float cut = gap * gap;
  const float old = offsets[node.axis];
  const float far_d2 = cell_d2 + cut - old;
  if (far_d2 <= results.bound()) {
    offsets[node.axis] = cut;
    search_node(low_first ? node.high : n + 1, q, far_d2, offsets, results);
    offsets[node.axis] = old;
  }
}

void KdTree::knn(const Eigen::Vector3d& query, int k, int* index, float* squared_distance) const {
  Nearest results{k, index, squared_distance};
  search(to_float3(query), results);
  for (int j = 0; j < results.count; ++j) index[j] = entries_[index[j]].index;
}

void KdTree::nearest_within(const std::vector<Eigen::Vector3d>& queries, double radius,
                            std::vector<int>* index, std::vector<float>* squared_distance,
                            int threads) const {
  index->resize(queries.size());
  squared_distance->resize(queries.size());
  const float r2 = static_cast<float>(radius * radius);
  parallel_for_blocks(Blocks(static_cast<int>(queries.size())), threads, [&](int begin, int end, int) {
    for (int i = begin; i < end; ++i) {
      NearestWithin results{r2};
      search(to_float3(queries[i]), results);
      const bool found = results.index >= 0;
      (*index)[i] = found ? entries_[results.index].index : -1;
      (*squared_distance)[i] = found ? results.r2 : std::numeric_limits<float>::infinity();
    }
  });
}

void KdTree::within_radius(const std::vector<Eigen::Vector3d>& queries, double radius,
                           std::vector<std::vector<int>>* index, int threads) const {
  index->assign(queries.size(), {});
  const float r2 = static_cast<float>(radius * radius);
  parallel_for_blocks(Blocks(static_cast<int>(queries.size())), threads, [&](int begin, int end, int) {
    for (int i = begin; i < end; ++i) {
      std::vector<int>& found = (*index)[i];
      AllWithin results{r2, &found};
      search(to_float3(queries[i]), results);
      for (int& j : found) j = entries_[j].index;
      std::sort(found.begin(), found.end());  // independent of the tree's layout
    }
  });
}

}  // namespace jointscan
