#pragma once
// A scan session: an articulated object scanned N times at a list of joint values by a range
// sensor that stays put or is carried around the scene (hand-held), the object optionally put
// back on its support in a slightly different place between scans, in a room with an
// optional floor and walls, with the exact ground truth (joint axis in the reference scan's
// frame, part poses, per-point labels). Deterministic given the plan's seed.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "jointscan/io/ply.hpp"
#include "jointscan/simulation/articulated_object.hpp"
#include "jointscan/simulation/range_sensor.hpp"

namespace jointscan::sim {

struct ScanPlan {
  std::vector<double> joint_values;  // native units (rad / length); scan 0 is the reference
  bool table = false;                // a support plate under the object (label 3)
  // The room (label 3, static in the world: with the base unless the object is repositioned):
  // a floor under the object reaching past the sensor, and two walls meeting in a corner
  // behind it (one across the view, one on the sensor's right), 1.5 bounding radii from its
  // centre.
  bool floor = false;
  bool walls = false;
  // Hand-held sensor (scans after the first): the sensor is carried around the static scene,
  // its view direction turned about the up direction uniform in +-handheld_deg and in
  // elevation +-handheld_deg / 3, its distance varied by +-10%, its aim by up to 5% of the
  // bounding radius and its roll by +-5 deg.
  bool handheld = false;
  double handheld_deg = 30.0;
  // Repositioning (scans after the first): yaw about the up direction uniform in +-yaw,
  // tilt about a random horizontal axis uniform in +-tilt, horizontal shift of length
  // uniform in [0, shift] (object units); the object is then set back down on its support.
  bool reposition = false;
  double reposition_yaw_deg = 30.0;
  double reposition_tilt_deg = 0.0;
  double reposition_shift = 0.0;
  std::uint64_t seed = 1;
};

// The bounding sphere of both parts over the given joint values, base frame.
struct ObjectExtent {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
};
ObjectExtent swept_extent(const ArticulatedObject& object, const std::vector<double>& joint_values);

// joint values spread evenly over the object's scan range.
std::vector<double> default_joint_values(const ArticulatedObject& object, int scans);

// A sensor set-up that frames the swept object from `distance` (<= 0: derived so that the
// bounding sphere fills the smaller field of view), with defaults derived from the object's
// size: range limits [0.25, 4] x distance, outliers within 5% of the diameter, 1% dropout,
// 0.2% outliers, no returns beyond 80 deg incidence; then per kind of sensor:
// - laser: noise 1e-3 of the diameter along the ray, constant;
// - structured light: Kinect v1 figures (75 mm baseline, 580 px focal length, disparity noise
//   0.07 px, step 1/8 px), depth-scale error 0.2% per scan, no returns beyond 75 deg;
// - tof: Kinect v2 / Azure Kinect figures (noise 1 mm + 0.1% of the range, flying pixels at
//   half of the edge pixels, multipath bias up to 10 mm within 0.2 m, scale error 0.1%).
// The metric figures are converted with the object's units (metres_per_unit); an object in
// other units throws UsageError for structured light and tof.
struct SensorSetup {
  RangeSensor sensor;
  double distance = 0.0;  // sensor to the centre of the swept bounding sphere
};
SensorSetup default_sensor_setup(const ArticulatedObject& object, const ScanPlan& plan,
                                 const PinholeCamera& camera, double distance = 0.0,
                                 SensorKind kind = SensorKind::laser);

struct SimulatedScan {
  double joint_value = 0.0;
  RigidPose pose_base, pose_moving;  // part model frame -> this scan's (sensor) frame
  RigidPose T_world_from_sensor;     // where the sensor was (moves only when hand-held)
  double depth_scale = 1.0;          // the sensor's depth-scale factor in this scan
  PointCloud cloud;                  // sensor frame, with labels; empty when not scanned
};

struct ScanSession {
  std::vector<SimulatedScan> scans;
  bool scanned = false;           // false: poses and ground truth only
  RigidPose T_world_from_sensor;  // the reference scan's; world = base frame at the nominal placement
  Eigen::Vector3d axis_dir_ref, axis_point_ref;  // the joint in the reference scan's frame
};

// Runs the plan. With `scan_points` false only poses and ground truth are made.
ScanSession simulate_session(const ArticulatedObject& object, const SensorSetup& setup,
                             const ScanPlan& plan, bool scan_points, bool organized);

struct SessionOutput {
  std::string dir;
  PlyEncoding encoding = PlyEncoding::binary_little_endian;
  // poses.txt gets each scan's pose of the moving part seen from the base part (xyzq), with
  // optional noise as in the paper's protocol (add_pose_noise of estimation/pose_simulation).
  double pose_noise_deg = 0.0;
  double pose_noise_translation = 0.0;
};

// Writes scan_NN.ply (when scanned), poses.txt and ground_truth.json into output.dir
// (created if needed), each file completely or not at all.
void write_session(const ScanSession& session, const ArticulatedObject& object,
                   const SensorSetup& setup, const ScanPlan& plan, const SessionOutput& output);

// The file name of scan i of n: scan_00.ply, scan_01.ply, ... (wider when n > 100).
std::string scan_file_name(int i, int n);

}  // namespace jointscan::sim
