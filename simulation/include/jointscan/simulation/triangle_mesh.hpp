#pragma once
// Triangle meshes for the simulated scenes: loading (STL/OBJ/PLY/OFF via OpenMesh), rigid
// placement, and the primitive solids the built-in objects are made of.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "jointscan/core/rotation.hpp"

namespace jointscan::sim {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices, counter-clockwise = outside

  bool empty() const { return triangles.empty(); }
};

// Reads a triangle mesh file (any format OpenMesh reads: STL, OBJ, PLY, OFF; polygons are
// fanned). Throws InputError naming `path` when it is missing, unreadable or has no triangles.
TriangleMesh load_mesh(const std::string& path);

// p -> pose.R * p + pose.t for every vertex.
TriangleMesh transformed(const TriangleMesh& mesh, const RigidPose& pose);

// Appends `other` to `mesh` (indices shifted).
void append(TriangleMesh& mesh, const TriangleMesh& other);

// Axis-aligned bounding box of the vertices (min, max); both zero for an empty mesh.
std::pair<Eigen::Vector3d, Eigen::Vector3d> bounding_box(const TriangleMesh& mesh);

// A closed axis-aligned box.
TriangleMesh make_box(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner);

// A closed convex hexahedron from its 8 corners: bottom face c[0..3] and top face c[4..7],
// both listed counter-clockwise seen from above (c[i+4] above c[i]).
TriangleMesh make_hexahedron(const std::vector<Eigen::Vector3d>& corners);

// A closed cylinder of `radius` about the z axis through (center.x, center.y) from z0 to z1,
// with `segments` sides.
TriangleMesh make_cylinder(const Eigen::Vector3d& center, double radius, double z0, double z1,
                           int segments);

// A closed UV sphere with `rings` x `segments` quads (2 triangles each, fans at the poles).
TriangleMesh make_sphere(const Eigen::Vector3d& center, double radius, int rings, int segments);

}  // namespace jointscan::sim
