#include "jointscan/segmentation/graph_cut.hpp"

#include <algorithm>
// GCC 12 reports Boost's adjacency_list edge iterators, inlined here, as maybe uninitialized
// (a false positive inside Boost).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boykov_kolmogorov_max_flow.hpp>

namespace jointscan::segmentation {

namespace {

using Traits = boost::adjacency_list_traits<boost::vecS, boost::vecS, boost::directedS>;
using Edge = Traits::edge_descriptor;
// The interior properties boykov_kolmogorov_max_flow reads and writes.
using FlowGraph = boost::adjacency_list<
    boost::vecS, boost::vecS, boost::directedS,
    boost::property<boost::vertex_color_t, boost::default_color_type,
                    boost::property<boost::vertex_distance_t, long,
                                    boost::property<boost::vertex_predecessor_t, Edge>>>,
    boost::property<boost::edge_capacity_t, std::int64_t,
                    boost::property<boost::edge_residual_capacity_t, std::int64_t,
                                    boost::property<boost::edge_reverse_t, Edge>>>>;

}  // namespace

struct BinaryGraphCut::Graph {
  FlowGraph g;
  int source, sink;

  explicit Graph(int nodes) : g(nodes + 2), source(nodes), sink(nodes + 1) {}

  // The arc a -> b of capacity ab and its reverse of capacity ba.
  void add_arc_pair(int a, int b, std::int64_t ab, std::int64_t ba) {
    const Edge forward = boost::add_edge(a, b, g).first;
    const Edge backward = boost::add_edge(b, a, g).first;
    boost::put(boost::edge_capacity, g, forward, ab);
    boost::put(boost::edge_capacity, g, backward, ba);
    boost::put(boost::edge_reverse, g, forward, backward);
    boost::put(boost::edge_reverse, g, backward, forward);
  }
};

BinaryGraphCut::BinaryGraphCut(int nodes) : graph_(std::make_unique<Graph>(nodes)) {}
BinaryGraphCut::~BinaryGraphCut() = default;

void BinaryGraphCut::add_unary(int k, std::int64_t cost_0, std::int64_t cost_1) {
  // Only the difference matters: a node on the sink side (label 1) cuts its source arc.
  const std::int64_t common = std::min(cost_0, cost_1);
  if (cost_1 > common) graph_->add_arc_pair(graph_->source, k, cost_1 - common, 0);
  if (cost_0 > common) graph_->add_arc_pair(k, graph_->sink, cost_0 - common, 0);
}

void BinaryGraphCut::add_edge(int a, int b, std::int64_t w) {
  if (w > 0 && a != b) graph_->add_arc_pair(a, b, w, w);
}

std::vector<std::uint8_t> BinaryGraphCut::solve() {
  FlowGraph& g = graph_->g;
  boost::boykov_kolmogorov_max_flow(g, graph_->source, graph_->sink);
  // The source side of the minimum cut: the nodes reachable from the source over arcs with
  // residual capacity (BK's source tree may stop short of some of them), label 0.
  const int n = graph_->source;
  std::vector<std::uint8_t> label(n, 1);
  std::vector<char> reached(n + 2, 0);
  std::vector<int> stack{graph_->source};
  reached[graph_->source] = 1;
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    for (const Edge e : boost::make_iterator_range(boost::out_edges(v, g))) {
      const int to = static_cast<int>(boost::target(e, g));
      if (reached[to] || boost::get(boost::edge_residual_capacity, g, e) <= 0) continue;
      reached[to] = 1;
      stack.push_back(to);
    }
  }
  for (int k = 0; k < n; ++k) label[k] = !reached[k];
  return label;
}

}  // namespace jointscan::segmentation

#pragma GCC diagnostic pop
