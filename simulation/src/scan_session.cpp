#include "jointscan/simulation/scan_session.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/estimation/pose_simulation.hpp"
#include "jointscan/io/atomic_file.hpp"
#include "jointscan/io/json_eigen.hpp"
#include "scan_set_files.hpp"

namespace jointscan::sim {

namespace {

constexpr double kDeg = M_PI / 180.0;

RigidPose compose(const RigidPose& a, const RigidPose& b) { return {a.R * b.R, a.R * b.t + a.t}; }
RigidPose inverse(const RigidPose& a) { return {a.R.transpose(), -a.R.transpose() * a.t}; }

// Sensor at `target` + distance * view direction, looking at `target`, image up = `up`.
RigidPose sensor_placement(const Eigen::Vector3d& view_direction, const Eigen::Vector3d& object_up,
                           const Eigen::Vector3d& target, double distance) {
  const Eigen::Vector3d z = -view_direction;  // optical axis
  Eigen::Vector3d up = object_up - object_up.dot(z) * z;
  if (up.norm() < 1e-6) up = any_perpendicular(z);
  const Eigen::Vector3d y = -up.normalized();        // image rows grow downwards
  const Eigen::Vector3d x = y.cross(z);
  RigidPose T;
  T.R.col(0) = x;
  T.R.col(1) = y;
  T.R.col(2) = z;
  T.t = target + distance * view_direction;
  return T;
}

// A hand-held sensor's place for one scan (see ScanPlan::handheld).
RigidPose handheld_placement(const ArticulatedObject& object, const ObjectExtent& extent, const ScanPlan& plan,
                             double distance, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  const double azimuth = sym(rng) * plan.handheld_deg * kDeg, elevation = sym(rng) * plan.handheld_deg / 3.0 * kDeg;
  const double range_factor = 1.0 + 0.1 * sym(rng), roll = sym(rng) * 5.0 * kDeg;
  const Eigen::Vector3d aim_offset = 0.05 * extent.radius * Eigen::Vector3d(sym(rng), sym(rng), sym(rng));
  Eigen::Vector3d view = rotation_about(object.up, azimuth) * object.view_direction;
  const Eigen::Vector3d side = object.up.cross(view);
  if (side.norm() > 1e-6) view = rotation_about(side.normalized(), -elevation) * view;
  RigidPose T = sensor_placement(view.normalized(), object.up, extent.center + aim_offset, range_factor * distance);
  T.R = T.R * rotation_about(Eigen::Vector3d::UnitZ(), roll);
  return T;
}

double lowest_height(const TriangleMesh& mesh, const RigidPose& pose, const Eigen::Vector3d& up) {
  double h = std::numeric_limits<double>::infinity();
  for (const auto& v : mesh.vertices) h = std::min(h, up.dot(pose.R * v + pose.t));
  return h;
}

// Where the object stands for one scan (world frame = base frame at the nominal placement).
RigidPose random_placement(const ArticulatedObject& object, const ObjectExtent& extent,
                           const ScanPlan& plan, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> sym(-1.0, 1.0), unit(0.0, 1.0);
  const Eigen::Vector3d& up = object.up;
  const double yaw = sym(rng) * plan.reposition_yaw_deg * kDeg;
  const double tilt = sym(rng) * plan.reposition_tilt_deg * kDeg;
  const double tilt_azimuth = unit(rng) * 2.0 * M_PI, shift_azimuth = unit(rng) * 2.0 * M_PI;
  const double shift = unit(rng) * plan.reposition_shift;
  const Eigen::Vector3d e1 = any_perpendicular(up), e2 = up.cross(e1);
  const Eigen::Vector3d tilt_axis = std::cos(tilt_azimuth) * e1 + std::sin(tilt_azimuth) * e2;
  RigidPose pose;
  pose.R = rotation_about(tilt_axis, tilt) * rotation_about(up, yaw);
  pose.t = extent.center - pose.R * extent.center +
           shift * (std::cos(shift_azimuth) * e1 + std::sin(shift_azimuth) * e2);
  // Set it back down: its lowest base point on the support height of the nominal placement.
  pose.t += (lowest_height(object.base, RigidPose(), up) - lowest_height(object.base, pose, up)) * up;
  return pose;
}

// A horizontal square of half size `half` at the base's lowest height under the centre.
TriangleMesh support_square(const ArticulatedObject& object, const ObjectExtent& extent, double half) {
  const Eigen::Vector3d& up = object.up;
  const double height = lowest_height(object.base, RigidPose(), up);
  const Eigen::Vector3d c = extent.center + (height - up.dot(extent.center)) * up;
  const Eigen::Vector3d e1 = any_perpendicular(up) * half, e2 = up.cross(e1);
  TriangleMesh plate;
  plate.vertices = {c - e1 - e2, c + e1 - e2, c + e1 + e2, c - e1 + e2};
  plate.triangles = {{0, 1, 2}, {0, 2, 3}};
  return plate;
}

// The room's walls (see ScanPlan::walls): rectangles standing on the floor, `reach` wide on
// either side and `reach` high, one behind the object and one `side` from its centre to the
// sensor's right.
TriangleMesh room_walls(const ArticulatedObject& object, const ObjectExtent& extent, double reach, double side) {
  const Eigen::Vector3d& up = object.up;
  Eigen::Vector3d towards_sensor = object.view_direction - object.view_direction.dot(up) * up;
  if (towards_sensor.norm() < 1e-6) towards_sensor = any_perpendicular(up);
  towards_sensor.normalize();
  const Eigen::Vector3d right = up.cross(towards_sensor);  // the sensor's image +x
  const double floor_height = lowest_height(object.base, RigidPose(), up);
  const Eigen::Vector3d foot = extent.center + (floor_height - up.dot(extent.center)) * up;
  TriangleMesh walls;
  // wall through `base_point` spanning `along` both ways, from the floor up to `reach`.
  auto add_wall = [&](const Eigen::Vector3d& base_point, const Eigen::Vector3d& along) {
    TriangleMesh w;
    w.vertices = {base_point - reach * along, base_point + reach * along, base_point + reach * along + reach * up,
                  base_point - reach * along + reach * up};
    w.triangles = {{0, 1, 2}, {0, 2, 3}};
    append(walls, w);
  };
  add_wall(foot - 1.5 * extent.radius * towards_sensor, right);
  add_wall(foot + side * right, towards_sensor);
  return walls;
}

}  // namespace

ObjectExtent swept_extent(const ArticulatedObject& object, const std::vector<double>& joint_values) {
  std::vector<Eigen::Vector3d> points = object.base.vertices;
  for (double q : joint_values) {
    const RigidPose m = moving_in_base(object.joint, q);
    for (const auto& v : object.moving.vertices) points.push_back(m.R * v + m.t);
  }
  Eigen::Vector3d lo = points.front(), hi = lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  ObjectExtent e;
  e.center = 0.5 * (lo + hi);
  for (const auto& p : points) e.radius = std::max(e.radius, (p - e.center).norm());
  return e;
}

std::vector<double> default_joint_values(const ArticulatedObject& object, int scans) {
  std::vector<double> values;
  for (int i = 0; i < scans; ++i)
    values.push_back(scans == 1 ? object.scan_min
                                : object.scan_min + (object.scan_max - object.scan_min) * i / (scans - 1));
  return values;
}

SensorSetup default_sensor_setup(const ArticulatedObject& object, const ScanPlan& plan,
                                 const PinholeCamera& camera, double distance, SensorKind kind) {
  const ObjectExtent extent = swept_extent(object, plan.joint_values);
  const double diameter = 2.0 * extent.radius;
  SensorSetup s;
  s.sensor.camera = camera;
  // The smaller half field of view must hold the bounding sphere (plus any shift).
  const double half_fov = std::atan(0.5 * std::min(camera.width, camera.height) / camera.focal_px());
  const double radius = extent.radius * (plan.handheld ? 1.1 : 1.0) + (plan.reposition ? plan.reposition_shift : 0.0);
  s.distance = distance > 0.0 ? distance : 1.05 * radius / std::sin(half_fov);
  s.sensor.min_range = 0.25 * s.distance;
  s.sensor.max_range = 4.0 * s.distance;
  RangeErrorModel& e = s.sensor.errors;
  e.sigma = 1e-3 * diameter;
  e.reference_range = s.distance;
  e.dropout = 0.01;
  e.outlier_fraction = 0.002;
  e.outlier_spread = 0.05 * diameter;
  e.max_incidence_deg = 80.0;
  e.kind = kind;
  if (kind == SensorKind::laser) return s;
  const double metre = 1.0 / metres_per_unit(object.units);
  if (!std::isfinite(metre))
    throw UsageError("object '" + object.name + "' is in units '" + object.units + "': the " + sensor_kind_name(kind) +
                     " sensor's figures are metric, so its units must be m, cm or mm");
  e.sigma = 0.0;
  if (kind == SensorKind::structured_light) {
    // Kinect v1 (Khoshelham and Oude Elberink, Sensors 2012: depth noise 4 cm and depth step
    // 7 cm at 5 m, i.e. z^2 x 0.07 px / (f b) and z^2 x 1/8 px / (f b)).
    e.triangulation.baseline = 0.075 * metre;
    e.triangulation.focal_px = 580.0;
    e.triangulation.disparity_sigma_px = 0.07;
    e.triangulation.disparity_step_px = 0.125;
    e.depth_scale_sigma = 0.002;
    e.max_incidence_deg = 75.0;
  } else {
    // Kinect v2 (Fankhauser et al., ICAR 2015: about 1.5 mm at 1 m, growing with range) and
    // Azure Kinect DK (systematic error < 11 mm + 0.1% of the range, multipath in corners).
    e.tof.sigma_constant = 0.001 * metre;
    e.tof.sigma_proportional = 0.001;
    e.tof.multipath_bias = 0.010 * metre;
    e.tof.multipath_radius = 0.2 * metre;
    e.mixed_pixel_fraction = 0.5;
    e.depth_scale_sigma = 0.001;
  }
  return s;
}

ScanSession simulate_session(const ArticulatedObject& object, const SensorSetup& setup,
                             const ScanPlan& plan, bool scan_points, bool organized) {
  if (plan.joint_values.empty()) throw InputError("the scan plan has no joint values");
  for (double q : plan.joint_values) check_joint_value(object, q);
  const ObjectExtent extent = swept_extent(object, plan.joint_values);
  ScanSession session;
  session.scanned = scan_points;
  session.T_world_from_sensor = sensor_placement(object.view_direction, object.up, extent.center, setup.distance);
  std::mt19937_64 placement_rng(plan.seed), sensor_rng(plan.seed ^ 0x9E3779B97F4A7C15ull);
  std::mt19937_64 handheld_rng(plan.seed ^ 0xD1B54A32D192ED03ull);
  // The static background (label 3): table plate, floor reaching past the sensor, walls.
  const double room_reach = 2.0 * (setup.distance + extent.radius);
  TriangleMesh background = plan.table ? support_square(object, extent, 2.0 * extent.radius) : TriangleMesh();
  if (plan.floor) append(background, support_square(object, extent, room_reach));
  // The side wall 1.5 bounding radii to the right, and beyond where a hand-held sensor goes
  // (up to 1.1 x the distance, turned by up to handheld_deg about the up direction): a sensor
  // behind it would see nothing of the object.
  const double side_wall = 1.5 * extent.radius +
                           (plan.handheld ? 1.1 * setup.distance * std::sin(plan.handheld_deg * kDeg) : 0.0);
  if (plan.walls) append(background, room_walls(object, extent, room_reach, side_wall));

  for (std::size_t i = 0; i < plan.joint_values.size(); ++i) {
    SimulatedScan scan;
    scan.joint_value = plan.joint_values[i];
    const RigidPose world_from_base =
        plan.reposition && i > 0 ? random_placement(object, extent, plan, placement_rng) : RigidPose();
    const RigidPose world_from_moving = compose(world_from_base, moving_in_base(object.joint, scan.joint_value));
    scan.T_world_from_sensor = plan.handheld && i > 0
                                   ? handheld_placement(object, extent, plan, setup.distance, handheld_rng)
                                   : session.T_world_from_sensor;
    const RigidPose T_sensor_from_world = inverse(scan.T_world_from_sensor);
    scan.pose_base = compose(T_sensor_from_world, world_from_base);
    scan.pose_moving = compose(T_sensor_from_world, world_from_moving);
    if (scan_points) {
      TriangleMesh scene = transformed(object.base, world_from_base);
      std::vector<int> labels(scene.triangles.size(), kLabelBase);
      append(scene, transformed(object.moving, world_from_moving));
      labels.resize(scene.triangles.size(), kLabelMoving);
      append(scene, background);
      labels.resize(scene.triangles.size(), kLabelTable);
      const RayCaster caster(scene, labels);
      scan.cloud = scan_scene(caster, scan.T_world_from_sensor, setup.sensor, sensor_rng, organized, &scan.depth_scale);
    }
    session.scans.push_back(std::move(scan));
  }

  set_reference_axis(session, object);
  return session;
}

void set_reference_axis(ScanSession& session, const ArticulatedObject& object) {
  // The axis in the reference frame, its point nearest to the moving part's centroid there
  // (as report.json's `point`), from the visible moving points or else the mesh.
  const SimulatedScan& ref = session.scans.front();
  session.axis_dir_ref = ref.pose_base.R * object.joint.axis;
  const Eigen::Vector3d on_axis = ref.pose_base.R * object.joint.point + ref.pose_base.t;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  for (std::size_t k = 0; k < ref.cloud.size(); ++k)
    if (ref.cloud.labels[k] == kLabelMoving) centroid += ref.cloud.points[k], ++count;
  if (count == 0)
    for (const auto& v : object.moving.vertices) centroid += ref.pose_moving.R * v + ref.pose_moving.t, ++count;
  if (count > 0) centroid /= static_cast<double>(count);
  if (object.joint.type == JointType::revolute)
    session.axis_point_ref = on_axis + session.axis_dir_ref.dot(centroid - on_axis) * session.axis_dir_ref;
  else
    session.axis_point_ref = centroid;  // a prismatic axis is a direction: any point will do
}

std::string scan_file_name(int i, int n) {
  const int width = std::max(2, static_cast<int>(std::to_string(std::max(0, n - 1)).size()));
  std::ostringstream os;
  os << "scan_" << std::setw(width) << std::setfill('0') << i << ".ply";
  return os.str();
}

nlohmann::json scan_set_ground_truth(const ScanSession& session, const ArticulatedObject& object) {
  const int n = static_cast<int>(session.scans.size());
  const bool scanned = session.scanned;
  const Joint& joint = object.joint;
  const bool revolute = joint.type == JointType::revolute;
  const double q0 = session.scans.front().joint_value;
  nlohmann::json gt;
  gt["object"] = object.name;
  gt["units"] = object.units;
  gt["joint_type"] = revolute ? "revolute" : "prismatic";
  if (scanned) gt["reference_file"] = scan_file_name(0, n);
  gt["axis_dir"] = json_vector(session.axis_dir_ref);
  gt["axis_point"] = json_vector(session.axis_point_ref);
  // The moving part's model frame is the base frame at joint value 0, so the joint has the
  // same coordinates in both.
  gt["axis_base"] = json_vector(joint.axis);
  gt["center_base"] = json_vector(joint.point);
  gt["axis_moving"] = json_vector(joint.axis);
  gt["center_moving"] = json_vector(joint.point);
  const std::string range_key = revolute ? "joint_range_deg" : "joint_range";
  gt[range_key] = {joint_value_to_user(joint, joint.min_value), joint_value_to_user(joint, joint.max_value)};
  gt["labels"] = {{"0", "base part"}, {"1", "moving part"}, {"3", "support plane (table)"},
                  {"4", "outlier return or mixed pixel (on no surface)"}};
  gt["poses_file"] = "poses.txt";
  nlohmann::json scans = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    const SimulatedScan& s = session.scans[i];
    nlohmann::json entry;
    if (scanned) entry["file"] = scan_file_name(i, n);
    if (revolute) {
      entry["joint_angle_deg"] = joint_value_to_user(joint, s.joint_value - q0);
      entry["joint_value_deg"] = joint_value_to_user(joint, s.joint_value);
    } else {
      entry["joint_offset"] = s.joint_value - q0;
      entry["joint_value"] = s.joint_value;
    }
    entry["pose_base"] = json_matrix(s.pose_base);
    entry["pose_moving"] = json_matrix(s.pose_moving);
    if (scanned) {
      std::size_t counts[5] = {0, 0, 0, 0, 0};
      for (int l : s.cloud.labels) ++counts[std::clamp(l, 0, 4)];
      entry["points"] = s.cloud.size();
      entry["points_base"] = counts[kLabelBase];
      entry["points_moving"] = counts[kLabelMoving];
      entry["points_table"] = counts[kLabelTable];
      entry["points_outlier"] = counts[kLabelOutlier];
    }
    scans.push_back(entry);
  }
  gt["scans"] = scans;

