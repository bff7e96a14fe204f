#pragma once
// The nearest-neighbour interface of every library for 3-D points: exact searches over a fixed
// point set (k nearest, the nearest within a radius, all within a radius), a k-d tree over
// float coordinates, queried in parallel blocks or one query at a time. (The one other
// back-end is FLANN, for the 33-D FPFH features of registration/src/global_alignment.cpp;
// PCL's greedy-projection meshing brings its own pcl::search::KdTree, pipeline/src/greedy_mesh.cpp.)
//
// Built by splitting each node's points at the middle of their extent along the widest axis
// of its cell (leaves of at most 10 points, stored contiguously in tree order); searched
// depth-first, nearer child first, pruning a subtree when the squared distance from the query
// to its cell, maintained incrementally one coordinate at a time (Arya & Mount 1993), exceeds
// the current k-th best. Distances are squared Euclidean in float, as with FLANN's
// L2_Simple<float>, which this replaces: the same exact searches (ties aside), with a third
// fewer instructions to build the tree and less memory to fill (`register` builds two).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "jointscan/core/parallel.hpp"

namespace jointscan {

class KdTree {
 public:
  explicit KdTree(const std::vector<Eigen::Vector3d>& points);
  std::size_t size() const { return entries_.size(); }

  // For each query its `k` nearest points (k <= size()), nearest first: indices and squared
  // distances, row-major [query][neighbour].
  void knn(const std::vector<Eigen::Vector3d>& queries, int k, std::vector<int>* index,
           std::vector<float>* squared_distance, int threads) const {
    index->resize(queries.size() * k);
    squared_distance->resize(queries.size() * k);
    parallel_for_blocks(Blocks(static_cast<int>(queries.size())), threads, [&](int begin, int end, int) {
      for (int i = begin; i < end; ++i)
        knn(queries[i], k, index->data() + k * i, squared_distance->data() + k * i);
    });
  }

  // The k nearest points of one query (k <= size()), nearest first, into index[0..k) and
  // squared_distance[0..k) (caller-owned, reused across queries).
  void knn(const Eigen::Vector3d& query, int k, int* index, float* squared_distance) const;

  // For each query its nearest point within `radius`: index -1 and squared distance +inf where
  // there is none. The search is pruned at the radius, so a query far from every point costs
  // about as little as one on the surface (an unbounded search from far away visits many
  // leaves: ~20x slower for the off-overlap points of a partial scan).
  void nearest_within(const std::vector<Eigen::Vector3d>& queries, double radius,
                      std::vector<int>* index, std::vector<float>* squared_distance,
                      int threads) const;

  // For each query the indices of all points within `radius`, in increasing order.
  void within_radius(const std::vector<Eigen::Vector3d>& queries, double radius,
                     std::vector<std::vector<int>>* index, int threads) const;

 private:
  using Point = std::array<float, 3>;
  // A node's children are nodes_[n + 1] (low side) and nodes_[high] (high side); a leaf
  // (high == 0) holds entries_[begin, end). low_max / high_min: the largest coordinate
  // `axis` on the low side and the smallest on the high side (the gap between the cells).
  struct Node {
    std::int32_t begin, end, high;
    std::int32_t axis;
    float low_max, high_min;
  };
  // Gathers candidates: add(d2, point) for each point of a visited leaf closer than
  // bound() (a squared distance that only shrinks), which prunes the search.
  template <typename Results>
  void search(const Point& q, Results& results) const;
  template <typename Results>
  void search_node(int n, const Point& q, float cell_d2, Point& offsets, Results& results) const;
  // Appends the subtree of entries_[begin, end) (reordered in place), which lie in the box
  // [lo, hi]; returns its node.
  int build(int begin, int end, Point lo, Point hi);

  struct Entry {
    Point p;
    std::int32_t index;  // in the input
  };
  std::vector<Entry> entries_;  // in tree order
  std::vector<Node> nodes_;
  Point lo_{}, hi_{};  // bounding box of all points
};

}  // namespace jointscan
