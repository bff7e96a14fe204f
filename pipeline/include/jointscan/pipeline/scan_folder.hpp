#pragma once
// The input of `jointscan process`: the *.ply scans of a folder, in lexicographic order.
#include <string>
#include <vector>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/pipeline/progress.hpp"

namespace jointscan::pipeline {

struct ScanFolder {
  std::vector<std::string> files;    // file names (no folder), readable scans only, sorted
  std::vector<PointCloud> clouds;    // one per file, finite points only
  int reference = 0;                 // index of the reference scan in `files`
  std::vector<std::string> warnings; // unreadable scans skipped, points dropped
};

// Reads every *.ply of `folder` (sorted by file name). An unreadable or too small scan (fewer
// than `min_points` points) is skipped with a warning naming it and why. `reference` is a file
// name in the folder or "" for the first readable scan. Throws InputError when the folder
// cannot be listed, when fewer than two scans are readable (naming the skipped ones) and when
// `reference` is not among the readable scans.
ScanFolder read_scan_folder(const std::string& folder, const std::string& reference,
                            std::size_t min_points, const Progress& progress);

}  // namespace jointscan::pipeline
