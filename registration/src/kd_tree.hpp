#pragma once
// Exact nearest-neighbour searches over a fixed 3-D point set (k nearest, all within a radius):
// a FLANN single k-d tree (float coordinates, leaf size 10), queried in parallel blocks.
// Private to registration.
#include <flann/flann.hpp>

#include <Eigen/Core>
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
    std::vector<float> q = to_floats(queries);
    index->resize(queries.size() * k);
    squared_distance->resize(queries.size() * k);
    if (queries.empty()) return;
    parallel_blocks(static_cast<int>(queries.size()), threads, [&](int begin, int end, int) {
      flann::Matrix<float> query_matrix(q.data() + 3 * begin, end - begin, 3);
      flann::Matrix<int> index_matrix(index->data() + k * begin, end - begin, k);
      flann::Matrix<float> distance_matrix(squared_distance->data() + k * begin, end - begin, k);
      flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED, 0.0f, true);
      params.cores = 1;
      index_->knnSearch(query_matrix, index_matrix, distance_matrix, k, params);
    });
  }

  // For each query the indices of all points within `radius` (unordered).
  void within_radius(const std::vector<Eigen::Vector3d>& queries, double radius,
                     std::vector<std::vector<int>>* index, int threads) const {
    std::vector<float> q = to_floats(queries);
    index->assign(queries.size(), {});
    if (queries.empty()) return;
    const float r2 = static_cast<float>(radius * radius);  // FLANN's L2 radius is squared
    parallel_blocks(static_cast<int>(queries.size()), threads, [&](int begin, int end, int) {
      flann::Matrix<float> query_matrix(q.data() + 3 * begin, end - begin, 3);
      std::vector<std::vector<int>> block_index;
      std::vector<std::vector<float>> block_d2;
      flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED, 0.0f, false);
      params.cores = 1;
      index_->radiusSearch(query_matrix, block_index, block_d2, r2, params);
      for (int i = begin; i < end; ++i) (*index)[i] = std::move(block_index[i - begin]);
    });
  }

 private:
  static std::vector<float> to_floats(const std::vector<Eigen::Vector3d>& points) {
    std::vector<float> q(3 * points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      for (int c = 0; c < 3; ++c) q[3 * i + c] = static_cast<float>(points[i][c]);
    return q;
  }
  using Index = flann::Index<flann::L2_Simple<float>>;
  std::vector<float> data_;
  std::unique_ptr<Index> index_;
};

}  // namespace jointscan::registration
