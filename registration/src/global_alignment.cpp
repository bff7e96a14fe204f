#include "jointscan/registration/global_alignment.hpp"

#include <flann/flann.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>

#include "jointscan/core/rotation.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/core/kd_tree.hpp"
#include "jointscan/core/parallel.hpp"

namespace jointscan::registration {

namespace {

constexpr int kBins = 11;  // per angular feature; FPFH = 3 x 11 bins
using Histogram = std::array<float, 3 * kBins>;

// All lengths are multiples of the voxel size.
constexpr double kNormalRadius = 2.0;   // PCA normals over the raw points within this
constexpr double kFeatureRadius = 5.0;  // FPFH neighbourhood
constexpr double kInlierDistance = 1.5;  // a source point "on the target"
constexpr double kEdgeSimilarity = 0.9;  // pre-rejection: shorter / longer edge of a sample
constexpr int kFeatureNeighbours = 5;    // a sampled point matches one of its 5 nearest features
constexpr double kDistinctAngle = 10.0 * M_PI / 180.0;
constexpr double kDistinctShift = 3.0;

double bbox_diagonal(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

struct Keypoints {
  std::vector<Eigen::Vector3d> points, normals;
  std::vector<Histogram> features;
};

// Centroids of the occupied voxels (in key order: deterministic).
std::vector<Eigen::Vector3d> voxel_centroids(const std::vector<Eigen::Vector3d>& points,
                                             double voxel) {
  Eigen::Vector3d lo = points.front();
  for (const auto& p : points) lo = lo.cwiseMin(p);
  std::map<std::array<std::int64_t, 3>, std::pair<Eigen::Vector3d, int>> cells;
  for (const auto& p : points) {
    const Eigen::Vector3d c = ((p - lo) / voxel).array().floor();
    auto& cell = cells[{static_cast<std::int64_t>(c.x()), static_cast<std::int64_t>(c.y()),
                        static_cast<std::int64_t>(c.z())}];
    if (cell.second == 0) cell.first.setZero();
    cell.first += p;
    ++cell.second;
  }
  std::vector<Eigen::Vector3d> out;
  out.reserve(cells.size());
  for (const auto& [key, cell] : cells) out.push_back(cell.first / cell.second);
  return out;
}

// Downsampled points with PCA normals of the raw surface around them (facing the sensor at
// the scan's origin); points with fewer than 5 raw neighbours are dropped.
Keypoints keypoints_with_normals(const std::vector<Eigen::Vector3d>& raw, double voxel,
                                 int threads) {
  const std::vector<Eigen::Vector3d> centres = voxel_centroids(raw, voxel);
  const KdTree tree(raw);
  std::vector<std::vector<int>> near;
  tree.within_radius(centres, kNormalRadius * voxel, &near, threads);
  Keypoints k;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    if (near[i].size() < 5) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const int j : near[i]) mean += raw[j];
    mean /= static_cast<double>(near[i].size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const int j : near[i]) cov += (raw[j] - mean) * (raw[j] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if (n.dot(-centres[i]) < 0) n = -n;
    k.points.push_back(centres[i]);
    k.normals.push_back(n);
  }
  return k;
}

// The Darboux-frame angles of a point pair (Rusu 2009, as PCL's computePairFeatures): the
// frame sits at the point whose normal makes the smaller angle with the line joining them.
// Returns false for a degenerate pair; else bins of theta in [-pi, pi], alpha and phi in
// [-1, 1].
bool pair_bins(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
               const Eigen::Vector3d& n2, std::array<int, 3>* bins) {
  Eigen::Vector3d d = p2 - p1;
  const double length = d.norm();
  if (length <= 0) return false;
  d /= length;
  Eigen::Vector3d u = n1, other = n2;
  double phi = n1.dot(d);
  if (std::acos(std::min(1.0, std::abs(phi))) > std::acos(std::min(1.0, std::abs(n2.dot(d))))) {
    u = n2, other = n1, d = -d;
    phi = n2.dot(d);
  }
  Eigen::Vector3d v = d.cross(u);
  const double v_norm = v.norm();
  if (v_norm <= 0) return false;
  v /= v_norm;
  const Eigen::Vector3d w = u.cross(v);
  const double alpha = v.dot(other);
  const double theta = std::atan2(w.dot(other), u.dot(other));
  auto bin = [](double x01) { return std::clamp(static_cast<int>(kBins * x01), 0, kBins - 1); };
  *bins = {bin((theta + M_PI) / (2 * M_PI)), bin(0.5 * (alpha + 1)), bin(0.5 * (phi + 1))};
  return true;
}

// FPFH(p) = SPFH(p) + (1/k) sum_k SPFH(p_k) / |p - p_k|^2 over the neighbours p_k within the
// feature radius, each third normalised to sum 100 (Rusu 2009, eq. 4, PCL's weighting).
void compute_fpfh(Keypoints* k, double radius, int threads) {
  const int n = static_cast<int>(k->points.size());
  const KdTree tree(k->points);
  std::vector<std::vector<int>> near;
  tree.within_radius(k->points, radius, &near, threads);
  std::vector<Histogram> spfh(n);
  parallel_for_blocks(Blocks(n), threads, [&](int begin, int end, int) {
    for (int i = begin; i < end; ++i) {
      spfh[i].fill(0);
      const float increment = 100.0f / std::max<std::size_t>(1, near[i].size() - 1);
      std::array<int, 3> b;
      for (const int j : near[i])
        if (j != i && pair_bins(k->points[i], k->normals[i], k->points[j], k->normals[j], &b))
          for (int f = 0; f < 3; ++f) spfh[i][f * kBins + b[f]] += increment;
    }
  });
  k->features.resize(n);
  parallel_for_blocks(Blocks(n), threads, [&](int begin, int end, int) {
    for (int i = begin; i < end; ++i) {
      Histogram h;
      h.fill(0);
      for (const int j : near[i]) {
        const double d2 = (k->points[i] - k->points[j]).squaredNorm();
        if (j == i || d2 <= 0) continue;
        for (int b = 0; b < 3 * kBins; ++b) h[b] += static_cast<float>(spfh[j][b] / d2);
      }
      for (int f = 0; f < 3; ++f) {
        float sum = 0;
        for (int b = 0; b < kBins; ++b) sum += h[f * kBins + b];
        const float scale = sum > 0 ? 100.0f / sum : 0.0f;
        for (int b = 0; b < kBins; ++b)
          k->features[i][f * kBins + b] = spfh[i][f * kBins + b] + scale * h[f * kBins + b];
      }
    }
  });
}

Keypoints describe(const std::vector<Eigen::Vector3d>& raw, double voxel, int threads) {
  Keypoints k = keypoints_with_normals(raw, voxel, threads);
  if (k.points.size() >= 3) compute_fpfh(&k, kFeatureRadius * voxel, threads);
  return k;
}

// For each source keypoint its `m` nearest target keypoints in feature space (exact search).
std::vector<int> feature_matches(const Keypoints& source, const Keypoints& target, int m,
                                 int threads) {
  constexpr int dim = 3 * kBins;
  std::vector<float> tdata(dim * target.features.size()), sdata(dim * source.features.size());
  for (std::size_t i = 0; i < target.features.size(); ++i)
    std::copy(target.features[i].begin(), target.features[i].end(), tdata.begin() + dim * i);
  for (std::size_t i = 0; i < source.features.size(); ++i)
    std::copy(source.features[i].begin(), source.features[i].end(), sdata.begin() + dim * i);
  flann::Index<flann::L2_Simple<float>> index(
      flann::Matrix<float>(tdata.data(), target.features.size(), dim),
      flann::KDTreeSingleIndexParams(10));
  index.buildIndex();
  const int n = static_cast<int>(source.features.size());
  std::vector<int> matches(static_cast<std::size_t>(n) * m);
  std::vector<float> d2(matches.size());
  parallel_for_blocks(Blocks(n), threads, [&](int begin, int end, int) {
    flann::Matrix<float> q(sdata.data() + dim * begin, end - begin, dim);
    flann::Matrix<int> idx(matches.data() + m * begin, end - begin, m);
    flann::Matrix<float> dist(d2.data() + m * begin, end - begin, m);
    flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED, 0.0f, true);
    params.cores = 1;
    index.knnSearch(q, idx, dist, m, params);
  });
  return matches;
}

Eigen::Isometry3d rigid_fit(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = Eigen::umeyama(from, to, false);  // Kabsch: least-squares rotation + shift
  return T;
}

// Scores poses: the share of source keypoints within the inlier distance of a target one.
class Scorer {
 public:
  Scorer(const Keypoints& source, const Keypoints& target, double inlier_distance)
      : source_(source.points), tree_(target.points), target_(target.points),
        inlier_distance_(inlier_distance) {}

