#include "jointscan/segmentation/graph_cut.hpp"

#include <algorithm>
#include <deque>
#include <limits>

namespace jointscan::segmentation {

BinaryGraphCut::BinaryGraphCut(int nodes)
    : source_(nodes), sink_(nodes + 1), arcs_of_(nodes + 2), level_(nodes + 2), next_arc_(nodes + 2) {}

void BinaryGraphCut::add_arc_pair(int a, int b, std::int64_t ab, std::int64_t ba) {
  arcs_of_[a].push_back(static_cast<int>(arcs_.size()));
  arcs_.push_back({b, ab});
  arcs_of_[b].push_back(static_cast<int>(arcs_.size()));
  arcs_.push_back({a, ba});
}

void BinaryGraphCut::add_unary(int k, std::int64_t cost_0, std::int64_t cost_1) {
  // Only the difference matters: a node on the sink side (label 1) cuts its source arc.
  const std::int64_t common = std::min(cost_0, cost_1);
  if (cost_1 > common) add_arc_pair(source_, k, cost_1 - common, 0);
  if (cost_0 > common) add_arc_pair(k, sink_, cost_0 - common, 0);
}

void BinaryGraphCut::add_edge(int a, int b, std::int64_t w) {
  if (w > 0 && a != b) add_arc_pair(a, b, w, w);
}

bool BinaryGraphCut::levels_from_source() {
  std::fill(level_.begin(), level_.end(), -1);
  std::deque<int> queue{source_};
  level_[source_] = 0;
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    for (int a : arcs_of_[v]) {
      const Arc& arc = arcs_[a];
      if (arc.residual > 0 && level_[arc.to] < 0) {
        level_[arc.to] = level_[v] + 1;
        queue.push_back(arc.to);
      }
    }
  }
  return level_[sink_] >= 0;
}

// One augmenting path's worth of blocking flow from v, along strictly increasing levels.
std::int64_t BinaryGraphCut::push(int v, std::int64_t limit) {
  if (v == sink_) return limit;
  for (int& i = next_arc_[v]; i < static_cast<int>(arcs_of_[v].size()); ++i) {
    const int a = arcs_of_[v][i];
    Arc& arc = arcs_[a];
    if (arc.residual <= 0 || level_[arc.to] != level_[v] + 1) continue;
    const std::int64_t pushed = push(arc.to, std::min(limit, arc.residual));
    if (pushed > 0) {
      arc.residual -= pushed;
      arcs_[a ^ 1].residual += pushed;
      return pushed;
    }
  }
  return 0;
}

std::vector<std::uint8_t> BinaryGraphCut::solve() {
  while (levels_from_source()) {
    std::fill(next_arc_.begin(), next_arc_.end(), 0);
    while (push(source_, std::numeric_limits<std::int64_t>::max()) > 0) {
    }
  }
  // The source side of the minimum cut (reachable in the residual graph) is label 0.
  const int n = source_;
  std::vector<std::uint8_t> label(n, 1);
  for (int k = 0; k < n; ++k) label[k] = level_[k] < 0;
  return label;
}

}  // namespace jointscan::segmentation
