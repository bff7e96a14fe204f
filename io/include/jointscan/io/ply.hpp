#pragma once
// PLY reading and writing (ASCII, binary little- and big-endian).
#include <cstddef>
#include <string>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan {

enum class PlyEncoding { binary_little_endian, ascii };

struct PlyReadStats {
  std::size_t vertices_in_file = 0;
  std::size_t dropped_nonfinite = 0;  // NaN/inf vertices removed (faces and grid remapped)
};

// Reads vertices (x, y, z as float or double; optional nx ny nz, red green blue,
// confidence, label), faces (triangles; polygons are fanned) and an optional `range_grid`.
// Unknown header lines and unknown elements are skipped. Throws InputError naming `path`
// and the problem for a missing, truncated or malformed file.
PointCloud read_ply(const std::string& path, PlyReadStats* stats = nullptr);

// Writes every non-empty attribute of `cloud`, completely or not at all (temporary + rename).
void write_ply(const std::string& path, const PointCloud& cloud,
               PlyEncoding encoding = PlyEncoding::binary_little_endian);

}  // namespace jointscan
