#pragma once
// PLY reading and writing (ASCII, binary little- and big-endian).
//
// Hand-written rather than PCL's or OpenMesh's reader, because:
// - io/ sits below registration and simulation and stays free of PCL (slow to compile, and
//   its PLYReader prints to the console and returns -1 instead of saying what is wrong);
// - PCL's reader does understand the Stanford `range_grid`, but turns such a scan into an
//   organized rows x cols cloud with NaN holes, so the file's vertex order and count are lost
//   (we keep the vertices as they are plus a grid of vertex indices); OpenMesh's reader
//   builds a half-edge mesh, drops unknown elements silently and exposes `label` /
//   `confidence` only as custom properties;
// - neither checks truncated data or counts that do not match against the header;
// - one pass over a memory buffer reads > 5 M vertices/s binary and > 1 M/s ASCII
//   (see tests/test_ply.cpp for the property checks; speed is measured by bench_registration).
#include <cstddef>
#include <string>
#include <string_view>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan {

enum class PlyEncoding { binary_little_endian, ascii, binary_big_endian };

struct PlyReadStats {
  std::size_t vertices_in_file = 0;
  std::size_t dropped_nonfinite = 0;  // NaN/inf vertices removed (faces and grid remapped)
};

struct PlyReadOptions {
  // Only the vertex element: faces, the range grid and everything after the vertex element
  // are neither read nor checked (for a caller that needs the points alone; a Stanford scan's
  // ASCII range grid is half of its file). Elements before the vertex element are still
  // scanned, as in ASCII only their data says where they end.
  bool vertices_only = false;
};

// Reads vertices (x, y, z as float or double; optional nx ny nz, red green blue,
// confidence, label), faces (triangles; polygons are fanned) and an optional `range_grid`.
// Unknown header lines and unknown elements are skipped. Throws InputError naming `path`
// and the problem for a missing, truncated or malformed file.
PointCloud read_ply(const std::string& path, PlyReadStats* stats = nullptr,
                    const PlyReadOptions& options = {});

// The same for the bytes of a PLY file already in memory; `source` names it in messages.
// No input of n bytes makes it allocate more than a small multiple of n (plus a constant),
// and it only throws InputError (docs/robustness.md).
PointCloud parse_ply(std::string_view bytes, const std::string& source,
                     PlyReadStats* stats = nullptr, const PlyReadOptions& options = {});

// Writes every non-empty attribute of `cloud`, completely or not at all (temporary + rename).
// x, y, z are written as double (lossless); normals and confidence as float.
void write_ply(const std::string& path, const PointCloud& cloud,
               PlyEncoding encoding = PlyEncoding::binary_little_endian);

}  // namespace jointscan
