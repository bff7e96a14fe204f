#pragma once
// OUT_DIR of `jointscan process`, written whole or not at all: every file goes into a
// temporary sibling folder, which replaces OUT_DIR only when everything is written.
#include <string>
#include <utility>
#include <vector>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/pipeline/report.hpp"

namespace jointscan::pipeline {

class StagedFolder {
 public:
  // Creates the temporary sibling of `out_dir` (and out_dir's parent folders). Throws
  // InputError naming `out_dir` when it cannot (permissions, a file in the way).
  explicit StagedFolder(const std::string& out_dir);
  ~StagedFolder();  // removes the temporary folder unless committed
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  std::string file(const std::string& relative) const;  // a path inside the staging folder
  // Moves the staging folder to out_dir, replacing an existing out_dir. Throws InputError.
  void commit();

 private:
  std::string out_dir_, staging_;
  bool committed_ = false;
};

struct ProcessOutputs {
  Report report;
  PointCloud base_mesh, moving_mesh;  // reference frame, colored
  PointCloud axis_mesh;               // empty for a rigid result
  std::vector<std::pair<std::string, PointCloud>> labelled_scans;  // file name, labels+colors
};

// Writes every file of SPEC.md into `folder`: report.json, part_base.ply, part_moving.ply,
// axis.ply (only with an axis), overlay.ply, labels/<scan>.ply, poses.csv; and the robot
// models (model.urdf, model.xml, part_base.stl, part_moving.stl: model_export.hpp) and
// report.html (html_report.hpp).
void write_process_outputs(const StagedFolder& folder, const ProcessOutputs& outputs);

}  // namespace jointscan::pipeline
