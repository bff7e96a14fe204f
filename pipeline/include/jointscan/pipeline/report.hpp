#pragma once
// The results of `jointscan process` and their files: report.json (schema:
// docs/file-formats.md#report-json; written by process, read back by export and the HTML report) and
// poses.csv (the moving part seen from the base, readable by `jointscan estimate`).
#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace jointscan::pipeline {

// The estimated joint in the reference scan's frame and in each part model's frame. The
// part model frames are the reference scan's frame (each part's pose in the reference scan
// is the identity), so axis_base equals axis; they are kept apart as the schema does.
struct JointReport {
  std::string type = "rigid";   // "revolute", another supported type, or "rigid"
  bool has_axis = false;        // false for "rigid": every axis key is null
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // nearest the moving part's centroid
  Eigen::Vector3d axis_moving = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_moving = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_base = Eigen::Vector3d::Zero();
  double angle_range_deg = 0.0;
  double uncertainty_axis_deg = 0.0;  // 1-sigma
  double uncertainty_point = 0.0;     // 1-sigma, units of the input
};

struct ScanReport {
  std::string file;
  double joint_angle_deg = 0.0;  // relative to the reference scan
  Eigen::Isometry3d pose_base = Eigen::Isometry3d::Identity();    // base model -> this scan
  Eigen::Isometry3d pose_moving = Eigen::Isometry3d::Identity();  // moving model -> this scan
  std::size_t points = 0, points_base = 0, points_moving = 0;
  double rms_base = 0.0, rms_moving = 0.0;
  double noise_sigma = 0.0;         // the sensor noise estimated from this scan, input units
  double joint_displacement = 0.0;  // along the axis, relative to the reference, input units
  // Fraction of the part's points within the match distance of the other scans' points of it.
  double overlap_base = 0.0, overlap_moving = 0.0;
};

// How well the scans fit the result (report.json "quality"; docs/file-formats.md): the scales
// the fit check measures the scans' part fits (rms_base, rms_moving) against, and its limit.
struct QualityReport {
  double noise_sigma = 0.0;      // the sensor noise (median over the scans of the local surface fits)
  double chain_agreement = 0.0;  // how closely neighbouring scans agree on the base (robust sigma)
  double max_fit_rms = 0.0;      // the fit check's limit: a part fit beyond it is a wrong pose
  double min_overlap = 0.0;      // a part with points overlapping the others' less is not on them
};

struct Report {
  std::string version;
  std::string folder;
  std::string units = "m";         // length unit of the scans (lengths in the report are in it)
  std::string reference;           // file name of the reference scan
  std::vector<std::string> scans;  // file names of the scans used, in processing order
  JointReport joint;
  std::vector<ScanReport> scan_reports;
  std::size_t base_model_points = 0, moving_model_points = 0;
  QualityReport quality;
  std::vector<std::string> warnings;
};

// report.json as text (every key of the schema; rigid joints have null axis keys).
std::string report_json(const Report& report);

// report.json read back: every key of report_json with its type and size checked, and the
// jointscan_version equal to `expected_version` (another version's schema may differ). Throws
// InputError naming `path` and the first problem. Only a regular file of at most 64 MiB is
// read; limits in docs/robustness.md.
Report read_report(const std::string& path, const std::string& expected_version);

// The same for report.json's text; `source` names it in messages. Throws only InputError.
Report parse_report(const std::string& text, const std::string& source, const std::string& expected_version);

// Metres per unit of a length unit name: "m", "cm" or "mm"; nullopt for any other name.
std::optional<double> metres_per_unit(const std::string& units);

// poses.csv: header file,tx,ty,tz,qx,qy,qz,qw, one row per scan, the pose of the moving
// part seen from the base part, T_base_from_moving = pose_base^-1 * pose_moving.
std::string poses_csv(const Report& report);

}  // namespace jointscan::pipeline
