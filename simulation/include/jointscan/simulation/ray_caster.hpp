#pragma once
// Nearest-hit ray casting against a labelled triangle soup, accelerated by a bounding volume
// hierarchy (binned surface-area-heuristic build, written here: see simulation/README.md for
// why not PCL or Embree). All arithmetic in double precision.
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "jointscan/simulation/triangle_mesh.hpp"

namespace jointscan::sim {

struct RayHit {
  double distance = 0.0;              // along the unit ray direction
  int triangle = -1;                  // index in the caster's input order
  int label = -1;                     // the label of that triangle
  Eigen::Vector3d normal;             // unit geometric normal of the triangle (either side)
};

class RayCaster {
 public:
  RayCaster() = default;
  // `labels` holds one label per triangle of `mesh` (e.g. the part it belongs to).
  RayCaster(const TriangleMesh& mesh, const std::vector<int>& labels);

  // The nearest hit with distance in (0, max_distance], if any. `direction` must be unit.
  std::optional<RayHit> intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                  double max_distance) const;

  std::size_t triangle_count() const { return v0_.size(); }

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int first = 0;   // leaf: first triangle in order_; inner: index of the left child
    int count = 0;   // leaf: number of triangles (> 0); inner: 0
    int right = -1;  // inner: index of the right child
  };
  int build(int first, int count, std::vector<Eigen::Vector3d>& centroids, int depth);

  std::vector<Node> nodes_;
  std::vector<int> order_;                      // triangle indices, grouped by leaf
  std::vector<Eigen::Vector3d> v0_, e1_, e2_;   // per triangle: vertex 0 and two edges
  std::vector<int> labels_;
};

}  // namespace jointscan::sim
