#include "jointscan/pipeline/mesh.hpp"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <cmath>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/atomic_file.hpp"

namespace jointscan::pipeline {

namespace {

struct ColorTraits : public OpenMesh::DefaultTraits {
  VertexAttributes(OpenMesh::Attributes::Color);
  FaceAttributes(OpenMesh::Attributes::None);
  EdgeAttributes(OpenMesh::Attributes::None);
  HalfedgeAttributes(OpenMesh::Attributes::None);
};
using ColorMesh = OpenMesh::TriMesh_ArrayKernelT<ColorTraits>;

// The faces of `scan` over the vertices `used`, re-indexed to a compact vertex list.
PointCloud compact(const PointCloud& cloud, const std::vector<Eigen::Vector3i>& faces) {
  std::vector<int> new_index(cloud.size(), -1);
  PointCloud mesh;
  for (const auto& f : faces) {
    Eigen::Vector3i g;
    for (int k = 0; k < 3; ++k) {
      int& n = new_index[f[k]];
      if (n < 0) {
        n = static_cast<int>(mesh.points.size());
        mesh.points.push_back(cloud.points[f[k]]);
        if (cloud.colors.size() == cloud.size()) mesh.colors.push_back(cloud.colors[f[k]]);
      }
      g[k] = n;
    }
    mesh.faces.push_back(g);
  }
  return mesh;
}

}  // namespace

PointCloud organized_mesh(const PointCloud& scan, const std::vector<std::uint8_t>& keep,
                          double max_edge) {
  const double max_edge2 = max_edge * max_edge;
  auto cell = [&](int r, int c) -> int {
    const int i = scan.grid[static_cast<std::size_t>(r) * scan.grid_cols + c];
    return (i >= 0 && i < static_cast<int>(scan.size()) && keep[i]) ? i : -1;
  };
  auto short_edges = [&](int a, int b, int c) {
    const auto& p = scan.points;
    return (p[a] - p[b]).squaredNorm() <= max_edge2 && (p[b] - p[c]).squaredNorm() <= max_edge2 &&
           (p[c] - p[a]).squaredNorm() <= max_edge2;
  };
  std::vector<Eigen::Vector3i> faces;
  for (int r = 0; r + 1 < scan.grid_rows; ++r) {
    for (int c = 0; c + 1 < scan.grid_cols; ++c) {
      const int a = cell(r, c), b = cell(r, c + 1), d = cell(r + 1, c), e = cell(r + 1, c + 1);
      auto add = [&](int i, int j, int k) {
        if (short_edges(i, j, k)) faces.emplace_back(i, j, k);
      };
      // The quad a b / d e splits into (a, d, b) and (b, d, e); with one corner missing the
      // other three still make a triangle. All with the same orientation in the grid.
      const int present = (a >= 0) + (b >= 0) + (d >= 0) + (e >= 0);
      if (present == 4) {
        add(a, d, b);
        add(b, d, e);
      } else if (present == 3) {
        if (a < 0) add(b, d, e);
        else if (b < 0) add(a, d, e);
        else if (d < 0) add(a, e, b);
        else add(a, d, b);
      }
    }
  }
  return compact(scan, faces);
}

PointCloud axis_arrow_mesh(const Eigen::Vector3d& start, const Eigen::Vector3d& end,
                           double radius, const Rgb& color) {
  constexpr int kSides = 24;
  const Eigen::Vector3d dir = (end - start).normalized();
  const Eigen::Vector3d u = dir.unitOrthogonal(), v = dir.cross(u);
  const double head_length = std::min(6.0 * radius, 0.5 * (end - start).norm());
  const Eigen::Vector3d neck = end - head_length * dir;
  PointCloud mesh;
  auto ring = [&](const Eigen::Vector3d& center, double r) {
    const int first = static_cast<int>(mesh.points.size());
    for (int k = 0; k < kSides; ++k) {
      const double a = 2.0 * M_PI * k / kSides;
      mesh.points.push_back(center + r * (std::cos(a) * u + std::sin(a) * v));
    }
    return first;
  };
  auto tip = [&](const Eigen::Vector3d& p) {
    mesh.points.push_back(p);
    return static_cast<int>(mesh.points.size()) - 1;
  };
  const int bottom = ring(start, radius), top = ring(neck, radius);
  const int head = ring(neck, 2.5 * radius);
  const int bottom_center = tip(start), apex = tip(end), head_center = tip(neck);
  for (int k = 0; k < kSides; ++k) {
    const int k1 = (k + 1) % kSides;
    mesh.faces.emplace_back(bottom + k, bottom + k1, top + k1);  // shaft
    mesh.faces.emplace_back(bottom + k, top + k1, top + k);
    mesh.faces.emplace_back(bottom_center, bottom + k1, bottom + k);  // end cap
    mesh.faces.emplace_back(head + k, head + k1, apex);              // cone
    mesh.faces.emplace_back(head_center, head + k1, head + k);       // cone base
  }
  paint(mesh, color);
  return mesh;
}

void append_mesh(PointCloud& mesh, const PointCloud& part) {
  const int offset = static_cast<int>(mesh.points.size());
  mesh.points.insert(mesh.points.end(), part.points.begin(), part.points.end());
  mesh.colors.insert(mesh.colors.end(), part.colors.begin(), part.colors.end());
  for (const auto& f : part.faces) mesh.faces.push_back(f + Eigen::Vector3i::Constant(offset));
}

PointCloud transformed(const PointCloud& cloud, const Eigen::Isometry3d& T_to_from_cloud) {
  PointCloud out = cloud;
  for (auto& p : out.points) p = T_to_from_cloud * p;
  for (auto& n : out.normals) n = T_to_from_cloud.linear() * n;
  return out;
}

void paint(PointCloud& mesh, const Rgb& color) { mesh.colors.assign(mesh.points.size(), color); }

void write_mesh(const std::string& path, const PointCloud& mesh) {
  ColorMesh om;
  std::vector<ColorMesh::VertexHandle> handles;
  handles.reserve(mesh.points.size());
  const bool colored = mesh.colors.size() == mesh.points.size();
  for (std::size_t i = 0; i < mesh.points.size(); ++i) {
    const auto& p = mesh.points[i];
    handles.push_back(om.add_vertex(ColorMesh::Point(p.x(), p.y(), p.z())));
    if (colored) {
      const auto& c = mesh.colors[i];
      om.set_color(handles.back(), ColorMesh::Color(c[0], c[1], c[2]));
    }
  }
  // Faces that OpenMesh cannot add (a non-manifold edge) are dropped silently, not fatal.
  omerr().disable();
  for (const auto& f : mesh.faces) om.add_face(handles[f[0]], handles[f[1]], handles[f[2]]);
  omerr().enable();
  OpenMesh::IO::Options options(OpenMesh::IO::Options::Binary);
  if (colored) options += OpenMesh::IO::Options::VertexColor;
  write_file_atomically(
      path,
      [&](std::ostream& out) {
        if (!OpenMesh::IO::write_mesh(om, out, ".ply", options))
          throw InputError(located(path, 0, "OpenMesh could not write the mesh"));
      },
      /*binary=*/true);
}

}  // namespace jointscan::pipeline
