// jointscan process SCAN_DIR -o OUT_DIR: the scan-to-joint pipeline (docs/cli.md#process, docs/pipeline.md).
#include <iostream>
#include <thread>

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/pipeline/process.hpp"

namespace jointscan::apps {

int run_process(int argc, char** argv) {
  pipeline::ProcessOptions options;
  options.threads = static_cast<int>(std::max(1u, std::min(2u, std::thread::hardware_concurrency())));
  cli::ArgParser args(
      "process [options] SCAN_DIR -o OUT_DIR",
      "Range scans of a two-part articulated object -> its joint, a mesh of each part, an axis\n"
      "overlay, per-scan part labels and part poses. SCAN_DIR holds two or more *.ply scans\n"
      "taken at different joint angles (the object may have been moved between scans), read in\n"
      "file-name order; results are in the reference scan's frame and units.");
  args.positional("SCAN_DIR", "folder of *.ply range scans", &options.scan_dir);
  args.option("-o", "OUT_DIR",
              "output folder (required): report.json, part_base.ply, part_moving.ply, axis.ply,\n"
              "overlay.ply, labels/<scan>.ply, poses.csv, model.urdf, model.xml (robot models,\n"
              "with part_base.stl, part_moving.stl); replaced whole at the end",
              &options.out_dir);
  args.option("--reference", "FILE", "the reference scan (a file name in SCAN_DIR; default: the first)",
              &options.reference);
  args.option("--threads", "N", "worker threads (default 2)", &options.threads);
  args.option("--units", "U",
              "length unit of the scans: m (default), cm or mm; the robot models (model.urdf,\n"
              "model.xml) are written in metres from it",
              &options.units);
  args.flag("--quiet", "no progress lines on stderr (warnings are still printed)", &options.quiet);
  args.epilog(
      "Exit status: 0 a joint was found; 1 no joint (no second part or no joint motion: the\n"
      "outputs are written with type \"rigid\") or the scans do not overlap; 2 bad input (fewer\n"
      "than 2 readable scans, an output folder that cannot be written).\n"
      "Open overlay.ply in MeshLab or CloudCompare: base blue, moving part orange, axis red.");
  if (!args.parse(argc, argv)) return 0;
  if (options.out_dir.empty()) throw UsageError("-o OUT_DIR is required");
  if (options.threads < 1) throw UsageError("--threads: must be at least 1");
  if (!pipeline::metres_per_unit(options.units)) throw UsageError("--units: '" + options.units + "' is not m, cm or mm");
  options.version = JOINTSCAN_VERSION;
  const pipeline::ProcessOutcome outcome = pipeline::process_scan_folder(options);
  if (!outcome.no_joint_reason.empty()) throw NoResultError(outcome.no_joint_reason);
  return 0;
}

}  // namespace jointscan::apps
