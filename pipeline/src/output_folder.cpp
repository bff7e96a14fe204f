#include "jointscan/pipeline/output_folder.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <set>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/atomic_file.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/pipeline/html_report.hpp"
#include "jointscan/pipeline/mesh.hpp"
#include "jointscan/pipeline/model_export.hpp"

namespace jointscan::pipeline {

namespace fs = std::filesystem;

namespace {

// A new, empty sibling folder of `out` named ".NAME.TAG-PID[-K]": created here, so that
// removing it later removes only what we put there.
fs::path new_sibling(const fs::path& out, const std::string& tag) {
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  const std::string stem = "." + out.filename().string() + "." + tag + "-" + std::to_string(::getpid());
  for (int k = 0; k < 1000; ++k) {
    const fs::path candidate = parent / (k == 0 ? stem : stem + "-" + std::to_string(k));
    if (fs::create_directory(candidate, ec)) return candidate;
    if (ec) break;  // not "exists": permissions, a file in the way
  }
  throw InputError(located(out.string(), 0, "cannot create the output folder (a new folder beside it)" +
                                                (ec ? ": " + ec.message() : std::string())));
}

// True when `inner` is `outer` or lies inside it (both absolute and normal).
bool is_within(const fs::path& inner, const fs::path& outer) {
  auto o = outer.begin(), i = inner.begin();
  for (; o != outer.end(); ++o, ++i)
    if (o->empty()) continue;  // a trailing separator
    else if (i == inner.end() || *i != *o) return false;
  return true;
}

fs::path resolved(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  return (ec ? fs::absolute(path).lexically_normal() : p);
}

// The files a marker lists (relative paths), or nullopt without a readable marker.
std::optional<std::set<std::string>> marked_files(const fs::path& dir) {
  std::ifstream in(dir / kOutputMarker);
  if (!in) return std::nullopt;
  std::set<std::string> files;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') files.insert(line);
  return files;
}

// Every regular file and link under `dir`, relative to it; other entries (folders excepted)
// are reported as foreign with a trailing "?".
std::vector<std::string> files_under(const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::none, ec), end; !ec && it != end;
       it.increment(ec)) {
    const fs::file_status st = it->symlink_status(ec);
    if (fs::is_directory(st)) continue;
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    files.push_back(fs::is_regular_file(st) ? rel : rel + "?");
  }
  if (ec) throw InputError(located(dir.string(), 0, "cannot list the output folder: " + ec.message()));
  return files;
}

}  // namespace

void check_replaceable_output(const std::string& out_dir, const std::string& input_dir) {
  const fs::path out = resolved(out_dir);
  if (!input_dir.empty()) {
    const fs::path in = resolved(input_dir);
    if (is_within(in, out))
      throw InputError(located(out_dir, 0, in == out ? "is the scan folder: the outputs would replace the scans; "
                                                       "choose another output folder"
                                                     : "contains the scan folder " + input_dir +
                                                           ": replacing it would delete the scans; choose "
                                                           "another output folder"));
  }
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(out, ec);
  if (!fs::exists(st)) return;
  if (!fs::is_directory(st)) throw InputError(located(out_dir, 0, "output path exists and is not a folder"));
  const std::vector<std::string> present = files_under(out);
  if (present.empty()) return;
  const auto marked = marked_files(out);
  if (!marked)
    throw InputError(located(out_dir, 0, "is a folder that jointscan did not write (not empty, no " +
                                             std::string(kOutputMarker) +
                                             " marker): it is not replaced; choose a new or empty output folder"));
  for (const std::string& f : present)
    if (f != kOutputMarker && !marked->count(f))
      throw InputError(located(out_dir, 0, "holds " + f + ", which jointscan did not write: the folder is not "
                                           "replaced; move that file away or choose another output folder"));
}

StagedFolder::StagedFolder(const std::string& out_dir, const std::string& input_dir) {
  fs::path out = fs::path(out_dir).lexically_normal();
  if (out.filename().empty()) out = out.parent_path();  // "dir/" -> "dir"
  if (out.filename() == "." || out.filename() == "..") out = resolved(out_dir);  // "dir/." -> its name
  out_dir_ = out.string();
  check_replaceable_output(out_dir_, input_dir);
  staging_ = new_sibling(out, "tmp").string();
  std::error_code ec;
  if (!fs::create_directory(fs::path(staging_) / "labels", ec) || ec)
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
  const std::vector<std::string> staged = files_under(staging_);
  write_file_atomically(file(kOutputMarker), [&](std::ostream& out) {
    out << "# written by jointscan; this folder is replaced whole by the next output written here\n";
    for (const std::string& f : staged) out << f << '\n';
  });
  check_replaceable_output(out_dir_, "");  // it may have changed during the run
  std::error_code ec;
  const bool replacing = fs::exists(out_dir_, ec);
  fs::path old;
  if (replacing) {
    old = new_sibling(out_dir_, "old");
    fs::rename(out_dir_, old / "previous", ec);
    if (ec) throw InputError(located(out_dir_, 0, "cannot replace the folder: " + ec.message()));
  }
  fs::rename(staging_, out_dir_, ec);
  if (ec) {
    std::error_code ignored;
    if (replacing) fs::rename(old / "previous", out_dir_, ignored);
    fs::remove(old, ignored);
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
