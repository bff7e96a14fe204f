// Pipeline building blocks against analytic cases: organized meshing, the axis arrow, the
// report and poses files, the staged output folder, the fit check's decision.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/pipeline/mesh.hpp"
#include "jointscan/pipeline/model_export.hpp"
#include "jointscan/pipeline/output_folder.hpp"
#include "jointscan/pipeline/report.hpp"
#include "part_tracking.hpp"
#include "test_helpers.hpp"

namespace {

using namespace jointscan;
using namespace jointscan::pipeline;

// A rows x cols grid of points with unit spacing on z = 0, every cell holding its point.
PointCloud grid_cloud(int rows, int cols) {
  PointCloud c;
  c.grid_rows = rows;
  c.grid_cols = cols;
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) {
      c.grid.push_back(static_cast<int>(c.points.size()));
      c.points.emplace_back(k, r, 0);
    }
  return c;
}

TEST(OrganizedMesh, TwoTrianglesPerFullQuadOneWithACornerMissing) {
  const PointCloud c = grid_cloud(3, 3);
  std::vector<std::uint8_t> keep(9, 1);
  EXPECT_EQ(organized_mesh(c, keep, 2.0).faces.size(), 8u);
  keep[0] = 0;  // corner: its quad keeps one triangle
  const PointCloud m = organized_mesh(c, keep, 2.0);
  EXPECT_EQ(m.faces.size(), 7u);
  EXPECT_EQ(m.points.size(), 8u);  // only used vertices
  keep.assign(9, 1);
  keep[4] = 0;  // the centre: each of the four quads keeps one triangle
  EXPECT_EQ(organized_mesh(c, keep, 2.0).faces.size(), 4u);
  keep.assign(9, 1);
  EXPECT_EQ(organized_mesh(c, keep, 0.9).faces.size(), 0u);  // every edge too long
}

// Grid columns along x (right), rows along y (down) and a sensor looking along +z (a
// scan's sensor frame): every face must face the sensor, normal towards -z.
TEST(OrganizedMesh, EveryFaceFacesTheSensor) {
  const PointCloud c = grid_cloud(4, 5);
  const PointCloud m = organized_mesh(c, std::vector<std::uint8_t>(20, 1), 2.0);
  for (const auto& f : m.faces) {
    const Eigen::Vector3d n = (m.points[f[1]] - m.points[f[0]]).cross(m.points[f[2]] - m.points[f[0]]);
    EXPECT_LT(n.z(), 0.0);
  }
}

TEST(AxisArrow, SpansTheSegmentWithinItsRadius) {
  const Eigen::Vector3d a(1, 2, 3), b(1, 2, 13);
  const double radius = 0.2;
  const PointCloud m = axis_arrow_mesh(a, b, radius, {255, 0, 0});
  ASSERT_GT(m.faces.size(), 0u);
  ASSERT_EQ(m.colors.size(), m.points.size());
  double t_min = 1e9, t_max = -1e9;
  for (const auto& p : m.points) {
    const double t = (p - a).dot(Eigen::Vector3d::UnitZ());
    t_min = std::min(t_min, t);
    t_max = std::max(t_max, t);
    EXPECT_LE((p - a - t * Eigen::Vector3d::UnitZ()).norm(), 2.5 * radius + 1e-12);
  }
  EXPECT_NEAR(t_min, 0.0, 1e-12);
  EXPECT_NEAR(t_max, 10.0, 1e-12);
  // Every edge of the arrow is shared by exactly two faces except the open shaft top, which
  // sits inside the cone's base: 24 edges used once.
  std::map<std::pair<int, int>, int> uses;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const int u = f[k], v = f[(k + 1) % 3];
      ++uses[{std::min(u, v), std::max(u, v)}];
    }
  int once = 0;
  for (const auto& [e, count] : uses) {
    EXPECT_LE(count, 2);
    once += count == 1;
  }
  EXPECT_EQ(once, 24);
}

TEST(Report, PosesCsvIsTheMovingPartSeenFromTheBase) {
  Report report;
  ScanReport s;
  s.file = "a.ply";
  s.pose_base.translation() = Eigen::Vector3d(1, 0, 0);
  s.pose_moving.translation() = Eigen::Vector3d(1, 2, 0);
  s.pose_moving.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  report.scan_reports.push_back(s);
  const std::string csv = poses_csv(report);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "file,tx,ty,tz,qx,qy,qz,qw");
  // T_base_from_moving = pose_base^-1 pose_moving: translation (0, 2, 0), 90 deg about z.
  EXPECT_NE(csv.find("a.ply,0,2,0,0,0,0.707106781187,0.707106781187"), std::string::npos) << csv;
}

