#include "jointscan/segmentation/motion_segmentation.hpp"

#include <boost/pending/disjoint_sets.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "jointscan/core/kd_tree.hpp"
#include "jointscan/io/point_cloud.hpp"
#include "jointscan/registration/prepared_target.hpp"
#include "jointscan/segmentation/graph_cut.hpp"
#include "jointscan/core/parallel.hpp"
#include "jointscan/segmentation/view_depth_map.hpp"

namespace jointscan::segmentation {

namespace {

constexpr int kGraphNeighbours = 8;
constexpr double kSmoothEdgeDeg = 30.0;  // normals of one smooth surface's neighbours
// Costs of the labelling energy (regularise) in 1/kCostScale votes: a label against the
// evidence costs its excess votes, giving two neighbours along smooth surface different labels
// one vote, across a crease or step a quarter vote.
constexpr std::int64_t kCostScale = 4;
constexpr std::int64_t kSmoothEdgeCost = 4;
constexpr std::int64_t kCreaseEdgeCost = 1;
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

// What one scan says of a point placed in it by a hypothesis.
enum class Outcome : std::uint8_t {
  none,     // nothing: occluded, outside the view, or near a surface but not on it
  support,  // on the scan's surface
  contra,   // in the scan's free space
};

struct Votes {
  std::vector<std::uint16_t> support, contra;
  explicit Votes(std::size_t n) : support(n, 0), contra(n, 0) {}
};

// A scan's neighbour graph as undirected edges: the end points and cost of each, the summed
// cost of each point's edges, and each point's edges (adjacent[first[k] .. first[k + 1])).
struct GraphEdges {
  std::vector<std::array<int, 2>> ends;
  std::vector<std::int64_t> cost, incident_cost;
  std::vector<int> first, adjacent;
};

}  // namespace

struct MotionSegmenter::Impl {
  std::vector<ScanGeometry> scans;
  SegmentationScale scale;
  int threads = 1;
  std::vector<ViewDepthMap> views;
  std::vector<std::unique_ptr<PointTree>> trees;  // one per scan, all its points
  std::vector<std::vector<std::array<int, kGraphNeighbours>>> graph;  // -1 = no edge

  // What scan j says of each point of scan i placed by T_j_from_i: support when the nearest
  // point x of scan j lies within `surface_tolerance` along x's normal (and within that plus
  // 2 point spacings in all), contra when scan j's ray through the position saw something
  // behind it (ViewDepthMap), none otherwise.
  std::vector<Outcome> outcomes(int i, int j, const Eigen::Isometry3d& T_j_from_i) const {
    const ScanGeometry& si = scans[i];
    const ScanGeometry& sj = scans[j];
    const double tol = scale.surface_tolerance;
    const double max_distance = tol + 2.0 * scale.point_spacing;
    std::vector<Eigen::Vector3d> queries(si.points.size());
    for (std::size_t k = 0; k < si.points.size(); ++k) queries[k] = T_j_from_i * si.points[k];
    const std::vector<int> nearest = trees[j]->nearest_within(queries, max_distance);
    std::vector<Outcome> out(si.points.size(), Outcome::none);
    for (std::size_t k = 0; k < si.points.size(); ++k) {
      const Eigen::Vector3d& q = queries[k];
      const int x = nearest[k];
      if (x >= 0) {
        const Eigen::Vector3d d = q - sj.points[x];
        if (std::abs(d.dot(sj.normals[x])) <= tol && d.norm() <= max_distance) {
          out[k] = Outcome::support;
          continue;
        }
      }
      if (views[j].classify(q, tol) == Visibility::free_space) out[k] = Outcome::contra;
    }
    return out;
  }

  // Votes of scan i's points under one hypothesis: T_ref_from[k] maps scan k's part onto the
  // reference (each hypothesis is tested against all points of the other scans).
  Votes vote(int i, const std::vector<Eigen::Isometry3d>& T_ref_from) const {
    Votes votes(scans[i].points.size());
    for (int j = 0; j < static_cast<int>(scans.size()); ++j) {
      if (j == i) continue;
      const std::vector<Outcome> out = outcomes(i, j, T_ref_from[j].inverse() * T_ref_from[i]);
      for (std::size_t k = 0; k < out.size(); ++k) {
        if (out[k] == Outcome::support) ++votes.support[k];
        else if (out[k] == Outcome::contra) ++votes.contra[k];
      }
    }
    return votes;
  }