  // Searches bounded at the inlier distance: most RANSAC poses are wrong and put most points
  // far from the target, where an unbounded search is slow.
  double inlier_fraction(const Eigen::Isometry3d& T) const {
    std::vector<int> index;
    std::vector<float> d2;
    tree_.nearest_within(moved(T), inlier_distance_, &index, &d2, 1);
    return static_cast<double>(std::count_if(index.begin(), index.end(),
                                             [](int j) { return j >= 0; })) /
           source_.size();
  }

  // Trimmed point-to-point ICP: a few Kabsch fits on the pairs within the inlier distance.
  Eigen::Isometry3d polish(Eigen::Isometry3d T, int iterations) const {
    for (int it = 0; it < iterations; ++it) {
      std::vector<int> index;
      std::vector<float> d2;
      tree_.nearest_within(moved(T), inlier_distance_, &index, &d2, 1);
      std::vector<int> pairs;
      for (std::size_t i = 0; i < index.size(); ++i)
        if (index[i] >= 0) pairs.push_back(static_cast<int>(i));
      if (pairs.size() < 3) break;
      Eigen::Matrix3Xd from(3, pairs.size()), to(3, pairs.size());
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        from.col(k) = source_[pairs[k]];
        to.col(k) = target_[index[pairs[k]]];
      }
      T = rigid_fit(from, to);
    }
    return T;
  }

