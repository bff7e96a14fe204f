// Articulated objects and scan sessions: the built-in objects, the CAD dishwasher from its
// description file, determinism, and the consistency of the written ground truth with the
// scans (each scan's moving part, carried back by the true joint motion, lies on the
// reference pose of the moving part's surface within the noise).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/simulation/scan_session.hpp"
#include "test_helpers.hpp"

namespace jointscan::sim {
namespace {

using Eigen::Vector3d;

// Distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection 5.1.5).
double point_triangle_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * vb * denom + ac * vc * denom)).norm();
}

double distance_to_mesh(const Vector3d& p, const TriangleMesh& m) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : m.triangles)
    best = std::min(best, point_triangle_distance(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]));
  return best;
}

RigidPose pose_from_json(const nlohmann::json& m) {
  RigidPose p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.R(r, c) = m[r][c].get<double>();
    p.t[r] = m[r][3].get<double>();
  }
  return p;
}
Vector3d vec_from_json(const nlohmann::json& v) { return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()}; }

// The description kept with the tests (its mesh paths are relative to the shared data folder).
std::string dishwasher_description() {
  return (std::filesystem::path(JOINTSCAN_TESTDATA_DIR).parent_path() / "tests/data/dishwasher.json").string();
}

TEST(BuiltinObjects, PliersAreToyPliersInMillimetres) {
  const ArticulatedObject o = builtin_object("pliers");
  EXPECT_EQ(o.units, "mm");
  const auto [lo, hi] = bounding_box(o.base);
  EXPECT_NEAR(hi.x() - lo.x(), 160.0, 10.0);  // about 160 mm long
  EXPECT_GT(hi.z() - lo.z(), 3.0);            // real thickness for a range scanner
  EXPECT_NEAR((o.joint.max_value - o.joint.min_value) * 180.0 / M_PI, 30.0, 1e-9);
  // Opening the joint opens the jaws: the moving jaw tip moves away from the base jaw.
  const RigidPose open = moving_in_base(o.joint, o.joint.max_value);
  const Vector3d tip(48.0, 1.0, 8.0);
  EXPECT_GT((open.R * tip + open.t).y(), tip.y() + 15.0);
}

TEST(BuiltinObjects, EveryBuiltinLoadsAndUnknownOnesAreRejected) {
  for (const auto& name : builtin_object_names()) {
    const ArticulatedObject o = load_object("builtin:" + name);
    EXPECT_FALSE(o.base.empty()) << name;
    EXPECT_FALSE(o.moving.empty()) << name;
    EXPECT_NEAR(o.joint.axis.norm(), 1.0, 1e-12) << name;
  }
  EXPECT_EQ(builtin_object("cabinet").units, "m");
  EXPECT_THROW(load_object("builtin:teapot"), InputError);
}

