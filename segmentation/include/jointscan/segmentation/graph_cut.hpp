#pragma once
// Exact minimiser of a binary labelling energy on a graph,
//   E(l) = sum_k cost_k(l_k) + sum_(a,b) w_ab [l_a != l_b],   w_ab >= 0,
// as the minimum s-t cut of the graph with a source arc per node of capacity cost_k(1) and a
// sink arc of capacity cost_k(0) (Greig, Porteous & Seheult 1989), found by Boost.Graph's
// Boykov-Kolmogorov maximum flow. Integer capacities keep the flow exact.
//
// Boost's BK replaced our own Dinic: the same labels (the smallest label-0 set does not depend
// on the maximum flow), in less time. Measured on the cuts of `jointscan process
// testdata/pliers --threads 1` (24 cuts, 20203 free nodes in all, up to 1277 nodes and 23149
// edges each; graph building and solve timed around each cut, 2-core machine under load):
// Dinic 81-113 ms in all over three runs, BK 39-41 ms, every labelling identical; on
// testdata/cabinet (18 cuts, 28749 nodes) Dinic 98 ms, BK 50 ms.
#include <cstdint>
#include <memory>
#include <vector>

namespace jointscan::segmentation {

class BinaryGraphCut {
 public:
  explicit BinaryGraphCut(int nodes);
  ~BinaryGraphCut();

  // Adds cost_0 to labelling node k 0 and cost_1 to labelling it 1 (both >= 0).
  void add_unary(int k, std::int64_t cost_0, std::int64_t cost_1);
  // Adds w (>= 0) to the cost of giving a and b different labels.
  void add_edge(int a, int b, std::int64_t w);

  // A minimising labelling, 0 or 1 per node: label 0 exactly for the nodes reachable from the
  // source in the final residual graph, the smallest label-0 set of all minimisers (the same
  // whatever maximum flow found it; a node tied to nothing is 1). Call once.
  std::vector<std::uint8_t> solve();

 private:
  struct Graph;
  std::unique_ptr<Graph> graph_;
};

}  // namespace jointscan::segmentation
