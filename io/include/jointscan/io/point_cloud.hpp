#pragma once
// The in-memory form of a scan or mesh as read from / written to PLY. Plain value type;
// PCL types are made from it at the edges of the libraries that need them.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace jointscan {

struct PointCloud {
  std::vector<Eigen::Vector3d> points;                  // vertex x, y, z (units of the file)
  std::vector<Eigen::Vector3d> normals;                 // empty, or one unit normal per point
  std::vector<std::array<std::uint8_t, 3>> colors;      // empty, or one RGB per point
  std::vector<float> confidence;                        // empty, or one per point
  std::vector<std::int32_t> labels;                     // empty, or one per point (`label`)
  std::vector<Eigen::Vector3i> faces;                   // triangles, indices into points
  // Organized range grid (as the Stanford `range_grid` element): grid_rows x grid_cols cells
  // in row-major order, each the index of the point it holds or -1 for no return.
  int grid_rows = 0;
  int grid_cols = 0;
  std::vector<std::int32_t> grid;

  std::size_t size() const { return points.size(); }
  bool has_normals() const { return !points.empty() && normals.size() == points.size(); }
  bool has_grid() const { return grid_rows > 0 && grid_cols > 0; }
};

}  // namespace jointscan
