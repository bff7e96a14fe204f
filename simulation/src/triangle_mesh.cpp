#include "jointscan/simulation/triangle_mesh.hpp"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <cmath>
#include <filesystem>

#include "jointscan/core/errors.hpp"

namespace jointscan::sim {

TriangleMesh load_mesh(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(located(path, 0, "mesh file not found"));
  OpenMesh::PolyMesh_ArrayKernelT<> poly;
  if (!OpenMesh::IO::read_mesh(poly, path))
    throw InputError(located(path, 0, "cannot read mesh (not a valid STL/OBJ/PLY/OFF file?)"));
  TriangleMesh mesh;
  mesh.vertices.reserve(poly.n_vertices());
  for (const auto vh : poly.vertices()) {
    const auto& p = poly.point(vh);
    mesh.vertices.emplace_back(p[0], p[1], p[2]);
  }
  for (const auto fh : poly.faces()) {
    std::vector<int> ring;
    for (const auto vh : poly.fv_range(fh)) ring.push_back(vh.idx());
    for (std::size_t k = 1; k + 1 < ring.size(); ++k)  // fan polygons into triangles
      mesh.triangles.emplace_back(ring[0], ring[k], ring[k + 1]);
  }
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) throw InputError(located(path, 0, "mesh has non-finite vertex coordinates"));
  if (mesh.triangles.empty()) throw InputError(located(path, 0, "mesh has no faces"));
  return mesh;
}

TriangleMesh transformed(const TriangleMesh& mesh, const RigidPose& pose) {
  TriangleMesh out = mesh;
  for (auto& v : out.vertices) v = pose.R * v + pose.t;
  return out;
}

void append(TriangleMesh& mesh, const TriangleMesh& other) {
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) mesh.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> bounding_box(const TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return {lo, hi};
}

TriangleMesh make_hexahedron(const std::vector<Eigen::Vector3d>& c) {
  TriangleMesh m;
  m.vertices = c;
  auto quad = [&m](int a, int b, int cc, int d) {  // counter-clockwise seen from outside
    m.triangles.emplace_back(a, b, cc);
    m.triangles.emplace_back(a, cc, d);
  };
  quad(0, 3, 2, 1);  // bottom (seen from below)
  quad(4, 5, 6, 7);  // top
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    quad(i, j, j + 4, i + 4);
  }
  return m;
}

TriangleMesh make_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return make_hexahedron({{lo.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), lo.z()},
                          {hi.x(), hi.y(), lo.z()}, {lo.x(), hi.y(), lo.z()},
                          {lo.x(), lo.y(), hi.z()}, {hi.x(), lo.y(), hi.z()},
                          {hi.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), hi.z()}});
}

TriangleMesh make_cylinder(const Eigen::Vector3d& center, double radius, double z0, double z1,
                           int segments) {
  TriangleMesh m;
  const int n = segments;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * M_PI * k / n;
    const double x = center.x() + radius * std::cos(a), y = center.y() + radius * std::sin(a);
    m.vertices.emplace_back(x, y, z0);
    m.vertices.emplace_back(x, y, z1);
  }
  const int bottom = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(center.x(), center.y(), z0);
  m.vertices.emplace_back(center.x(), center.y(), z1);
  for (int k = 0; k < n; ++k) {
    const int j = (k + 1) % n;
    m.triangles.emplace_back(2 * k, 2 * j, 2 * j + 1);
    m.triangles.emplace_back(2 * k, 2 * j + 1, 2 * k + 1);
    m.triangles.emplace_back(bottom, 2 * j, 2 * k);
    m.triangles.emplace_back(bottom + 1, 2 * k + 1, 2 * j + 1);
  }
  return m;
}

TriangleMesh make_sphere(const Eigen::Vector3d& center, double radius, int rings, int segments) {
  TriangleMesh m;
  m.vertices.push_back(center + Eigen::Vector3d(0, 0, radius));
  for (int r = 1; r < rings; ++r) {
    const double polar = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double az = 2.0 * M_PI * s / segments;
      m.vertices.push_back(center + radius * Eigen::Vector3d(std::sin(polar) * std::cos(az),
                                                             std::sin(polar) * std::sin(az),
                                                             std::cos(polar)));
    }
  }
  const int south = static_cast<int>(m.vertices.size());
  m.vertices.push_back(center - Eigen::Vector3d(0, 0, radius));
  auto ring_vertex = [segments](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) {
    m.triangles.emplace_back(0, ring_vertex(1, s), ring_vertex(1, s + 1));
    m.triangles.emplace_back(south, ring_vertex(rings - 1, s + 1), ring_vertex(rings - 1, s));
    for (int r = 1; r + 1 < rings; ++r) {
      m.triangles.emplace_back(ring_vertex(r, s), ring_vertex(r + 1, s), ring_vertex(r + 1, s + 1));
      m.triangles.emplace_back(ring_vertex(r, s), ring_vertex(r + 1, s + 1), ring_vertex(r, s + 1));
    }
  }
  return m;
}

}  // namespace jointscan::sim
