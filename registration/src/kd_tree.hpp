#pragma once
// Exact nearest-neighbour searches over a fixed 3-D point set (k nearest, the nearest within a
// radius, all within a radius): a FLANN single k-d tree (float coordinates, leaf size 10),
// queried in parallel blocks or one query at a time. Private to registration.
#include <flann/flann.hpp>

#include <Eigen/Core>
#include <array>
#include <limits>
#include <memory>
#include <vector>

#include "parallel.hpp"

namespace jointscan::registration {

class KdTree {
 public:
  explicit KdTree(const std::vector<Eigen::Vector3d>& points) : data_(to_floats(points)) {
    index_ = std::make_unique<Index>(flann::Matrix<float>(data_.data(), points.size(), 3),
                                     flann::KDTreeSingleIndexParams(10));
    index_->buildIndex();
  }
  std::size_t size() const { return data_.size() / 3; }

  // For each query its `k` nearest points (k <= size()), nearest first: indices and squared
  // distances, row-major [query][neighbour].
  void knn(const std::vector<Eigen::Vector3d>& queries, int k, std::vector<int>* index,
           std::vector<float>* squared_distance, int threads) const {
    index->resize(queries.size() * k);
    squared_distance->resize(queries.size() * k);
    parallel_blocks(static_cast<int>(queries.size()), threads, [&](int begin, int end, int) {
      flann::KNNSimpleResultSet<float> result(k);
      std::vector<std::size_t> found(k);
      for (int i = begin; i < end; ++i)
        knn(queries[i], &result, found.data(), index->data() + k * i,
            squared_distance->data() + k * i);
    });
  }

  // The k = result->capacity() nearest points of one query, nearest first, into index[0..k)
  // and squared_distance[0..k), with caller-owned buffers (found: k entries) reused across
  // queries.
  void knn(const Eigen::Vector3d& query, flann::KNNSimpleResultSet<float>* result,
           std::size_t* found, int* index, float* squared_distance) const {
    const std::array<float, 3> q = to_float3(query);
    result->clear();
    index_->findNeighbors(*result, q.data(), exact_);
    const std::size_t k = result->size();
    result->copy(found, squared_distance, k, true);
    for (std::size_t j = 0; j < k; ++j) index[j] = static_cast<int>(found[j]);
  }

  // For each query its nearest point within `radius`: index -1 and squared distance +inf where
  // there is none. The search is pruned at the radius, so a query far from every point costs
  // about as little as one on the surface (an unbounded search from far away visits many
  // leaves: ~20x slower for the off-overlap points of a partial scan).
  void nearest_within(const std::vector<Eigen::Vector3d>& queries, double radius,
                      std::vector<int>* index, std::vector<float>* squared_distance,
                      int threads) const {
    index->resize(queries.size());
    squared_distance->resize(queries.size());
    const float r2 = static_cast<float>(radius * radius);  // FLANN's L2 radius is squared
    parallel_blocks(static_cast<int>(queries.size()), threads, [&](int begin, int end, int) {
      flann::KNNRadiusResultSet<float> result(r2, 1);
      for (int i = begin; i < end; ++i) {
        const std::array<float, 3> q = to_float3(queries[i]);
        result.clear();
        index_->findNeighbors(result, q.data(), exact_);
        std::size_t found = 0;
        float d2 = std::numeric_limits<float>::infinity();
        if (result.size() > 0) result.copy(&found, &d2, 1, false);
        (*index)[i] = result.size() > 0 ? static_cast<int>(found) : -1;
        (*squared_distance)[i] = d2;
      }
    });
  }

  // For each query the indices of all points within `radius` (unordered).
  void within_radius(const std::vector<Eigen::Vector3d>& queries, double radius,
                     std::vector<std::vector<int>>* index, int threads) const {
    index->assign(queries.size(), {});
    const float r2 = static_cast<float>(radius * radius);
    parallel_blocks(static_cast<int>(queries.size()), threads, [&](int begin, int end, int) {
      flann::RadiusResultSet<float> result(r2);
      std::vector<std::size_t> found;
      std::vector<float> d2;
      for (int i = begin; i < end; ++i) {
        const std::array<float, 3> q = to_float3(queries[i]);
        result.clear();
        index_->findNeighbors(result, q.data(), exact_);
        found.resize(result.size());
        d2.resize(result.size());
        if (!found.empty()) result.copy(found.data(), d2.data(), found.size(), false);
        (*index)[i].assign(found.begin(), found.end());
      }
    });
  }

 private:
  static std::array<float, 3> to_float3(const Eigen::Vector3d& p) {
    return {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
  }
  static std::vector<float> to_floats(const std::vector<Eigen::Vector3d>& points) {
    std::vector<float> q(3 * points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      for (int c = 0; c < 3; ++c) q[3 * i + c] = static_cast<float>(points[i][c]);
    return q;
  }
  // The index itself (not flann::Index) for findNeighbors with our own result sets: one query
  // at a time, no per-call buffers.
  using Index = flann::KDTreeSingleIndex<flann::L2_Simple<float>>;
  std::vector<float> data_;
  std::unique_ptr<Index> index_;
  const flann::SearchParams exact_{flann::FLANN_CHECKS_UNLIMITED, 0.0f, true};
};

}  // namespace jointscan::registration