TEST(ObjectDescription, DishwasherLoadsWithItsHinge) {
  const std::string shared = test::shared_data("cad/dishwasher/ktc_dishwasher.stl");
  if (shared.empty()) GTEST_SKIP() << "../shared/data/cad/dishwasher is absent";
  const ArticulatedObject o =
      load_object_description(dishwasher_description(), test::shared_data(""));
  EXPECT_NEAR(o.joint.axis.dot(Vector3d::UnitX()), 1.0, 1e-12);
  EXPECT_NEAR((o.joint.point - Vector3d(0, 0.622, 0.05)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(o.joint.min_value, -1.5, 1e-12);
  // Rotated into z-up: a cabinet about as tall as wide, the door closing its front (+y) face.
  const auto [lo, hi] = bounding_box(o.base);
  const auto [dlo, dhi] = bounding_box(o.moving);
  EXPECT_GT(hi.z() - lo.z(), 0.5);
  EXPECT_NEAR(dlo.y(), hi.y(), 0.1);
  EXPECT_GT(dhi.z() - dlo.z(), 0.5);  // closed door stands upright
  // Opened fully, the door lies flat (its extent along z collapses).
  const auto [olo, ohi] = bounding_box(transformed(o.moving, moving_in_base(o.joint, -1.5)));
  EXPECT_LT(ohi.z() - olo.z(), 0.2);
  // A scan sees both the body and the half-open door.
  ScanPlan plan;
  plan.joint_values = {-1.2};
  PinholeCamera cam;
  cam.width = 160;
  cam.height = 120;
  const ScanSession s = simulate_session(o, default_sensor_setup(o, plan, cam), plan, true, true);
  int base = 0, moving = 0;
  for (int l : s.scans[0].cloud.labels) base += l == kLabelBase, moving += l == kLabelMoving;
  EXPECT_GT(base, 500);
  EXPECT_GT(moving, 500);
}

TEST(ScanSession, SameSeedSameScansOtherSeedOtherScans) {
  const ArticulatedObject o = builtin_object("laptop");
  ScanPlan plan;
  plan.joint_values = default_joint_values(o, 2);
  plan.reposition = true;
  plan.reposition_shift = 0.02;
  PinholeCamera cam;
  cam.width = 120;
  cam.height = 90;
  const SensorSetup setup = default_sensor_setup(o, plan, cam);
  const ScanSession a = simulate_session(o, setup, plan, true, true);
  const ScanSession b = simulate_session(o, setup, plan, true, true);
  ASSERT_EQ(a.scans[1].cloud.size(), b.scans[1].cloud.size());
  for (std::size_t k = 0; k < a.scans[1].cloud.size(); ++k)
    ASSERT_EQ(a.scans[1].cloud.points[k], b.scans[1].cloud.points[k]);
  plan.seed = 2;
  const ScanSession c = simulate_session(o, setup, plan, true, true);
  EXPECT_GT((c.scans[1].pose_base.t - a.scans[1].pose_base.t).norm(), 0.0);
}

TEST(ScanSession, OutOfRangeJointValueIsRejected) {
  const ArticulatedObject o = builtin_object("pliers");
  ScanPlan plan;
  plan.joint_values = {0.0, 45.0 * M_PI / 180.0};
  EXPECT_THROW(simulate_session(o, default_sensor_setup(o, plan, PinholeCamera()), plan, false, false), InputError);
}

// The written ground truth against the written scans, through files as a user sees them.
void check_ground_truth(const ArticulatedObject& o, ScanPlan plan, int width) {
  PinholeCamera cam;
  cam.width = width;
  cam.height = width * 3 / 4;
  SensorSetup setup = default_sensor_setup(o, plan, cam);
  setup.sensor.errors.outlier_fraction = 0.0;
  const double sigma = setup.sensor.errors.sigma;
  const ScanSession session = simulate_session(o, setup, plan, true, true);
  test::TempDir dir("sim_gt");
  SessionOutput out;
  out.dir = dir.path().string();
  write_session(session, o, setup, plan, out);

  std::ifstream in(dir.file("ground_truth.json"));
  const nlohmann::json gt = nlohmann::json::parse(in);
  const Vector3d axis = vec_from_json(gt["axis_dir"]), point = vec_from_json(gt["axis_point"]);
  EXPECT_EQ(gt["reference_file"], "scan_00.ply");
  const RigidPose base_ref = pose_from_json(gt["scans"][0]["pose_base"]);
  // The joint in the base frame, carried into the reference frame, is the reference axis.
  EXPECT_NEAR(axis.dot(base_ref.R * vec_from_json(gt["axis_base"])), 1.0, 1e-12);
  if (gt["joint_type"] == "revolute") {  // (a prismatic axis is a direction, its point arbitrary)
    EXPECT_LT(distance_to_line(base_ref.R * vec_from_json(gt["center_base"]) + base_ref.t, point, axis), 1e-9);
  }
  const RigidPose moving_ref = pose_from_json(gt["scans"][0]["pose_moving"]);
  const TriangleMesh moving_surface_ref = transformed(o.moving, moving_ref);
  const TriangleMesh base_surface_ref = transformed(o.base, base_ref);

  for (std::size_t i = 1; i < gt["scans"].size(); ++i) {
    const auto& entry = gt["scans"][i];
    const PointCloud cloud = read_ply(dir.file(entry["file"].get<std::string>()));
    ASSERT_EQ(cloud.labels.size(), cloud.size());
    const RigidPose base_i = pose_from_json(entry["pose_base"]);
    // Scan i -> reference frame by the base part's motion, then undo the joint motion about
    // the ground-truth axis by the ground-truth angle.
    const Eigen::Matrix3d R_back = base_ref.R * base_i.R.transpose();
    const Vector3d t_back = base_ref.t - R_back * base_i.t;
    // Undo the joint motion: p -> R_joint (p - point) + point + t_joint.
    Eigen::Matrix3d R_joint = Eigen::Matrix3d::Identity();
    Vector3d t_joint = Vector3d::Zero();
    if (gt["joint_type"] == "revolute")
      R_joint = rotation_about(axis, -entry["joint_angle_deg"].get<double>() * M_PI / 180.0);
    else
      t_joint = -entry["joint_offset"].get<double>() * axis;
    std::vector<double> moving_err, base_err;
    for (std::size_t k = 0; k < cloud.size(); k += 7) {
      const Vector3d p = R_back * cloud.points[k] + t_back;
      if (cloud.labels[k] == kLabelMoving) moving_err.push_back(distance_to_mesh(R_joint * (p - point) + point + t_joint, moving_surface_ref));
      if (cloud.labels[k] == kLabelBase) base_err.push_back(distance_to_mesh(p, base_surface_ref));
    }
    ASSERT_GT(moving_err.size(), 50u) << "scan " << i;
    ASSERT_GT(base_err.size(), 50u) << "scan " << i;
    for (auto* errs : {&moving_err, &base_err}) {
      double sq = 0.0, worst = 0.0;
      for (double e : *errs) sq += e * e, worst = std::max(worst, e);
      // Distances to the surface are |noise| * cos(incidence): rms at most sigma, none wild.
      EXPECT_LE(std::sqrt(sq / errs->size()), 1.1 * sigma) << "scan " << i;
      ::testing::Test::RecordProperty((errs == &moving_err ? "moving_rms_over_sigma_scan" : "base_rms_over_sigma_scan") +
                         std::to_string(i), std::to_string(std::sqrt(sq / errs->size()) / sigma));
      EXPECT_LE(worst, 6.0 * sigma) << "scan " << i;
    }
    // The wrong angle (no joint motion undone) puts the moving part far off its surface.
    double sq_wrong = 0.0;
    int n_wrong = 0;
    for (std::size_t k = 0; k < cloud.size(); k += 7)
      if (cloud.labels[k] == kLabelMoving) {
        const double e = distance_to_mesh(R_back * cloud.points[k] + t_back, moving_surface_ref);
        sq_wrong += e * e, ++n_wrong;
      }
    EXPECT_GT(std::sqrt(sq_wrong / n_wrong), 3.0 * sigma) << "scan " << i;
  }
}

TEST(ScanSession, GroundTruthMapsPliersScansOntoTheReference) {
  const ArticulatedObject o = builtin_object("pliers");
  ScanPlan plan;
  plan.joint_values = {0.0, 12.0 * M_PI / 180.0, 30.0 * M_PI / 180.0};
  plan.reposition = true;
  plan.reposition_shift = 10.0;
  plan.reposition_tilt_deg = 5.0;
  plan.table = true;
  check_ground_truth(o, plan, 240);
}

TEST(ScanSession, GroundTruthMapsCabinetScansOntoTheReference) {
  const ArticulatedObject o = builtin_object("cabinet");
  ScanPlan plan;
  plan.joint_values = {0.0, 45.0 * M_PI / 180.0, 90.0 * M_PI / 180.0};
  plan.reposition = true;
  plan.reposition_shift = 0.1;
  check_ground_truth(o, plan, 320);
}

TEST(ScanSession, GroundTruthMapsPrismaticScansOntoTheReference) {
  test::TempDir dir("sim_prismatic");
  const std::string path = dir.file("drawer.json");
  std::ofstream(path) << test::drawer_description("[0, -2, 0]");  // not unit: normalised on reading
  const ArticulatedObject o = load_object_description(path);
  EXPECT_NEAR(o.joint.axis.y(), -1.0, 1e-12);  // normalized
  ScanPlan plan;
  plan.joint_values = {0.0, 0.15, 0.3};
  plan.reposition = true;
  plan.reposition_shift = 0.05;
  check_ground_truth(o, plan, 240);
}

TEST(ScanSession, GroundTruthMapsHandheldScansOntoTheReference) {
  const ArticulatedObject o = builtin_object("cabinet");
  ScanPlan plan;
  plan.joint_values = {0.0, 40.0 * M_PI / 180.0, 80.0 * M_PI / 180.0};
  plan.handheld = true;
  plan.floor = true;
  plan.walls = true;
  check_ground_truth(o, plan, 320);
}

// Floor and walls: seen in every scan, labelled 3, on their planes in the room, and static
// with the base while a hand-held sensor moves.
TEST(ScanSession, FloorAndWallsAreSeenAndLabelledAsBackground) {
  const ArticulatedObject o = builtin_object("cabinet");
  ScanPlan plan;
  plan.joint_values = {0.0, 30.0 * M_PI / 180.0, 60.0 * M_PI / 180.0, 90.0 * M_PI / 180.0};
  plan.handheld = true;
  plan.floor = true;
  plan.walls = true;
  PinholeCamera cam;
  cam.width = 160;
  cam.height = 120;
  SensorSetup setup = default_sensor_setup(o, plan, cam);
  setup.sensor.errors.outlier_fraction = 0.0;
  const double sigma = setup.sensor.errors.sigma;
  const ScanSession session = simulate_session(o, setup, plan, true, false);
  const ObjectExtent extent = swept_extent(o, plan.joint_values);
  // The room as built: floor at the cabinet's lowest point (z = 0), walls 1.5 radii from the
  // centre behind it (across the horizontal view direction) and on the sensor's right, that one
  // beyond where the hand-held sensor goes (1.1 x distance x sin(handheld angle) farther).
  Vector3d towards_sensor = o.view_direction;
  towards_sensor.z() = 0.0;
  towards_sensor.normalize();
  const Vector3d right = Vector3d::UnitZ().cross(towards_sensor);
  const double back_offset = towards_sensor.dot(extent.center) - 1.5 * extent.radius;
  const double right_offset = right.dot(extent.center) + 1.5 * extent.radius +
                              1.1 * setup.distance * std::sin(plan.handheld_deg * M_PI / 180.0);
  for (std::size_t i = 0; i < session.scans.size(); ++i) {
    const SimulatedScan& scan = session.scans[i];
    std::size_t floor_points = 0, wall_points = 0, object_points = 0;
    for (std::size_t k = 0; k < scan.cloud.size(); ++k) {
      const Vector3d world = scan.T_world_from_sensor.R * scan.cloud.points[k] + scan.T_world_from_sensor.t;
      if (scan.cloud.labels[k] != kLabelTable) {
        ++object_points;
        continue;
      }
      const double to_floor = std::abs(world.z()), to_back = std::abs(towards_sensor.dot(world) - back_offset),
                   to_right = std::abs(right.dot(world) - right_offset);
      const double nearest = std::min({to_floor, to_back, to_right});
      ASSERT_LT(nearest, 6.0 * sigma) << "scan " << i << ": a background point on no floor or wall";
      (nearest == to_floor ? floor_points : wall_points) += 1;
    }
    EXPECT_GT(floor_points, 1000u) << "scan " << i;
    EXPECT_GT(wall_points, 1000u) << "scan " << i;
    EXPECT_GT(object_points, 1000u) << "scan " << i;
    if (i > 0) {  // the sensor moved, the base did not
      EXPECT_GT(Eigen::AngleAxisd(scan.T_world_from_sensor.R.transpose() * session.T_world_from_sensor.R).angle(),
                1.0 * M_PI / 180.0);
      EXPECT_NEAR((scan.T_world_from_sensor.R * scan.pose_base.R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
    }
  }
}

TEST(ScanSession, SensorFiguresFollowTheObjectsUnits) {
  ScanPlan plan;
  plan.joint_values = {0.0};
  const ArticulatedObject pliers = builtin_object("pliers"), cabinet = builtin_object("cabinet");
  const SensorSetup sl_mm = default_sensor_setup(pliers, plan, PinholeCamera(), 0.0, SensorKind::structured_light);
  const SensorSetup sl_m = default_sensor_setup(cabinet, plan, PinholeCamera(), 0.0, SensorKind::structured_light);
  EXPECT_DOUBLE_EQ(sl_mm.sensor.errors.triangulation.baseline, 75.0);   // Kinect v1: 75 mm
  EXPECT_DOUBLE_EQ(sl_m.sensor.errors.triangulation.baseline, 0.075);
  const SensorSetup tof_mm = default_sensor_setup(pliers, plan, PinholeCamera(), 0.0, SensorKind::tof);
  const SensorSetup tof_m = default_sensor_setup(cabinet, plan, PinholeCamera(), 0.0, SensorKind::tof);
  EXPECT_DOUBLE_EQ(tof_mm.sensor.errors.tof.sigma_constant, 1.0);      // 1 mm
  EXPECT_DOUBLE_EQ(tof_m.sensor.errors.tof.sigma_constant, 0.001);
  EXPECT_DOUBLE_EQ(tof_mm.sensor.errors.tof.multipath_radius, 200.0);
  ArticulatedObject unknown = cabinet;
  unknown.units = "furlong";
  EXPECT_THROW(default_sensor_setup(unknown, plan, PinholeCamera(), 0.0, SensorKind::tof), UsageError);
  EXPECT_NO_THROW(default_sensor_setup(unknown, plan, PinholeCamera(), 0.0, SensorKind::laser));
}

// Description text parsed in memory: nesting up to the limit (64) is accepted in keys the
// reader ignores, deeper is rejected while parsing; coordinates too large for squared
// distances are rejected naming the field.
TEST(ObjectDescription, NestingAndMagnitudeLimits) {
  auto description = [](int depth, const std::string& axis) {
    return R"({"extra": )" + std::string(depth, '[') + std::string(depth, ']') +
           R"(, "base": {"meshes": [{"box": {"min": [0,0,0], "max": [1,1,1]}}]},
              "moving": {"meshes": [{"box": {"min": [0,0,1], "max": [1,1,2]}}]},
              "joint": {"type": "revolute", "axis": )" + axis + R"(, "range_deg": [0, 90]}})";
  };
  auto error = [](const std::string& text) -> std::string {
    try {
      parse_object_description(text, "desc.json", "");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const ArticulatedObject o = parse_object_description(description(63, "[0, 0, 3]"), "desc.json", "");
  EXPECT_EQ(o.joint.axis, Vector3d::UnitZ());
  EXPECT_EQ(o.name, "desc");
  EXPECT_NE(error(description(64, "[0, 0, 3]")).find("desc.json: nested deeper than 64 levels"), std::string::npos)
      << error(description(64, "[0, 0, 3]"));
  EXPECT_NE(error(description(1, "[0, 0, 1e200]")).find("desc.json: 'axis' value 1e+200 is too large"), std::string::npos)
      << error(description(1, "[0, 0, 1e200]"));
  EXPECT_NE(error(description(1, "[0, 0, 1e400]")).find("desc.json: malformed JSON"), std::string::npos)
      << error(description(1, "[0, 0, 1e400]"));
}

}  // namespace
}  // namespace jointscan::sim