 private:
  std::vector<Eigen::Vector3d> moved(const Eigen::Isometry3d& T) const {
    std::vector<Eigen::Vector3d> out(source_.size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = T * source_[i];
    return out;
  }
  const std::vector<Eigen::Vector3d>& source_;
  KdTree tree_;
  const std::vector<Eigen::Vector3d>& target_;
  double inlier_distance_;
};

struct Candidate {
  Eigen::Isometry3d T;
  double score;
};

// The best `capacity` mutually distinct candidates, best first.
class CandidatePool {
 public:
  CandidatePool(std::size_t capacity, double distinct_shift)
      : capacity_(capacity), distinct_shift_(distinct_shift) {}
  // Whether a pose scoring `score` could enter the pool.
  bool worth_scoring(double score) const {
    return pool_.size() < capacity_ || score > pool_.back().score;
  }
  void offer(const Candidate& c) {
    for (auto it = pool_.begin(); it != pool_.end(); ++it)
      if (similar(it->T, c.T)) {
        if (c.score <= it->score) return;
        pool_.erase(it);
        break;
      }
    pool_.insert(std::upper_bound(pool_.begin(), pool_.end(), c,
                                  [](const Candidate& a, const Candidate& b) {
                                    return a.score > b.score;
                                  }),
                 c);
    if (pool_.size() > capacity_) pool_.pop_back();
  }
  const std::vector<Candidate>& best_first() const { return pool_; }

