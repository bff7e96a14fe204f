#pragma once
// Triangle meshes of the outputs (part meshes, the axis arrow, the overlay), held as a
// PointCloud with faces and colors and written through OpenMesh.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan::pipeline {

using Rgb = std::array<std::uint8_t, 3>;

// Organized meshing of a range scan: each 2x2 block of grid cells gives up to two triangles
// over the points with keep[i] != 0, skipping any triangle with an edge longer than
// `max_edge` (depth jumps at silhouettes). Only the vertices used by a face are kept.
PointCloud organized_mesh(const PointCloud& scan, const std::vector<std::uint8_t>& keep,
                          double max_edge);

// Greedy projection triangulation (PCL) of an unorganized cloud with normals; `search_radius`
// bounds the triangle size. For scans without a range grid.
PointCloud greedy_projection_mesh(const PointCloud& cloud, double search_radius);

// A closed arrow along the segment start -> end: a cylinder of `radius` and a cone head of
// 2.5 radius, 6 radius long, ending at `end`.
PointCloud axis_arrow_mesh(const Eigen::Vector3d& start, const Eigen::Vector3d& end,
                           double radius, const Rgb& color);

// Appends `part` to `mesh` (vertices, colors, faces re-indexed).
void append_mesh(PointCloud& mesh, const PointCloud& part);

// Every vertex (and normal) of `cloud` mapped by T_to_from_cloud.
PointCloud transformed(const PointCloud& cloud, const Eigen::Isometry3d& T_to_from_cloud);

// Sets every vertex color to `color`.
void paint(PointCloud& mesh, const Rgb& color);

// Writes a triangle mesh with vertex colors as binary PLY through OpenMesh. Throws
// InputError naming `path` when it cannot be written.
void write_mesh(const std::string& path, const PointCloud& mesh);

}  // namespace jointscan::pipeline