TEST(Report, RigidJointHasNullAxisKeys) {
  Report report;
  report.joint.type = "rigid";
  const auto j = nlohmann::json::parse(report_json(report));
  EXPECT_EQ(j["joint"]["type"], "rigid");
  EXPECT_TRUE(j["joint"]["axis"].is_null());
  EXPECT_TRUE(j["joint"]["point"].is_null());
  EXPECT_TRUE(j["parts"].contains("base"));
  EXPECT_TRUE(j["parts"].contains("moving"));
}

TEST(Report, ReadBackIsWhatWasWrittenAndOtherVersionsAreRefused) {
  Report report;
  report.version = "1.2.3";
  report.units = "mm";
  report.folder = "scans";
  report.reference = "a.ply";
  report.scans = {"a.ply", "b.ply"};
  report.joint.type = "revolute";
  report.joint.has_axis = true;
  report.joint.axis = report.joint.axis_base = report.joint.axis_moving = Eigen::Vector3d(0, 0.6, 0.8);
  report.joint.point = report.joint.center_base = report.joint.center_moving = Eigen::Vector3d(1, 2, 3);
  report.joint.angle_range_deg = 30;
  for (const char* file : {"a.ply", "b.ply"}) {
    ScanReport s;
    s.file = file;
    s.joint_angle_deg = report.scan_reports.empty() ? 0 : 30;
    s.pose_moving.linear() = Eigen::AngleAxisd(s.joint_angle_deg * M_PI / 180, report.joint.axis).toRotationMatrix();
    s.pose_moving.translation() = Eigen::Vector3d(0.5, 0, 0);
    s.points = 10;
    s.points_base = 6;
    s.points_moving = 4;
    s.rms_base = 0.1;
    s.noise_sigma = 0.2;
    s.joint_displacement = 0.25;
    report.scan_reports.push_back(s);
  }
  report.warnings = {"w"};
  test::TempDir dir("report_read");
  const std::string path = dir.file("report.json");
  std::ofstream(path) << report_json(report);
  const Report back = read_report(path, "1.2.3");
  EXPECT_EQ(back.units, "mm");
  EXPECT_EQ(back.scans, report.scans);
  EXPECT_EQ(back.joint.type, "revolute");
  EXPECT_TRUE(back.joint.point.isApprox(report.joint.point));
  ASSERT_EQ(back.scan_reports.size(), 2u);
  EXPECT_TRUE(back.scan_reports[1].pose_moving.isApprox(report.scan_reports[1].pose_moving));
  EXPECT_EQ(back.scan_reports[1].joint_angle_deg, 30);
  EXPECT_EQ(back.scan_reports[1].noise_sigma, 0.2);
  EXPECT_EQ(back.scan_reports[1].joint_displacement, 0.25);
  EXPECT_EQ(back.warnings, report.warnings);
  try {
    read_report(path, "9.9.9");
    ADD_FAILURE() << "another version read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  auto j = nlohmann::json::parse(report_json(report));
  j["scans"][1]["pose_base"][0][0] = 2.0;  // not a rotation
  std::ofstream(path) << j.dump();
  EXPECT_THROW(read_report(path, "1.2.3"), InputError);
}

// Broke fuzz_report's checks (a hand-made input; docs/robustness.md): a pose translation of
// 1.7e308 passed as finite, and T_base_from_moving (poses.csv, the robot models) came out
// infinite.
TEST(Report, NumbersTooLargeToComputeWithAreRefused) {
  Report report;
  report.version = "1.2.3";
  report.scan_reports.resize(1);
  auto j = nlohmann::json::parse(report_json(report));
  j["scans"][0]["pose_base"][0][3] = 1.7e308;
  j["scans"][0]["pose_moving"][0][3] = -1.7e308;
  test::TempDir dir("report_huge");
  const std::string path = dir.file("report.json");
  std::ofstream(path) << j.dump();
  try {
    read_report(path, "1.2.3");
    ADD_FAILURE() << "a translation of 1.7e308 read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": not a jointscan report: scans[0].pose_base[0][3] is not a finite "
                                                "number below 1e150"),
              std::string::npos)
        << e.what();
  }
  j["scans"][0]["pose_base"][0][3] = 1e149;  // large, and still computable
  j["scans"][0]["pose_moving"][0][3] = -1e149;
  std::ofstream(path) << j.dump();
  const Report back = read_report(path, "1.2.3");
  const Eigen::Isometry3d T_base_from_moving = back.scan_reports[0].pose_base.inverse() * back.scan_reports[0].pose_moving;
  EXPECT_DOUBLE_EQ(T_base_from_moving.translation().x(), -2e149);
}

