// The one place segmentation instantiates PCL (the k-nearest-neighbour graph of each scan).
#include "jointscan/segmentation/motion_segmentation.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <array>
#include <cmath>
#include <deque>
#include <numeric>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/registration/prepared_target.hpp"
#include "jointscan/segmentation/parallel_for.hpp"
#include "jointscan/segmentation/view_depth_map.hpp"

namespace jointscan::segmentation {

namespace {

constexpr int kGraphNeighbours = 8;
constexpr double kSmoothEdgeDeg = 30.0;  // normals of one smooth surface's neighbours
constexpr std::int32_t kUndecided = -1;
constexpr std::size_t kMinTreePoints = 10;  // PreparedTarget's minimum

// Nearest-neighbour search over one scan's points, through the registration library's
// prepared target (the scan's own normals are kept).
struct PointTree {
  std::unique_ptr<registration::PreparedTarget> target;  // null when the scan is too small

  explicit PointTree(const ScanGeometry& scan) {
    if (scan.points.size() < kMinTreePoints) return;
    PointCloud cloud;
    cloud.points = scan.points;
    cloud.normals = scan.normals;
    registration::TargetOptions options;
    options.threads = 1;
    target = std::make_unique<registration::PreparedTarget>(cloud, options);
  }

  // Per query, the index of its nearest point within `max_distance`, or -1 when there is none
  // or the scan has too few points (the bounded search prunes the far queries' descents).
  std::vector<int> nearest_within(const std::vector<Eigen::Vector3d>& queries, double max_distance) const {
    std::vector<int> index(queries.size(), -1);
    if (!target) return index;
    std::vector<double> d2;
    target->nearest_within(queries, max_distance, &index, &d2, 1);
    return index;
  }
};

struct Votes {
  std::vector<std::uint16_t> support, contra;
  explicit Votes(std::size_t n) : support(n, 0), contra(n, 0) {}
};

}  // namespace

struct MotionSegmenter::Impl {
  std::vector<ScanGeometry> scans;
  SegmentationScale scale;
  int threads = 1;
  std::vector<ViewDepthMap> views;
  std::vector<std::unique_ptr<PointTree>> trees;  // one per scan, all its points
  std::vector<std::vector<std::array<int, kGraphNeighbours>>> graph;  // -1 = no edge

  // Votes of scan i's points under one hypothesis: T_ref_from[k] maps scan k's part onto the
  // reference (each hypothesis is tested against all points of the other scans).
  Votes vote(int i, const std::vector<Eigen::Isometry3d>& T_ref_from) const {
    const ScanGeometry& si = scans[i];
    Votes votes(si.points.size());
    const double tol = scale.surface_tolerance;
    const double max_distance = tol + 2.0 * scale.point_spacing;
    for (int j = 0; j < static_cast<int>(scans.size()); ++j) {
      if (j == i) continue;
      const Eigen::Isometry3d T_j_from_i = T_ref_from[j].inverse() * T_ref_from[i];
      const ScanGeometry& sj = scans[j];
      std::vector<Eigen::Vector3d> queries(si.points.size());
      for (std::size_t k = 0; k < si.points.size(); ++k) queries[k] = T_j_from_i * si.points[k];
      const std::vector<int> nearest = trees[j]->nearest_within(queries, max_distance);
      for (std::size_t k = 0; k < si.points.size(); ++k) {
        const Eigen::Vector3d& q = queries[k];
        const int x = nearest[k];
        if (x >= 0) {
          const Eigen::Vector3d d = q - sj.points[x];
          if (std::abs(d.dot(sj.normals[x])) <= tol && d.norm() <= max_distance) {
            ++votes.support[k];
            continue;
          }
        }
        if (views[j].classify(q, tol) == Visibility::free_space) ++votes.contra[k];
      }
    }
    return votes;
  }

  // Region growing from the decided points, then unassigning small components.
  std::vector<std::int32_t> regularise(int i, std::vector<std::int32_t> labels) const {
    const auto& g = graph[i];
    const std::size_t n = labels.size();
    // Majority filter on decided points (one synchronous pass): decisions against a clear
    // neighbourhood majority flip; a decision that no neighbour shares is dropped (inside an
    // ambiguous region, e.g. a disc turning about its own centre, a lone decision is noise
    // and would otherwise claim the region around it in the growth below).
    std::vector<std::int32_t> filtered = labels;
    for (std::size_t k = 0; k < n; ++k) {
      if (labels[k] == kUndecided) continue;
      int same = 0, other = 0;
      for (int nb : g[k]) {
        if (nb < 0 || labels[nb] == kUndecided) continue;
        (labels[nb] == labels[k] ? same : other)++;
      }
      if (other > 2 * same + 1) filtered[k] = labels[k] == kBase ? kMoving : kBase;
      else if (same == 0) filtered[k] = kUndecided;
    }
    labels.swap(filtered);
    // Breadth-first growth: each undecided point takes the label of the decided point it is
    // first reached from (nearest seed in graph hops), first along smooth surface only (edges
    // whose normals differ by less than kSmoothEdgeDeg; a plate's face is one part even where
    // its motion leaves it on itself, e.g. a boss turning about its own centre, while a
    // crease or a step is where two parts meet), then across them for what is left. A smooth
    // edge: both normals within kSmoothEdgeDeg, and the edge within kSmoothEdgeDeg of the
    // tangent plane (not a step between parallel faces, e.g. a rivet on a plate).
    const auto& points = scans[i].points;
    const auto& normals = scans[i].normals;
    const double smooth_cos = std::cos(kSmoothEdgeDeg * M_PI / 180.0);
    const double smooth_sin = std::sin(kSmoothEdgeDeg * M_PI / 180.0);
    auto smooth_edge = [&](int a, int b) {
      const Eigen::Vector3d d = points[b] - points[a];
      return normals[a].dot(normals[b]) >= smooth_cos &&
             std::abs(d.dot(normals[a])) <= smooth_sin * d.norm();
    };
    for (bool smooth_only : {true, false}) {
      std::deque<int> queue;
      for (std::size_t k = 0; k < n; ++k)
        if (labels[k] != kUndecided) queue.push_back(static_cast<int>(k));
      while (!queue.empty()) {
        const int k = queue.front();
        queue.pop_front();
        for (int nb : g[k]) {
          if (nb < 0 || labels[nb] != kUndecided) continue;
          if (smooth_only && !smooth_edge(k, nb)) continue;
          labels[nb] = labels[k];
          queue.push_back(nb);
        }
      }
    }
    // Connected components of equal labels (union-find over the graph edges).
    std::vector<int> parent(n);
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int a) {
      while (parent[a] != a) a = parent[a] = parent[parent[a]];
      return a;
    };
    for (std::size_t k = 0; k < n; ++k)
      for (int nb : g[k])
        if (nb >= 0 && labels[nb] == labels[k]) parent[find(static_cast<int>(k))] = find(nb);
    std::vector<int> size(n, 0);
    for (std::size_t k = 0; k < n; ++k) ++size[find(static_cast<int>(k))];
    const double min_size = std::max(10.0, scale.min_component_fraction * static_cast<double>(n));
    for (std::size_t k = 0; k < n; ++k)
      if (labels[k] == kUndecided || size[find(static_cast<int>(k))] < min_size)
        labels[k] = kUnassigned;
    return labels;
  }
};

