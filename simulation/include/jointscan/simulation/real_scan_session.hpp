#pragma once
// Semi-real scan sets: real range scans of one rigid object with their registration (as the
// Stanford repository's bun.conf), a part of it cut off by a plane or a box and turned about
// a hinge (or slid) by a known amount per scan. Real sampling and noise, exact joint truth:
// every point of the part is its original point moved rigidly, every other point unchanged.
// No visibility is recomputed (a moved part may hide or show what the sensor did not see).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "jointscan/simulation/articulated_object.hpp"
#include "jointscan/simulation/scan_session.hpp"

namespace jointscan::sim {

// Which points move, in the common frame of the registration.
struct PartCut {
  enum class Shape { plane, box } shape = Shape::plane;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // plane: a point on it; box: min corner
  Eigen::Vector3d b = Eigen::Vector3d::UnitZ(); // plane: normal (the moving side); box: max corner
  bool contains(const Eigen::Vector3d& p_common) const;
};

// "plane:PX,PY,PZ,NX,NY,NZ" or "box:X0,Y0,Z0,X1,Y1,Z1"; throws UsageError otherwise.
PartCut parse_part_cut(const std::string& spec);

// One registered scan: a file and the pose taking its points into the common frame.
struct RegisteredScan {
  std::string file;             // path
  RigidPose T_common_from_scan;
};

// Reads a registration in the Stanford `.conf` form: lines `bmesh FILE tx ty tz qx qy qz qw`
// meaning p_common = R(q)^T p + t (other lines, e.g. `camera`, ignored); FILE is taken
// relative to `scan_dir`. Throws InputError naming the file when it has no bmesh line or a
// malformed one.
std::vector<RegisteredScan> read_stanford_conf(const std::string& conf_path, const std::string& scan_dir);

struct RealScanPlan {
  std::vector<RegisteredScan> scans;  // scan 0 is the reference
  PartCut cut;
  Joint joint;                        // in the common frame; values in `joint_values`
  std::vector<double> joint_values;   // one per scan, native units (rad / length)
  std::string name = "from-scans", units = "m";
};

// The moved scan set, each scan in its own sensor frame, with ground truth as the simulator's
// (`pose_base` = scan <- common frame, `pose_moving` = that after the joint motion; the base
// part's model frame is the common frame). Throws InputError for an unreadable scan or a
// cut that leaves one part empty in every scan.
ScanSession session_from_real_scans(const RealScanPlan& plan);

// Writes the scans, poses.txt and ground_truth.json (as write_session, with a `source` block
// naming the scans and the cut instead of a sensor) into output.dir.
void write_real_scan_session(const ScanSession& session, const RealScanPlan& plan, const SessionOutput& output);

// The object the ground truth describes: the plan's name, units and joint (no meshes).
ArticulatedObject described_object(const RealScanPlan& plan);

}  // namespace jointscan::sim
