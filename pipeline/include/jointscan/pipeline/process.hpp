#pragma once
// `jointscan process`: a folder of range scans of a two-part articulated object -> the
// joint, a mesh of each part, an axis overlay, per-scan labels and part poses
// (docs/file-formats.md#the-output-folder).
//
// Stages (docs/pipeline.md, with every decision and its threshold):
//   1. read     every *.ply of the folder; unreadable scans are skipped with a warning.
//   2. geometry point spacing, normals and sensor noise of each scan: every length scale.
//   3. align    the dominant part along a chain of neighbouring scans: each scan onto its
//               neighbour towards the chain's root (the reference) with the robust ICP (from the identity and
//               from a global FPFH/RANSAC pre-alignment; the larger fraction of points landing
//               on the neighbour wins), then onto the neighbour's points of the chained part
//               from that link and from the scan's direct alignment to the reference; the
//               poses compose along the chain. The chained part is the base. Every registration
//               ends with a search for the pose of greatest overlap (robust ICP alone slides
//               along planes) and the ICP once more from there.
//   4. segment  differencing with free-space visibility over all scan pairs (segmentation/).
//   5. track    the moving part across scans (robust ICP on its points against the model
//               merged so far, started from the neighbouring scan's joint motion, and for
//               the first step from turns about the parts' line of contact); then
//               labels and part poses alternate; finally each scan's part points are
//               registered to the other scans' merged part model (leave-one-out).
//   6. estimate the joint from the relative poses (estimation/); a revolute one places every
//               scan as one articulated object (base pose and joint value searched together
//               against both parts' models: pipeline/src/articulated_placement.hpp); refine the
//               part poses under the joint, then free of it for the error bars (the
//               constrained fit's axis reported where the free poses drifted from it); and
//               check it: a joint whose part poses leave a part of some scan more than 2 noise
//               sigmas (RMS) off the other scans' points of it, or that the tracking could not
//               support, is no result.
//   3-6 again   when the part tracking failed, with the chain rooted at another scan (up to
//               three, those mid-sequence first), the results still in the reference's frame:
//               a chain from an end of a sweep (a door closed flush with its frame) can slide.
//   7. write    every output into a temporary sibling of OUT_DIR, renamed at the end.
#include <string>

#include "jointscan/pipeline/report.hpp"

namespace jointscan::pipeline {

// Wall seconds spent in each stage of one run (docs/testing.md#bench_scale), so that a benchmark
// can name the bottleneck. Stages 3 to 6 are summed over every chain tried (`chains`). The
// segmenter's relabellings from part poses count as segment, the pose refinements and the
// articulated placement as refine, the joint fits, rejection and fit check as estimate.
struct StageSeconds {
  double read = 0, geometry = 0, background = 0, align = 0, segment = 0, track = 0, refine = 0, estimate = 0,
         mesh = 0, write = 0;
  int chains = 0;
};

struct ProcessOptions {
  std::string scan_dir;
  std::string out_dir;
  std::string reference;  // file name of the reference scan, "" = the first one
  int threads = 2;
  bool quiet = false;     // no progress lines (warnings are still printed)
  std::string version;    // jointscan_version of report.json
  std::string units = "m";  // length unit of the scans: m, cm or mm (report.json's units)
  // Points per scan up to which a scan is worked on whole; a larger one is sampled down to about
  // this many (docs/pipeline.md#working-resolution). The stages' costs grow with the points (the
  // segmentation's with the points times the scans); registration uses 4000 per scan anyway, and
  // the labels and meshes go back to full resolution. The default lies above the largest scans of
  // the test and evaluation sets (the dishwasher's 640 x 480 views, up to ~60k points), whose
  // results therefore stay what they were: at 20000 the dishwasher's chain failed from every root.
  std::size_t working_points = 80000;
  // Where the stage times are added up while the run goes (ProcessOutcome::seconds at the end),
  // so that a benchmark sees them in a run it stops; none when null.
  StageSeconds* running_seconds = nullptr;
};

struct ProcessOutcome {
  Report report;
  // Empty when a joint was found. Otherwise the one-line reason why there is no joint
  // (no second part, no joint motion): the outputs are still written, with type "rigid".
  std::string no_joint_reason;
  StageSeconds seconds;
};

// Runs every stage and writes OUT_DIR. Throws InputError for unreadable input (fewer than two
// readable scans, an output folder that cannot be written) and NoResultError when the scans do
// not overlap (naming them); OUT_DIR is then left as it was.
ProcessOutcome process_scan_folder(const ProcessOptions& options);

}  // namespace jointscan::pipeline
