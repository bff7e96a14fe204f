// jointscan export OUT_DIR: the robot models (URDF, MJCF) of a process output folder, again.
#include <cmath>
#include <filesystem>
#include <iostream>

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/pipeline/model_export.hpp"

namespace jointscan::apps {

namespace fs = std::filesystem;

int run_export(int argc, char** argv) {
  std::string out_dir, urdf, mjcf, frame = "reference", units;
  pipeline::ModelOptions options;
  cli::ArgParser args(
      "export [options] OUT_DIR",
      "Writes the robot models of a `jointscan process` output folder again: model.urdf (URDF)\n"
      "and model.xml (MJCF, MuJoCo), links base and moving joined by the estimated joint, in\n"
      "metres, with STL copies of the part meshes (part_base.stl, part_moving.stl) in OUT_DIR.\n"
      "Without --urdf and --mjcf both models go to OUT_DIR; with either, only the ones named.");
  args.positional("OUT_DIR", "a folder written by `jointscan process` (same version)", &out_dir);
  args.option("--urdf", "FILE", "write the URDF model to FILE", &urdf);
  args.option("--mjcf", "FILE", "write the MJCF model to FILE", &mjcf);
  args.option("--frame", "FRAME",
              "the base link's frame: reference (the reference scan's, default) or base-centroid\n"
              "(the same axes at the base part's centre of mass)",
              &frame);
  args.option("--density", "D", "density of both parts for the inertials, kg/m^3 (default 1000)",
              &options.density_kg_m3);
  args.option("--units", "U", "length unit of the scans, m, cm or mm (default: the report's)", &units);
  args.epilog(
      "Inertials come from the closed part mesh's volume, or its convex hull when the mesh is\n"
      "open; joint limits are the observed range widened by 10% of it at each end; a helical\n"
      "joint is written as revolute (docs/robot-models.md). Exit status: 0 written; 2 OUT_DIR is\n"
      "not a process output of this version, or a bad option (nothing is written then).");
  if (!args.parse(argc, argv)) return 0;
  if (frame == "reference") {
    options.frame = pipeline::ModelFrame::reference;
  } else if (frame == "base-centroid") {
    options.frame = pipeline::ModelFrame::base_centroid;
  } else {
    throw UsageError("--frame: '" + frame + "' is neither reference nor base-centroid");
  }
  if (!(options.density_kg_m3 > 0) || !std::isfinite(options.density_kg_m3))
    throw UsageError("--density: must be a positive number of kg/m^3");
  if (!units.empty() && !pipeline::metres_per_unit(units))
    throw UsageError("--units: '" + units + "' is not m, cm or mm");

  const fs::path dir(out_dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(located(out_dir, 0, "not a folder"));
  const fs::path report_file = dir / "report.json";
  if (!fs::exists(report_file, ec))
    throw InputError(located(out_dir, 0, "not a jointscan process output folder (no report.json)"));
  pipeline::Report report = pipeline::read_report(report_file.string(), JOINTSCAN_VERSION);
  if (!units.empty()) report.units = units;
  const PointCloud base_mesh = read_ply((dir / "part_base.ply").string());
  const PointCloud moving_mesh = read_ply((dir / "part_moving.ply").string());

  if (urdf.empty() && mjcf.empty()) {
    urdf = (dir / "model.urdf").string();
    mjcf = (dir / "model.xml").string();
  }
  for (const std::string& f : {urdf, mjcf}) {  // before anything is written
    if (f.empty()) continue;
    const fs::path parent = fs::absolute(f).parent_path();
    if (!fs::is_directory(parent, ec))
      throw InputError(located(f, 0, "its folder " + parent.string() + " does not exist"));
  }
  pipeline::write_models(report, base_mesh, moving_mesh, options, {out_dir, urdf, mjcf});
  for (const std::string& f : {urdf, mjcf})
    if (!f.empty()) std::cout << f << "\n";
  return 0;
}

}  // namespace jointscan::apps