  // Per point of scan i, the votes for the base over the moving hypothesis, summed over the
  // other scans j. Free space refutes a hypothesis (one vote for the other). Support counts
  // only where the other hypothesis puts the point off the supported tangent plane,
  // |(q_other - q_h) . n_h| > surface_tolerance: where the joint motion keeps the point on its
  // own plane (a plate turning in its plane, e.g. the pliers' faces about the rivet), a
  // surface is found at both positions as a rule, and occlusion (the other part moved over
  // the point) would take away the true hypothesis' support alone.
  std::vector<int> evidence_base_over_moving(int i, const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                             const std::vector<Eigen::Isometry3d>& T_ref_from_moving) const {
    const ScanGeometry& si = scans[i];
    const double tol = scale.surface_tolerance;
    std::vector<int> evidence(si.points.size(), 0);
    for (int j = 0; j < static_cast<int>(scans.size()); ++j) {
      if (j == i) continue;
      const Eigen::Isometry3d T_base = T_ref_from_base[j].inverse() * T_ref_from_base[i];
      const Eigen::Isometry3d T_moving = T_ref_from_moving[j].inverse() * T_ref_from_moving[i];
      const std::vector<Outcome> base = outcomes(i, j, T_base);
      const std::vector<Outcome> moving = outcomes(i, j, T_moving);
      for (std::size_t k = 0; k < evidence.size(); ++k) {
        evidence[k] += (moving[k] == Outcome::contra) - (base[k] == Outcome::contra);
        if (base[k] != Outcome::support && moving[k] != Outcome::support) continue;
        const Eigen::Vector3d apart = T_moving * si.points[k] - T_base * si.points[k];
        if (base[k] == Outcome::support && std::abs(apart.dot(T_base.linear() * si.normals[k])) > tol)
          ++evidence[k];
        if (moving[k] == Outcome::support && std::abs(apart.dot(T_moving.linear() * si.normals[k])) > tol)
          --evidence[k];
      }
    }
    return evidence;
  }

  // Labels of scan i from per-point evidence for the base over the moving part (votes, of
  // which up to margin - 1 are noise): the minimiser of the Potts energy over the
  // k-nearest-neighbour graph
  //   E(l) = sum_k max(0, |e_k| - margin + 1) [l_k against the sign of e_k]
  //        + sum_(graph edges a-b) w_ab [l_a != l_b],
  // exact by a minimum cut (BinaryGraphCut); w_ab is one vote along smooth surface, a quarter
  // vote across a crease or step (where two parts meet). So a boundary follows creases where it
  // can, isolated or weak decisions against their surroundings are outvoted, and a region
  // without evidence (a boss turning about its own centre) joins the region it is most
  // connected to. Graph components without any decisive evidence stay unassigned, and so do
  // components of equal labels smaller than `min_component_fraction` of the scan (stray
  // returns, slivers at the joint).
  std::vector<std::int32_t> regularise(int i, const std::vector<int>& evidence, int margin) const {
    const GraphEdges edges = graph_edges(i);
    // Per point, the cost of moving over base from its evidence (plus, once neighbours are
    // fixed, from the edges to them).
    std::vector<std::int64_t> moving_over_base(evidence.size());
    for (std::size_t k = 0; k < evidence.size(); ++k) {
      const std::int64_t against = kCostScale * std::max(0, std::abs(evidence[k]) - margin + 1);
      moving_over_base[k] = evidence[k] >= 0 ? against : -against;
    }
    std::vector<std::int32_t> labels = fix_decisive_points(edges, &moving_over_base);
    cut_undecided_points(edges, moving_over_base, &labels);
    unassign_components_without_evidence(edges, evidence, margin, &labels);
    unassign_small_components(edges, &labels);
    return labels;
  }