MotionSegmenter::MotionSegmenter(std::vector<ScanGeometry> scans, const SegmentationScale& scale,
                                 int threads)
    : impl_(std::make_unique<Impl>()) {
  impl_->scans = std::move(scans);
  impl_->scale = scale;
  impl_->threads = threads;
  const int n = static_cast<int>(impl_->scans.size());
  impl_->views.reserve(n);
  for (const auto& s : impl_->scans) impl_->views.emplace_back(s.points, scale.point_spacing);
  impl_->trees.resize(n);
  parallel_for(n, threads,
               [&](int j) { impl_->trees[j] = std::make_unique<PointTree>(impl_->scans[j]); });
  impl_->graph.resize(n);
  const double max_edge2 = std::pow(3.0 * scale.point_spacing, 2);
  parallel_for(n, threads, [&](int i) {
    const ScanGeometry& s = impl_->scans[i];
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& p : s.points) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(cloud);
    auto& g = impl_->graph[i];
    g.resize(s.points.size());
    std::vector<int> idx(kGraphNeighbours + 1);
    std::vector<float> d2(kGraphNeighbours + 1);
    for (std::size_t k = 0; k < s.points.size(); ++k) {
      g[k].fill(-1);
      const Eigen::Vector3f p = s.points[k].cast<float>();
      const int found =
          tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), kGraphNeighbours + 1, idx, d2);
      int m = 0;
      for (int f = 0; f < found && m < kGraphNeighbours; ++f)
        if (idx[f] != static_cast<int>(k) && d2[f] <= max_edge2) g[k][m++] = idx[f];
    }
  });
}

MotionSegmenter::~MotionSegmenter() = default;

int MotionSegmenter::num_scans() const { return static_cast<int>(impl_->scans.size()); }
const ScanGeometry& MotionSegmenter::scan(int i) const { return impl_->scans[i]; }

ScanLabels MotionSegmenter::label_from_base_alignment(
    const std::vector<Eigen::Isometry3d>& T_ref_from_scan) const {
  const int n = num_scans();
  ScanLabels labels(n);
  parallel_for(n, impl_->threads, [&](int i) {
    const Votes v = impl_->vote(i, T_ref_from_scan);
    std::vector<std::int32_t> decided(v.support.size(), kUndecided);
    for (std::size_t k = 0; k < decided.size(); ++k) {
      if (v.contra[k] > v.support[k]) decided[k] = kMoving;
      else if (v.support[k] > v.contra[k]) decided[k] = kBase;
    }
    labels[i] = impl_->regularise(i, std::move(decided));
  });
  return labels;
}

ScanLabels MotionSegmenter::label_from_part_poses(
    const std::vector<Eigen::Isometry3d>& T_ref_from_scan_base,
    const std::vector<Eigen::Isometry3d>& T_ref_from_scan_moving) const {
  const int n = num_scans();
  // Where both motions leave a point on the surface (a disc turning about its own centre) the
  // two scores differ by noise alone: a decision needs a margin that grows with the number of
  // other scans (1 vote for up to 4 scans, 2 for 5 to 8, ...), the rest is left to growth.
  const int margin = 1 + (n - 1) / 4;
  ScanLabels labels(n);
  parallel_for(n, impl_->threads, [&](int i) {
    const Votes vb = impl_->vote(i, T_ref_from_scan_base);
    const Votes vm = impl_->vote(i, T_ref_from_scan_moving);
    std::vector<std::int32_t> decided(vb.support.size(), kUndecided);
    for (std::size_t k = 0; k < decided.size(); ++k) {
      const int score_base = vb.support[k] - vb.contra[k];
      const int score_moving = vm.support[k] - vm.contra[k];
      if (score_base >= score_moving + margin) decided[k] = kBase;
      else if (score_moving >= score_base + margin) decided[k] = kMoving;
    }
    labels[i] = impl_->regularise(i, std::move(decided));
  });
  return labels;
}

}  // namespace jointscan::segmentation