// The closed surface of the axis-aligned box [0,a] x [0,b] x [0,c] (outward triangles).
PointCloud box_mesh(double a, double b, double c) {
  PointCloud m;
  for (int k = 0; k < 8; ++k) m.points.emplace_back(k & 1 ? a : 0, k & 2 ? b : 0, k & 4 ? c : 0);
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.emplace_back(q[0], q[1], q[2]);
    m.faces.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

// A solid box: volume abc, centroid at its centre, inertia per unit density V (b^2 + c^2) / 12
// etc.; open (a face removed), the convex hull gives the same box.
TEST(MassProperties, BoxClosedAndOpenMatchTheAnalyticSolid) {
  const double a = 2, b = 3, c = 5, V = a * b * c;
  const Eigen::Vector3d analytic_diagonal(V * (b * b + c * c) / 12, V * (a * a + c * c) / 12, V * (a * a + b * b) / 12);
  PointCloud box = box_mesh(a, b, c);
  const MassProperties closed = mass_properties(box);
  EXPECT_TRUE(closed.closed_mesh);
  EXPECT_NEAR(closed.volume, V, 1e-9);
  EXPECT_TRUE(closed.centroid.isApprox(Eigen::Vector3d(a / 2, b / 2, c / 2), 1e-12));
  EXPECT_TRUE(closed.inertia.isApprox(Eigen::Matrix3d(analytic_diagonal.asDiagonal()), 1e-9)) << closed.inertia;
  box.faces.pop_back();
  box.faces.pop_back();
  const MassProperties hull = mass_properties(box);
  EXPECT_FALSE(hull.closed_mesh);
  EXPECT_NEAR(hull.volume, V, 1e-9);
  EXPECT_TRUE(hull.inertia.isApprox(closed.inertia, 1e-9));
  PointCloud flat;  // a square: no volume
  flat.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  flat.faces = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_THROW(mass_properties(flat), InputError);
}

namespace fs = std::filesystem;

void commit_files(const std::string& out, const std::string& input, const std::vector<std::string>& files) {
  StagedFolder staged(out, input);
  for (const auto& f : files) std::ofstream(staged.file(f)) << f;
  staged.commit();
}

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

// The fit check judges the result's scans alone: a part beyond the RMS limit fails (the worst
// of them named), and else a part with points of which fewer than the minimum overlap lie on the
// other scans' (its small RMS over the few that do says nothing); a part with too few points to
// tell, or a scan left out of the result, does not.
TEST(FitCheck, RmsThenOverlapOfTheResultsScans) {
  PartFit base{{1.0, 1.0, 1.0, 1.0}, {0.9, 0.9, 0.9, 0.9}}, moving{{1.0, 1.0, 1.0, 1.0}, {0.9, 0.9, 0.9, 0.9}};
  const std::vector<std::size_t> base_points(4, 5000), moving_points{3000, 3000, 3000, 50};
  const std::vector<int> all{0, 1, 2, 3};
  EXPECT_EQ(fit_check(base, moving, base_points, moving_points, all, 2.0, 0.1).worst_scan, -1);
  moving.overlap[2] = 0.05;  // scan 2's moving part lies off the others', its RMS fine
  FitCheck check = fit_check(base, moving, base_points, moving_points, all, 2.0, 0.1);
  EXPECT_EQ(check.worst_scan, 2);
  EXPECT_FALSE(check.worst_is_base);
  EXPECT_TRUE(check.off_the_others);
  EXPECT_EQ(fit_check(base, moving, base_points, moving_points, {0, 1, 3}, 2.0, 0.1).worst_scan, -1);
  moving.overlap[2] = 0.9;
  moving.overlap[3] = 0.0;  // 50 points: too few to tell
  EXPECT_EQ(fit_check(base, moving, base_points, moving_points, all, 2.0, 0.1).worst_scan, -1);
  base.rms[1] = 2.5, base.rms[3] = 3.0;  // beyond the limit: the worst is named before any overlap
  moving.overlap[0] = 0.0;
  check = fit_check(base, moving, base_points, moving_points, all, 2.0, 0.1);
  EXPECT_EQ(check.worst_scan, 3);
  EXPECT_TRUE(check.worst_is_base);
  EXPECT_FALSE(check.off_the_others);
  EXPECT_DOUBLE_EQ(check.worst_rms, 3.0);
  EXPECT_EQ(fit_check(base, moving, base_points, moving_points, {0, 1}, 2.0, 0.1).worst_scan, 1);
}

TEST(StagedFolder, NothingLeftUnlessCommitted) {
  test::TempDir dir("staged");
  {
    StagedFolder staged(dir.file("out"), "");
    std::ofstream(staged.file("report.json")) << "{}";
  }
  EXPECT_FALSE(fs::exists(dir.file("out")));
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(StagedFolder, ReplacesAPreviousOutputWholeAndAnEmptyFolder) {
  test::TempDir dir("staged_replace");
  const std::string out = dir.file("out");
  fs::create_directories(out);
  commit_files(out, "", {"report.json", "labels/a.ply"});
  EXPECT_TRUE(fs::exists(dir.file("out/labels/a.ply")));
  std::ifstream marker(dir.file(std::string("out/") + kOutputMarker));
  std::string listed((std::istreambuf_iterator<char>(marker)), std::istreambuf_iterator<char>());
  EXPECT_NE(listed.find("labels/a.ply\n"), std::string::npos) << listed;
  EXPECT_NE(listed.find("report.json\n"), std::string::npos) << listed;
  commit_files(out, "", {"report.json"});
  EXPECT_TRUE(fs::exists(dir.file("out/report.json")));
  EXPECT_FALSE(fs::exists(dir.file("out/labels/a.ply")));
  EXPECT_EQ(entries(dir.path()), 1u);  // no temporary folder left beside it
}

TEST(StagedFolder, RefusesAFolderItDidNotWrite) {
  test::TempDir dir("staged_foreign");
  const std::string out = dir.file("out");
  fs::create_directories(out);
  std::ofstream(dir.file("out/thesis.tex")) << "mine";
  EXPECT_THROW(StagedFolder(out, ""), InputError);
  EXPECT_TRUE(fs::exists(dir.file("out/thesis.tex")));
  EXPECT_EQ(entries(dir.path()), 1u);
}

TEST(StagedFolder, RefusesAPreviousOutputHoldingAFileItDidNotWrite) {
  test::TempDir dir("staged_added");
  const std::string out = dir.file("out");
  commit_files(out, "", {"report.json"});
  std::ofstream(dir.file("out/notes.txt")) << "mine";
  try {
    StagedFolder staged(out, "");
    FAIL() << "replaced a folder holding notes.txt";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("notes.txt"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(dir.file("out/notes.txt")));
  EXPECT_TRUE(fs::exists(dir.file("out/report.json")));
}

TEST(StagedFolder, RefusesTheInputFolderAndFoldersHoldingIt) {
  test::TempDir dir("staged_input");
  const std::string scans = dir.file("data/scans");
  fs::create_directories(scans);
  for (const std::string& out : {scans, scans + "/", scans + "/.", dir.file("data"), dir.file("data/../data"),
                                 dir.path().string()})
    EXPECT_THROW(StagedFolder(out, scans), InputError) << out;
  EXPECT_EQ(entries(scans), 0u);
  EXPECT_EQ(entries(dir.path()), 1u);
  commit_files(scans + "/out", scans, {"report.json"});  // inside it is fine: scans are read non-recursively
  EXPECT_TRUE(fs::exists(scans + "/out/report.json"));
}

TEST(StagedFolder, FileInTheWayIsAnInputError) {
  test::TempDir dir("staged_file");
  std::ofstream(dir.file("f")) << "x";
  EXPECT_THROW(StagedFolder(dir.file("f"), ""), InputError);
  EXPECT_THROW(StagedFolder(dir.file("f/out"), ""), InputError);
}

}  // namespace