  // The undirected edges of scan i's neighbour graph, each once (k-nearest-neighbour relations
  // are not symmetric), with their costs and each point's incident edges.
  GraphEdges graph_edges(int i) const {
    const auto& g = graph[i];
    const std::size_t n = g.size();
    const auto& points = scans[i].points;
    const auto& normals = scans[i].normals;
    // A smooth edge: both normals within kSmoothEdgeDeg, and the edge within kSmoothEdgeDeg of
    // the tangent plane (not a step between parallel faces, e.g. a rivet on a plate).
    const double smooth_cos = std::cos(kSmoothEdgeDeg * M_PI / 180.0);
    const double smooth_sin = std::sin(kSmoothEdgeDeg * M_PI / 180.0);
    auto smooth_edge = [&](int a, int b) {
      const Eigen::Vector3d d = points[b] - points[a];
      return normals[a].dot(normals[b]) >= smooth_cos &&
             std::abs(d.dot(normals[a])) <= smooth_sin * d.norm();
    };
    GraphEdges out;
    out.incident_cost.assign(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      const int a = static_cast<int>(k);
      for (int b : g[k]) {
        if (b < 0) continue;
        if (b < a && std::find(g[b].begin(), g[b].end(), a) != g[b].end()) continue;
        const std::int64_t w = smooth_edge(a, b) ? kSmoothEdgeCost : kCreaseEdgeCost;
        out.ends.push_back({a, b});
        out.cost.push_back(w);
        out.incident_cost[a] += w;
        out.incident_cost[b] += w;
      }
    }
    out.first.assign(n + 1, 0);
    out.adjacent.resize(2 * out.ends.size());
    for (const auto& e : out.ends) ++out.first[e[0] + 1], ++out.first[e[1] + 1];
    std::partial_sum(out.first.begin(), out.first.end(), out.first.begin());
    std::vector<int> fill(out.first.begin(), out.first.end() - 1);
    for (std::size_t e = 0; e < out.ends.size(); ++e)
      out.adjacent[fill[out.ends[e][0]]++] = out.adjacent[fill[out.ends[e][1]]++] = static_cast<int>(e);
    return out;
  }

  // A point whose unary cost difference outweighs all its edges to free points has its label
  // in a minimiser whatever the free points' labels (flipping it alone never costs more): fixes
  // it, which turns its edges into unary terms of its neighbours (added to moving_over_base),
  // and so on. The others stay kUndecided.
  static std::vector<std::int32_t> fix_decisive_points(const GraphEdges& edges,
                                                       std::vector<std::int64_t>* moving_over_base) {
    const std::size_t n = moving_over_base->size();
    std::vector<std::int64_t>& unary = *moving_over_base;
    std::vector<std::int64_t> free_incident = edges.incident_cost;
    std::vector<std::int32_t> labels(n, kUndecided);
    auto decisive = [&](int k) {
      return labels[k] == kUndecided && unary[k] != 0 && std::abs(unary[k]) >= free_incident[k];
    };
    std::vector<int> queue;
    for (std::size_t k = 0; k < n; ++k)
      if (decisive(static_cast<int>(k))) queue.push_back(static_cast<int>(k));
    while (!queue.empty()) {
      const int k = queue.back();
      queue.pop_back();
      if (!decisive(k)) continue;
      labels[k] = unary[k] > 0 ? kBase : kMoving;
      for (int a = edges.first[k]; a < edges.first[k + 1]; ++a) {
        const int e = edges.adjacent[a];
        const int f = edges.ends[e][0] == k ? edges.ends[e][1] : edges.ends[e][0];
        if (labels[f] != kUndecided) continue;
        free_incident[f] -= edges.cost[e];
        unary[f] += labels[k] == kBase ? edges.cost[e] : -edges.cost[e];
        if (decisive(f)) queue.push_back(f);
      }
    }
    return labels;
  }

  // Labels the undecided points by the minimum cut of the energy restricted to them.
  static void cut_undecided_points(const GraphEdges& edges, const std::vector<std::int64_t>& moving_over_base,
                                   std::vector<std::int32_t>* labels) {
    const std::size_t n = labels->size();
    std::vector<int> node(n, -1);
    int free_nodes = 0;
    for (std::size_t k = 0; k < n; ++k)
      if ((*labels)[k] == kUndecided) node[k] = free_nodes++;
    BinaryGraphCut cut(free_nodes);  // label 0 base, 1 moving
    for (std::size_t k = 0; k < n; ++k) {
      if (node[k] < 0) continue;
      if (moving_over_base[k] > 0) cut.add_unary(node[k], 0, moving_over_base[k]);
      else if (moving_over_base[k] < 0) cut.add_unary(node[k], -moving_over_base[k], 0);
    }
    for (std::size_t e = 0; e < edges.ends.size(); ++e)
      if (node[edges.ends[e][0]] >= 0 && node[edges.ends[e][1]] >= 0)
        cut.add_edge(node[edges.ends[e][0]], node[edges.ends[e][1]], edges.cost[e]);
    const std::vector<std::uint8_t> cut_label = cut.solve();
    for (std::size_t k = 0; k < n; ++k)
      if (node[k] >= 0) (*labels)[k] = cut_label[node[k]] ? kMoving : kBase;
  }

