#include "jointscan/pipeline/scan_folder.hpp"

#include <algorithm>
#include <filesystem>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"

namespace jointscan::pipeline {

namespace fs = std::filesystem;

ScanFolder read_scan_folder(const std::string& folder, const std::string& reference,
                            std::size_t min_points, const Progress& progress) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw InputError(located(folder, 0, "not a folder (expected a folder of *.ply scans)"));
  std::vector<std::string> names;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    if (p.extension() == ".ply" && fs::is_regular_file(p, ec)) names.push_back(p.filename().string());
  }
  if (ec) throw InputError(located(folder, 0, "cannot list the folder: " + ec.message()));
  std::sort(names.begin(), names.end());
  if (names.empty()) throw InputError(located(folder, 0, "no *.ply scans in the folder"));

  ScanFolder scans;
  std::vector<std::string> skipped;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string path = (fs::path(folder) / names[i]).string();
    progress.scan("read", static_cast<int>(i), static_cast<int>(names.size()), names[i]);
    try {
      PlyReadStats stats;
      PointCloud cloud = read_ply(path, &stats);
      if (cloud.size() < min_points)
        throw InputError(located(path, 0, "only " + std::to_string(cloud.size()) +
                                              " valid points (at least " +
                                              std::to_string(min_points) + " needed)"));
      if (stats.dropped_nonfinite > 0)
        scans.warnings.push_back(names[i] + ": dropped " + std::to_string(stats.dropped_nonfinite) +
                                 " non-finite points");
      scans.files.push_back(names[i]);
      scans.clouds.push_back(std::move(cloud));
    } catch (const InputError& e) {
      scans.warnings.push_back(std::string("skipped unreadable scan: ") + e.what());
      skipped.push_back(names[i]);
    }
  }
  for (const auto& w : scans.warnings) progress.warn(w);
  if (scans.files.size() < 2) {
    std::string msg = "need at least 2 readable scans, found " + std::to_string(scans.files.size()) +
                      " of " + std::to_string(names.size()) + " *.ply files";
    if (!skipped.empty()) {
      msg += " (unreadable:";
      for (const auto& s : skipped) msg += " " + s;
      msg += ")";
    }
    throw InputError(located(folder, 0, msg));
  }
  if (!reference.empty()) {
    const std::string name = fs::path(reference).filename().string();
    const auto it = std::find(scans.files.begin(), scans.files.end(), name);
    if (it == scans.files.end())
      throw InputError(located(reference, 0, "--reference is not a readable scan of " + folder));
    scans.reference = static_cast<int>(it - scans.files.begin());
  }
  return scans;
}

}  // namespace jointscan::pipeline
