#pragma once
// Exact minimiser of a binary labelling energy on a graph,
//   E(l) = sum_k cost_k(l_k) + sum_(a,b) w_ab [l_a != l_b],   w_ab >= 0,
// as the minimum s-t cut of the graph with a source arc per node of capacity cost_k(1) and a
// sink arc of capacity cost_k(0) (Greig, Porteous & Seheult 1989), found by Dinic's maximum
// flow. Integer capacities keep the flow exact.
#include <cstdint>
#include <vector>

namespace jointscan::segmentation {

class BinaryGraphCut {
 public:
  explicit BinaryGraphCut(int nodes);

  // Adds cost_0 to labelling node k 0 and cost_1 to labelling it 1 (both >= 0).
  void add_unary(int k, std::int64_t cost_0, std::int64_t cost_1);
  // Adds w (>= 0) to the cost of giving a and b different labels.
  void add_edge(int a, int b, std::int64_t w);

  // A minimising labelling, 0 or 1 per node (label 0 exactly for the nodes reachable from the
  // source in the final residual graph: a node tied to nothing is 1). Call once.
  std::vector<std::uint8_t> solve();

 private:
  struct Arc {
    int to;
    std::int64_t residual;
  };
  void add_arc_pair(int a, int b, std::int64_t ab, std::int64_t ba);
  bool levels_from_source();
  std::int64_t push(int v, std::int64_t limit);

  int source_, sink_;
  std::vector<std::vector<int>> arcs_of_;  // per node, indices into arcs_ (pairs: k, k ^ 1)
  std::vector<Arc> arcs_;
  std::vector<int> level_, next_arc_;
};

}  // namespace jointscan::segmentation