 private:
  bool similar(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) const {
    return rotation_angle(a.rotation() * b.rotation().transpose()) < kDistinctAngle &&
           (a.translation() - b.translation()).norm() < distinct_shift_;
  }
  std::size_t capacity_;
  double distinct_shift_;
  std::vector<Candidate> pool_;
};

}  // namespace

GlobalAlignmentResult align_globally(const PointCloud& source, const PointCloud& target,
                                     const GlobalAlignmentOptions& options) {
  GlobalAlignmentResult result;
  if (source.size() < 10 || target.size() < 10) return result;
  // Working resolution: a few point spacings, and coarse enough that the object spans about
  // 50 voxels (features then see the same shape at any sampling density, and RANSAC checks
  // its candidate poses on a few thousand points at most).
  const double spacing =
      std::max(estimate_point_spacing(source.points), estimate_point_spacing(target.points));
  const double extent = std::max(bbox_diagonal(source.points), bbox_diagonal(target.points));
  const double voxel = std::max(3.0 * spacing, extent / 50.0);
  if (!(voxel > 0)) return result;
  result.voxel_size = voxel;

  const int threads = std::max(1, options.threads);
  const Keypoints src = describe(source.points, voxel, threads);
  const Keypoints tgt = describe(target.points, voxel, threads);
  if (src.points.size() < 10 || tgt.points.size() < 10) return result;
  const int m = std::min<int>(kFeatureNeighbours, static_cast<int>(tgt.points.size()));
  const std::vector<int> matches = feature_matches(src, tgt, m, threads);

  const Scorer scorer(src, tgt, kInlierDistance * voxel);
  const std::size_t capacity = static_cast<std::size_t>(std::max(1, options.max_candidates));
  CandidatePool pool(2 * capacity, kDistinctShift * voxel);  // polishing may merge some
  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<int> pick_source(0, static_cast<int>(src.points.size()) - 1);
  std::uniform_int_distribution<int> pick_match(0, m - 1);
  // A sample whose points lie closer than the feature radius hardly constrains the rotation.
  const double min_edge = kFeatureRadius * voxel;
  for (int it = 0; it < options.ransac_iterations; ++it) {
    int s[3], t[3];
    for (int k = 0; k < 3; ++k) {
      s[k] = pick_source(rng);
      t[k] = matches[static_cast<std::size_t>(s[k]) * m + pick_match(rng)];
    }
    // Pre-rejection (Buch et al. 2013): a rigid motion keeps every edge length.
    bool plausible = true;
    for (int a = 0; a < 3 && plausible; ++a) {
      const int b = (a + 1) % 3;
      const double ls = (src.points[s[a]] - src.points[s[b]]).norm();
      const double lt = (tgt.points[t[a]] - tgt.points[t[b]]).norm();
      plausible = ls >= min_edge && std::min(ls, lt) >= kEdgeSimilarity * std::max(ls, lt);
    }
    if (!plausible) continue;
    Eigen::Matrix3Xd from(3, 3), to(3, 3);
    for (int k = 0; k < 3; ++k) from.col(k) = src.points[s[k]], to.col(k) = tgt.points[t[k]];
    const Eigen::Isometry3d T = rigid_fit(from, to);
    const double score = scorer.inlier_fraction(T);
    if (pool.worth_scoring(score)) pool.offer({T, score});
  }

  CandidatePool polished(capacity, kDistinctShift * voxel);
  for (const Candidate& c : pool.best_first()) {
    const Eigen::Isometry3d T = scorer.polish(c.T, 10);
    polished.offer({T, scorer.inlier_fraction(T)});
  }
  for (const Candidate& c : polished.best_first()) {
    result.candidates.push_back(c.T);
    result.candidate_inlier_fractions.push_back(c.score);
  }
  if (result.candidates.empty()) return result;
  result.T_target_from_source = result.candidates.front();
  result.inlier_fraction = result.candidate_inlier_fractions.front();
  result.found = true;
  return result;
}

}  // namespace jointscan::registration
