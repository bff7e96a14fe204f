#pragma once
// OUT_DIR of `jointscan process`, written whole or not at all: every file goes into a
// temporary sibling folder, which replaces OUT_DIR only when everything is written.
//
// Replacing a folder never deletes what jointscan did not write: OUT_DIR may not be the scan
// folder or contain it, and an existing OUT_DIR is replaced only when it is empty or is a
// previous output whose marker file (kOutputMarker, written with every output) lists every
// file in it (docs/file-formats.md#the-output-folder).
#include <string>
#include <utility>
#include <vector>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/pipeline/report.hpp"

namespace jointscan::pipeline {

// The marker file of an output folder: a comment line, then one path (relative to the folder)
// per line of every file jointscan wrote there.
inline constexpr const char* kOutputMarker = ".jointscan-output";

class StagedFolder {
 public:
  // Checks that `out_dir` may be written (see above) without risk to `input_dir` (the folder
  // the inputs are read from; "" for none) and creates a new temporary sibling of `out_dir`
  // (and out_dir's parent folders). Throws InputError naming `out_dir` when it may not or
  // cannot (the input folder, a folder that is not ours, permissions, a file in the way).
  StagedFolder(const std::string& out_dir, const std::string& input_dir);
  ~StagedFolder();  // removes the temporary folder unless committed
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  std::string file(const std::string& relative) const;  // a path inside the staging folder
  // Writes the marker listing the staged files, then moves the staging folder to out_dir,
  // replacing an existing out_dir (checked again, as it may have changed since). Throws
  // InputError.
  void commit();

 private:
  std::string out_dir_, staging_;
  bool committed_ = false;
};

// Throws InputError unless `out_dir` is absent, an empty folder, or a folder whose marker lists
// every file in it; `input_dir` ("" for none) may be neither `out_dir` nor inside it.
void check_replaceable_output(const std::string& out_dir, const std::string& input_dir);

struct ProcessOutputs {
  Report report;
  PointCloud base_mesh, moving_mesh;  // reference frame, colored
  PointCloud axis_mesh;               // empty for a rigid result
  std::vector<std::pair<std::string, PointCloud>> labelled_scans;  // file name, labels+colors
};

// Writes every output file into `folder` (docs/file-formats.md#the-output-folder): report.json,
// part_base.ply, part_moving.ply, axis.ply (only with an axis), overlay.ply,
// labels/<scan>.ply, poses.csv; and the robot models (model.urdf, model.xml, part_base.stl,
// part_moving.stl: model_export.hpp) and report.html (html_report.hpp).
void write_process_outputs(const StagedFolder& folder, const ProcessOutputs& outputs);

}  // namespace jointscan::pipeline
