#pragma once
// A `jointscan process` output folder scored against the simulator's ground truth of the scan
// folder it came from (ground_truth.json, the scans' `label` property): the acceptance figures of
// docs/testing.md#acceptance-figures.
//
// Axis direction error: the angle between the true and the estimated axis line. Axis position
// error: the distance from the true axis point (the one nearest the reference scan's moving
// points, as report.json's `point`) to the estimated axis line, as a fraction of the diagonal of the
// bounding box of the reference scan's object points. Joint-angle error: per scan, the
// estimated angle against the true one, both relative to the reference. Labels: the share of
// the points with a true part label (0 base, 1 moving) that the output labels as that part.
// The parts are matched by majority over all scans: the pipeline's base is the part the scans agree on
// most, which need not be the simulator's base; swapping the parts or reversing the axis turns
// every joint angle around.
//
// A prismatic joint's axis is a direction, with no position: there the position figure bounds
// the per-scan displacement error instead (the estimated moving part's translation against the
// base along the estimated axis, from report.json's part poses, against the true offset, as a
// fraction of the diagonal), and the angle figure the moving part's rotation against the base
// in each scan (truly none).
#include <string>
#include <utility>
#include <vector>

namespace jointscan::sim {

struct ProcessScore {
  std::string type;                   // report.json joint type ("rigid": no axis, no angles)
  bool has_axis = false;
  double axis_error_deg = 0;          // when has_axis
  double position_error = 0;          // when has_axis and revolute: in the scans' units
  double position_error_fraction = 0; // position_error / object_diagonal
  bool prismatic = false;             // the true joint slides
  double max_displacement_error_fraction = 0;  // when prismatic and has_axis: worst scan / diagonal
  double object_diagonal = 0;
  std::vector<std::pair<std::string, double>> angle_errors_deg;  // per scan, when has_axis
  double max_angle_error_deg = 0;     // prismatic: the worst rotation of the moving part
  double label_accuracy = 0;          // 0..1
  bool parts_swapped = false;         // the output's base is the simulator's moving part
  std::string true_type;              // ground_truth.json joint_type
  // The report's 1-sigma (joint.uncertainty), when has_axis: axis direction (deg) and axis
  // line across itself (scan units).
  double axis_sigma_deg = 0, point_sigma = 0;
  int scans_left_out = 0;             // scans the output could not place: their points count as unassigned
};

// The acceptance tolerances: a laser scanner's by default (axis 0.5 deg, position 0.5% of the
// diagonal, every angle 0.5 deg, 97% of the labels).
struct ProcessTolerances {
  double axis_deg = 0.5, position_fraction = 0.005, angle_deg = 0.5, label_accuracy = 0.97;
};
// Structured-light and time-of-flight depth cameras: 1 deg, 1%, 1 deg, 95%.
inline constexpr ProcessTolerances kDepthCameraTolerances{1.0, 0.01, 1.0, 0.95};
// Every tolerance `factor` times as wide, the labels' error share (1 - accuracy) too: a result
// beyond twice the figures is a wrong answer, not an inaccurate one.
ProcessTolerances widened(const ProcessTolerances& tolerances, double factor);
bool meets(const ProcessScore& score, const ProcessTolerances& tolerances = {});

// Reads SCAN_DIR/ground_truth.json and its scans, OUT_DIR/report.json and OUT_DIR/labels/ (the
// scans of report.json's input.scans; one it left out has no angle and its points count as
// unassigned, so a result that drops scans is scored, not taken for no result).
// Throws std::runtime_error naming the file when one is missing or does not parse.
ProcessScore score_process_output(const std::string& scan_dir, const std::string& out_dir);

}  // namespace jointscan::sim
