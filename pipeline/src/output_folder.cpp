#include "jointscan/pipeline/output_folder.hpp"

#include <unistd.h>

#include <filesystem>

#include "jointscan/errors.hpp"
#include "jointscan/io/atomic_file.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/pipeline/html_report.hpp"
#include "jointscan/pipeline/mesh.hpp"
#include "jointscan/pipeline/model_export.hpp"

namespace jointscan::pipeline {

namespace fs = std::filesystem;

namespace {
fs::path sibling(const fs::path& out, const std::string& tag) {
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  return parent / ("." + out.filename().string() + "." + tag + "-" + std::to_string(::getpid()));
}
}  // namespace

StagedFolder::StagedFolder(const std::string& out_dir) {
  fs::path out = fs::path(out_dir).lexically_normal();
  if (out.filename().empty()) out = out.parent_path();  // "dir/" -> "dir"
  out_dir_ = out.string();
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw InputError(located(out_dir_, 0, "output path exists and is not a folder"));
  staging_ = sibling(out, "tmp").string();
  fs::remove_all(staging_, ec);
  if (!fs::create_directories(fs::path(staging_) / "labels", ec) || ec)
    throw InputError(located(out_dir_, 0, "cannot create the output folder" +
                                               (ec ? ": " + ec.message() : std::string())));
}

StagedFolder::~StagedFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

std::string StagedFolder::file(const std::string& relative) const {
  return (fs::path(staging_) / relative).string();
}

void StagedFolder::commit() {
  std::error_code ec;
  const fs::path old = sibling(out_dir_, "old");
  const bool replacing = fs::exists(out_dir_, ec);
  if (replacing) {
    fs::remove_all(old, ec);
    fs::rename(out_dir_, old, ec);
    if (ec) throw InputError(located(out_dir_, 0, "cannot replace the folder: " + ec.message()));
  }
  fs::rename(staging_, out_dir_, ec);
  if (ec) {
    std::error_code ignored;
    if (replacing) fs::rename(old, out_dir_, ignored);
    throw InputError(located(out_dir_, 0, "cannot move the results into place: " + ec.message()));
  }
  committed_ = true;
  if (replacing) fs::remove_all(old, ec);
}

void write_process_outputs(const StagedFolder& folder, const ProcessOutputs& outputs) {
  const Report& report = outputs.report;
  write_file_atomically(folder.file("report.json"),
                        [&](std::ostream& out) { out << report_json(report); });
  write_file_atomically(folder.file("poses.csv"),
                        [&](std::ostream& out) { out << poses_csv(report); });
  write_mesh(folder.file("part_base.ply"), outputs.base_mesh);
  write_mesh(folder.file("part_moving.ply"), outputs.moving_mesh);
  PointCloud overlay = outputs.base_mesh;
  append_mesh(overlay, outputs.moving_mesh);
  if (!outputs.axis_mesh.points.empty()) {
    write_mesh(folder.file("axis.ply"), outputs.axis_mesh);
    append_mesh(overlay, outputs.axis_mesh);
  }
  write_mesh(folder.file("overlay.ply"), overlay);
  for (const auto& [name, cloud] : outputs.labelled_scans)
    write_ply(folder.file("labels/" + name), cloud);
  write_models(report, outputs.base_mesh, outputs.moving_mesh, {},
               {folder.file(""), folder.file("model.urdf"), folder.file("model.xml")});
  write_file_atomically(folder.file("report.html"), [&](std::ostream& out) {
    out << report_html(report, outputs.base_mesh, outputs.moving_mesh, outputs.labelled_scans);
  });
}

}  // namespace jointscan::pipeline