  return gt;
}

void write_scan_set(const ScanSession& session, const nlohmann::json& gt, std::uint64_t seed,
                    const SessionOutput& output) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(output.dir, ec);
  if (!fs::is_directory(output.dir)) throw InputError(located(output.dir, 0, "cannot create output folder"));
  const int n = static_cast<int>(session.scans.size());
  if (session.scanned)
    for (int i = 0; i < n; ++i)
      write_ply((fs::path(output.dir) / scan_file_name(i, n)).string(), session.scans[i].cloud, output.encoding);

  std::mt19937_64 noise_rng(seed + 0x5851F42D4C957F2Dull);
  PoseNoise noise;
  noise.max_rotation_deg = output.pose_noise_deg;
  noise.max_translation = output.pose_noise_translation;
  write_file_atomically((fs::path(output.dir) / "poses.txt").string(), [&](std::ostream& os) {
    os << "# pose of the moving part seen from the base part, one scan per line: x y z qx qy qz qw\n";
    if (output.pose_noise_deg > 0.0 || output.pose_noise_translation > 0.0)
      os << "# with noise: rotation uniform in [0, " << output.pose_noise_deg
         << "] deg about a random axis, translation uniform in [0, " << output.pose_noise_translation << "]\n";
    os << std::setprecision(12);
    for (const auto& s : session.scans) {
      const RigidPose q = add_pose_noise(compose(inverse(s.pose_base), s.pose_moving), noise, noise_rng);
      const Eigen::Quaterniond quat(q.R);
      os << q.t.x() << " " << q.t.y() << " " << q.t.z() << " " << quat.x() << " " << quat.y() << " "
         << quat.z() << " " << quat.w() << "\n";
    }
  });
  write_file_atomically((fs::path(output.dir) / "ground_truth.json").string(),
                        [&](std::ostream& os) { os << gt.dump(2) << "\n"; });
}