  // Graph components (all edges) without a point of decisive evidence: undecided.
  static void unassign_components_without_evidence(const GraphEdges& edges, const std::vector<int>& evidence,
                                                   int margin, std::vector<std::int32_t>* labels) {
    const std::size_t n = labels->size();
    boost::disjoint_sets_with_storage<> components(n);
    for (const auto& e : edges.ends) components.union_set(e[0], e[1]);
    std::vector<char> evidenced(n, 0);
    for (std::size_t k = 0; k < n; ++k)
      if (std::abs(evidence[k]) >= margin) evidenced[components.find_set(k)] = 1;
    for (std::size_t k = 0; k < n; ++k)
      if (!evidenced[components.find_set(k)]) (*labels)[k] = kUndecided;
  }

  // Connected components of equal labels smaller than min_component_fraction of the scan (at
  // least 10 points), and every undecided point: unassigned.
  void unassign_small_components(const GraphEdges& edges, std::vector<std::int32_t>* labels) const {
    std::vector<std::int32_t>& l = *labels;
    const std::size_t n = l.size();
    boost::disjoint_sets_with_storage<> components(n);
    for (const auto& e : edges.ends)
      if (l[e[0]] == l[e[1]]) components.union_set(e[0], e[1]);
    std::vector<int> size(n, 0);
    for (std::size_t k = 0; k < n; ++k) ++size[components.find_set(k)];
    const double min_size = std::max(10.0, scale.min_component_fraction * static_cast<double>(n));
    for (std::size_t k = 0; k < n; ++k)
      if (l[k] == kUndecided || size[components.find_set(k)] < min_size) l[k] = kUnassigned;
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
    auto& g = impl_->graph[i];
    g.resize(s.points.size());
    if (s.points.empty()) return;
    // Each point's nearest points (itself among them) by core's k-d tree, which replaced PCL's
    // KdTreeFLANN here: the same neighbour sets for all 43598 points of testdata/pliers, the
    // tree built and queried in 68-87 ms instead of 244-261 ms (build/apps/bench_neighbours,
    // three runs on a loaded 2-core machine).
    const int found = std::min<int>(kGraphNeighbours + 1, static_cast<int>(s.points.size()));
    std::vector<int> idx;
    std::vector<float> d2;
    KdTree(s.points).knn(s.points, found, &idx, &d2, 1);
    for (std::size_t k = 0; k < s.points.size(); ++k) {
      g[k].fill(-1);
      int m = 0;
      for (int f = 0; f < found && m < kGraphNeighbours; ++f) {
        const std::size_t at = k * found + f;
        if (idx[at] != static_cast<int>(k) && d2[at] <= max_edge2) g[k][m++] = idx[at];
      }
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
    // Support for the base alignment against its refutation; the moving part is unknown.
    const Votes v = impl_->vote(i, T_ref_from_scan);
    std::vector<int> evidence(v.support.size());
    for (std::size_t k = 0; k < evidence.size(); ++k) evidence[k] = v.support[k] - v.contra[k];
    labels[i] = impl_->regularise(i, evidence, 1);
  });
  return labels;
}

ScanLabels MotionSegmenter::label_from_part_poses(
    const std::vector<Eigen::Isometry3d>& T_ref_from_scan_base,
    const std::vector<Eigen::Isometry3d>& T_ref_from_scan_moving) const {
  const int n = num_scans();
  // Where both motions leave a point on the surface (a disc turning about its own centre) the
  // evidence is noise alone: a decision needs a margin that grows with the number of other
  // scans (1 vote for up to 4 scans, 2 for 5 to 8, ...), the rest is left to the neighbours.
  const int margin = 1 + (n - 1) / 4;
  ScanLabels labels(n);
  parallel_for(n, impl_->threads, [&](int i) {
    labels[i] = impl_->regularise(i, impl_->evidence_base_over_moving(i, T_ref_from_scan_base, T_ref_from_scan_moving),
                                  margin);
  });
  return labels;
}

}  // namespace jointscan::segmentation