void write_session(const ScanSession& session, const ArticulatedObject& object,
                   const SensorSetup& setup, const ScanPlan& plan, const SessionOutput& output) {
  nlohmann::json gt = scan_set_ground_truth(session, object);
  const auto& cam = setup.sensor.camera;
  const auto& err = setup.sensor.errors;
  gt["sensor"] = {{"frame", "x right, y down, z along the optical axis"},
                  {"width", cam.width}, {"height", cam.height},
                  {"horizontal_fov_deg", cam.horizontal_fov_deg}, {"distance", setup.distance},
                  {"min_range", setup.sensor.min_range}, {"max_range", setup.sensor.max_range},
                  {"noise_sigma", err.sigma}, {"noise_growth_exponent", err.growth_exponent},
                  {"noise_reference_range", err.reference_range}, {"dropout", err.dropout},
                  {"max_incidence_deg", err.max_incidence_deg},
                  {"outlier_fraction", err.outlier_fraction}, {"outlier_spread", err.outlier_spread},
                  {"mixed_pixel_fraction", err.mixed_pixel_fraction},
                  {"pose_world_from_sensor", json_matrix(session.T_world_from_sensor)}};
  // Non-laser sensors add their model (the laser's ground truth stays as it was).
  if (err.kind == SensorKind::structured_light)
    gt["sensor"].update({{"model", sensor_kind_name(err.kind)}, {"depth_scale_sigma", err.depth_scale_sigma},
                         {"baseline", err.triangulation.baseline}, {"focal_px_device", err.triangulation.focal_px},
                         {"disparity_sigma_px", err.triangulation.disparity_sigma_px},
                         {"disparity_step_px", err.triangulation.disparity_step_px},
                         {"projector_shadows", err.triangulation.projector_shadows}});
  if (err.kind == SensorKind::tof)
    gt["sensor"].update({{"model", sensor_kind_name(err.kind)}, {"depth_scale_sigma", err.depth_scale_sigma},
                         {"range_sigma_constant", err.tof.sigma_constant},
                         {"range_sigma_proportional", err.tof.sigma_proportional},
                         {"multipath_bias", err.tof.multipath_bias}, {"multipath_radius", err.tof.multipath_radius}});
  gt["plan"] = {{"seed", plan.seed}, {"table", plan.table}, {"reposition", plan.reposition},
                {"reposition_yaw_deg", plan.reposition_yaw_deg},
                {"reposition_tilt_deg", plan.reposition_tilt_deg},
                {"reposition_shift", plan.reposition_shift}};
  // Scene options beyond the original plan are written only when used.
  if (plan.floor || plan.walls || plan.handheld) {
    gt["plan"].update({{"floor", plan.floor}, {"walls", plan.walls}, {"handheld", plan.handheld},
                       {"handheld_deg", plan.handheld_deg}});
    gt["labels"]["3"] = "background: table, floor or walls";
  }
  if (plan.table || plan.floor || plan.walls)
    gt["background_motion"] = plan.reposition ? "the object was moved on it between scans (background, not a part)"
                                              : "static with the base";
  for (int i = 0; i < static_cast<int>(session.scans.size()); ++i) {
    if (plan.handheld) gt["scans"][i]["pose_world_from_sensor"] = json_matrix(session.scans[i].T_world_from_sensor);
    if (err.kind != SensorKind::laser && session.scanned) gt["scans"][i]["depth_scale"] = session.scans[i].depth_scale;
  }
  write_scan_set(session, gt, plan.seed, output);
}

}  // namespace jointscan::sim
