// `jointscan process` end to end: every output file (docs/file-formats.md), accuracy against the simulator's
// ground truth, and bad input (exit codes, messages, nothing half-written).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "jointscan/core/rotation.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/pipeline/process.hpp"
#include "jointscan/simulation/process_score.hpp"
#include "json_helpers.hpp"
#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using jointscan::test::read_json;
using jointscan::test::run_jointscan;
using jointscan::test::vec;
using jointscan::test::TempDir;
using nlohmann::json;

// testdata/pliers (the paper's ~30 deg case, object moved between scans) and one `process`
// run over it, shared by the tests of this fixture.
class ProcessPliers : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("process_pliers");
    scans_ = jointscan::test::testdata("pliers");
    out_ = (dir_->path() / "out").string();
    result_ = new jointscan::test::CommandResult(
        run_jointscan("process \"" + scans_ + "\" -o \"" + out_ + "\""));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete dir_;
  }
  static TempDir* dir_;
  static std::string scans_, out_;
  static jointscan::test::CommandResult* result_;
};
TempDir* ProcessPliers::dir_ = nullptr;
std::string ProcessPliers::scans_, ProcessPliers::out_;
jointscan::test::CommandResult* ProcessPliers::result_ = nullptr;

TEST_F(ProcessPliers, WritesEveryOutputFile) {
  ASSERT_EQ(result_->exit_code, 0) << result_->err;
  EXPECT_NE(result_->err.find("align: scan 2 of 8"), std::string::npos) << result_->err;
  const fs::path out(out_);
  const json report = read_json(out / "report.json");
  for (const char* key : {"jointscan_version", "input", "joint", "scans", "parts", "warnings"})
    EXPECT_TRUE(report.contains(key)) << key;
  for (const char* key : {"type", "axis", "point", "axis_moving", "center_moving", "axis_base",
                          "center_base", "angle_range_deg", "uncertainty"})
    EXPECT_TRUE(report["joint"].contains(key)) << key;
  ASSERT_EQ(report["scans"].size(), 8u);
  for (const auto& s : report["scans"])
    for (const char* key : {"file", "joint_angle_deg", "pose_base", "pose_moving", "points",
                            "points_base", "points_moving", "rms_base", "rms_moving"})
      EXPECT_TRUE(s.contains(key)) << key;
  for (const char* mesh : {"part_base.ply", "part_moving.ply", "axis.ply", "overlay.ply"}) {
    const auto cloud = jointscan::read_ply((out / mesh).string());
    EXPECT_GT(cloud.faces.size(), 0u) << mesh;
    EXPECT_EQ(cloud.colors.size(), cloud.size()) << mesh;
  }
  for (const auto& s : report["scans"]) {
    const std::string file = s["file"];
    const auto input = jointscan::read_ply((fs::path(scans_) / file).string());
    const auto labelled = jointscan::read_ply((out / "labels" / file).string());
    ASSERT_EQ(labelled.size(), input.size()) << file;
    ASSERT_EQ(labelled.labels.size(), input.size()) << file;
    for (auto l : labelled.labels) ASSERT_TRUE(l == 0 || l == 1 || l == 2) << file;
  }
  std::ifstream poses(out / "poses.csv");
  std::string header;
  std::getline(poses, header);
  EXPECT_EQ(header, "file,tx,ty,tz,qx,qy,qz,qw");
  const auto estimate = run_jointscan("estimate \"" + (out / "poses.csv").string() + "\" --json");
  EXPECT_EQ(estimate.exit_code, 0) << estimate.err;
  // Nothing but the outputs: no temporary sibling left beside OUT_DIR.
  for (const auto& e : fs::directory_iterator(dir_->path()))
    EXPECT_EQ(e.path().filename().string().find(".out."), std::string::npos) << e.path();
}

TEST_F(ProcessPliers, AxisWithinThePaperHardCaseTolerance) {
  ASSERT_EQ(result_->exit_code, 0) << result_->err;
  const json truth = read_json(fs::path(scans_) / "ground_truth.json");
  const json report = read_json(fs::path(out_) / "report.json");
  const Eigen::Vector3d axis = vec(report["joint"]["axis"]);
  // Pliers at about 30 degrees of range: axis direction within 1.5 degrees (the paper's hard case).
  EXPECT_LE(jointscan::line_angle_deg(axis, vec(truth["axis_dir"])), 1.5);
  EXPECT_NEAR(report["joint"]["angle_range_deg"].get<double>(),
              truth["scans"].back()["joint_angle_deg"].get<double>(), 1.5);
}

// The acceptance figures against the simulator's ground truth (process_score.hpp,
// docs/testing.md#acceptance-figures): axis direction
// within 0.5 deg, axis position within 0.5% of the object's bounding-box diagonal, every scan's
// joint angle within 0.5 deg, and 97% of the points with a true part label labelled as that part.
void expect_ground_truth(const std::string& scans, const std::string& out) {
  const jointscan::sim::ProcessScore score = jointscan::sim::score_process_output(scans, out);
  // The labels' figure (pliers 97.7%: what is left is mostly the rivet, which turns about its own
  // axis and touches only the moving half's boss, so no motion or geometry assigns it; cabinet
  // 98.1%).
  EXPECT_GE(score.label_accuracy, 0.97) << scans;
  ASSERT_TRUE(score.has_axis) << scans << ": " << score.type;
  EXPECT_LE(score.axis_error_deg, 0.5);
  EXPECT_LE(score.position_error_fraction, 0.005);
  for (const auto& [file, error] : score.angle_errors_deg) EXPECT_LE(error, 0.5) << file;
  EXPECT_TRUE(jointscan::sim::meets(score));
  // Each part's fit to the other scans' points of it is at the sensor's noise (the residuals
  // run along the surface normal, the noise along the ray: a little under to a little over
  // sigma), not at the part's misalignment.
  const json truth = read_json(fs::path(scans) / "ground_truth.json");
  const json report = read_json(fs::path(out) / "report.json");
  const double sigma = truth["sensor"]["noise_sigma"];
  for (const auto& s : report["scans"])
    for (const char* key : {"rms_base", "rms_moving"}) {
      EXPECT_GT(s[key].get<double>(), 0.5 * sigma) << s["file"] << " " << key;
      EXPECT_LT(s[key].get<double>(), 2.0 * sigma) << s["file"] << " " << key;
    }
}

TEST_F(ProcessPliers, MatchesTheGroundTruth) {
  ASSERT_EQ(result_->exit_code, 0) << result_->err;
  expect_ground_truth(scans_, out_);
}

// testdata/cabinet: a flat door on a box, 90 deg in 18 deg steps, object moved between scans.
// Registered alone the door slides along its plane and the box along its edges; the joint
// refinement holds each by the other.
TEST(ProcessCabinet, MatchesTheGroundTruth) {
  TempDir dir("process_cabinet");
  const std::string scans = jointscan::test::testdata("cabinet"), out = (dir.path() / "out").string();
  const auto result = run_jointscan("process \"" + scans + "\" -o \"" + out + "\" --quiet");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  expect_ground_truth(scans, out);
}

// Simulates a scan set into DIR/scans with `simulate_args` (the object, the plan, the seed), runs
// `process` on it into DIR/out and returns its result; the set and its output stay in DIR.
jointscan::test::CommandResult simulate_and_process(const TempDir& dir, const std::string& simulate_args) {
  const std::string scans = dir.file("scans"), out = dir.file("out");
  const auto simulated = run_jointscan("simulate " + simulate_args + " -o \"" + scans + "\"");
  EXPECT_EQ(simulated.exit_code, 0) << simulated.err;
  return run_jointscan("process \"" + scans + "\" -o \"" + out + "\" --quiet");
}

// testdata/README.md's cabinet command, with another seed.
std::string cabinet_with_seed(int seed) {
  return "--object builtin:cabinet --angles 0,18,36,54,72,90 --reposition --reposition-deg 15 --width 240 "
         "--height 180 --seed " + std::to_string(seed);
}

// The cabinet simulated with seed 12 (testdata/README.md's cabinet command): the chain from the
// reference (door closed, flush with the frame) slides the door so that the joint from it leaves
// a part 2.3 noise sigmas off the other scans' points of it; that is rejected, and the chain
// rooted at the middle scan meets every figure. (From the reference alone this set gave a joint
// with one scan's angle 170 deg off.)
TEST(ProcessCabinet, AFailedChainIsRejectedAndRootedElsewhere) {
  TempDir dir("process_cabinet_seed12");
  const std::string scans = dir.file("scans"), out = dir.file("out");
  const auto result = simulate_and_process(dir, cabinet_with_seed(12));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.err.find("no result from the chain rooted at scan_00.ply (the part poses do not put the parts"),
            std::string::npos) << result.err;
  const json report = read_json(fs::path(out) / "report.json");
  ASSERT_FALSE(report["warnings"].empty());
  EXPECT_EQ(report["warnings"][0].get<std::string>().rfind("scans aligned along a chain rooted at scan_02.ply", 0), 0u)
      << report["warnings"][0];
  EXPECT_EQ(report["input"]["reference"], "scan_00.ply");
  expect_ground_truth(scans, out);
}

// The cabinet simulated with seed 4 (testdata/README.md's cabinet command): without the
// articulated placement (articulated_placement.hpp) every chain root tried ends in no result;
// with it, the chain rooted at scan_01 meets every figure.
TEST(ProcessCabinet, ScansOffTheJointArePlacedUnderIt) {
  TempDir dir("process_cabinet_seed4");
  const auto result = simulate_and_process(dir, cabinet_with_seed(4));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  expect_ground_truth(dir.file("scans"), dir.file("out"));
}

// The scored output of dir's scans/ and out/: a joint within the laser figures (axis 0.5 deg,
// position 0.5% of the diagonal, every scan's angle 0.5 deg), labels at least `min_labels`.
void expect_laser_joint_figures(const TempDir& dir, double min_labels) {
  const jointscan::sim::ProcessScore score = jointscan::sim::score_process_output(dir.file("scans"), dir.file("out"));
  ASSERT_TRUE(score.has_axis) << score.type;
  EXPECT_LE(score.axis_error_deg, 0.5);
  EXPECT_LE(score.position_error_fraction, 0.005);
  EXPECT_LE(score.max_angle_error_deg, 0.5);
  EXPECT_GE(score.label_accuracy, min_labels);
}

// The pliers moved about on a table that stays put before the sensor (simulate --table
// --reposition): the table is found as background in every scan and left out, so the chain does
// not take it for the base nor the object for its moving part; none of its points is labelled
// the moving part. Measured (seed 2): axis 0.15 deg, position 0.16%, worst angle 0.08 deg,
// labels 96.7% (the table sliver at the parts' rim goes with the table).
TEST(ProcessBackground, ObjectMovedOnATableThatStaysPut) {
  TempDir dir("process_table");
  const auto result = simulate_and_process(
      dir, "--object builtin:pliers --scans 8 --reposition --reposition-deg 15 --width 400 --height 300 --seed 2 --table");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const json report = read_json(dir.path() / "out" / "report.json");
  bool named = false;
  for (const auto& w : report["warnings"]) named |= w.get<std::string>().rfind("points on background planes", 0) == 0;
  EXPECT_TRUE(named) << report["warnings"];
  std::size_t table = 0, table_moving = 0;
  for (const auto& s : report["scans"]) {
    const std::string file = s["file"];
    const jointscan::PointCloud input = jointscan::read_ply(dir.file("scans/" + file));
    const jointscan::PointCloud labelled = jointscan::read_ply(dir.file("out/labels/" + file));
    ASSERT_EQ(labelled.labels.size(), input.size()) << file;
    for (std::size_t k = 0; k < input.size(); ++k)
      if (input.labels[k] == 3) ++table, table_moving += labelled.labels[k] == 1;
  }
  EXPECT_GT(table, 100000u);
  EXPECT_LT(table_moving, 0.001 * table) << table_moving << " of " << table;
  expect_laser_joint_figures(dir, 0.95);
}

// A hand-held laser scanner carried around the pliers on the floor of a room with two walls
// (simulate --handheld --floor --walls): the floor and the walls are found as background in every
// scan (a wall the pliers cast no shadow on is background by their footprint,
// docs/pipeline.md#background) and the joint meets the laser figures. Before, the failing wall
// took the floor with it, the floor stayed in the scans as a part, and the run gave no result
// after 120 s. Measured (seed 2): axis 0.25 deg, position 0.06%, worst angle 0.07 deg, labels
// 97.5%.
TEST(ProcessBackground, HandHeldScannerInARoom) {
  TempDir dir("process_room");
  const auto result = simulate_and_process(
      dir, "--object builtin:pliers --scans 8 --handheld --floor --walls --width 320 --height 240 --seed 2");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  expect_laser_joint_figures(dir, 0.97);
}

// The laptop seen by a structured-light camera (simulate --sensor structured-light, seed 2): its
// keyboard and lid are flat, and each slides along its plane as it is registered, so that the
// joint from the part poses fixes the axis's position to 2.9% of the object's size (1 sigma) and
// puts the axis 9.2 deg and 5.3% of the diagonal off the truth. An axis the poses fix no better
// than kMaxAxisPointSigmaFraction (docs/pipeline.md#joint-decisions) is no result rather than a
// wrong answer.
TEST(ProcessDepthCamera, AnAxisThePosesDoNotFixIsNoResult) {
  TempDir dir("process_flat_parts");
  const auto result = simulate_and_process(
      dir, "--object builtin:laptop --sensor structured-light --width 320 --height 240 --seed 2");
  EXPECT_EQ(result.exit_code, 1) << result.err;
  EXPECT_NE(result.err.find("the part poses do not determine the joint: the revolute axis's position is uncertain by"),
            std::string::npos) << result.err;
  const json report = read_json(dir.path() / "out" / "report.json");
  EXPECT_EQ(report["joint"]["type"], "rigid");
}

// The pliers at 1000 x 750 pixels, ~35k points a scan, processed with a working sample of 20000
// points a scan (ProcessOptions::working_points, docs/pipeline.md#working-resolution): the stages
// run on the density-adaptive sample, the labels still cover every input point (each its nearest
// working point's) and the output meets the acceptance figures.
TEST(ProcessWorkingResolution, LargeScansAreSampledAndLabelledWhole) {
  TempDir dir("process_working");
  const auto simulated = run_jointscan("simulate --object builtin:pliers --scans 8 --reposition --reposition-deg 15 "
                                       "--width 1000 --height 750 -o \"" + dir.file("scans") + "\"");
  ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
  jointscan::pipeline::ProcessOptions options;
  options.scan_dir = dir.file("scans");
  options.out_dir = dir.file("out");
  options.quiet = true;
  options.working_points = 20000;
  const jointscan::pipeline::ProcessOutcome outcome = jointscan::pipeline::process_scan_folder(options);
  ASSERT_TRUE(outcome.no_joint_reason.empty()) << outcome.no_joint_reason;
  const json report = read_json(dir.path() / "out" / "report.json");
  for (const auto& s : report["scans"]) {
    const std::string file = s["file"];
    const jointscan::PointCloud input = jointscan::read_ply(dir.file("scans/" + file));
    const jointscan::PointCloud labelled = jointscan::read_ply(dir.file("out/labels/" + file));
    EXPECT_GT(input.size(), 30000u) << file;
    ASSERT_EQ(labelled.labels.size(), input.size()) << file;
    EXPECT_EQ(s["points"].get<std::size_t>(), input.size()) << file;  // no background in view
  }
  expect_ground_truth(dir.file("scans"), dir.file("out"));
}

// The dishwasher set: the CAD dishwasher of the shared data (JOINTSCAN_SHARED_DATA_DIR), 8 scans with the door from 0
// to 80 deg, the object moved by up to 20 deg and 5 cm between scans. The door is seen from
// outside in the first two scans and from inside in the last four. Registered one part at a
// time, the closed door's outer face lies on the frame behind it (the base slid by the door's
// thickness) and the outside onto the inside; the articulated placement and the
// joint-constrained fit hold both parts at once (articulated_placement.hpp).
TEST(ProcessDishwasher, MatchesTheGroundTruth) {
  const std::string mesh_dir = jointscan::test::shared_data("");
  if (jointscan::test::shared_data("cad/dishwasher/ktc_dishwasher.stl").empty())
    GTEST_SKIP() << "../shared/data/cad/dishwasher is absent";
  TempDir dir("process_dishwasher");
  const std::string description =
      (fs::path(JOINTSCAN_TESTDATA_DIR).parent_path() / "tests/data/dishwasher.json").string();
  const auto result = simulate_and_process(
      dir, "--object \"" + description + "\" --mesh-dir \"" + mesh_dir +
               "\" --angles 0,-11.4286,-22.8571,-34.2857,-45.7143,-57.1429,-68.5714,-80 --reposition "
               "--reposition-deg 20 --reposition-shift 0.05 --seed 1");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string scans = dir.file("scans"), out = dir.file("out");
  expect_ground_truth(scans, out);
}

// Two scans, the pliers at 0 and 30 deg (the object moved between them): the joint from the
// one relative motion and the registrations' covariance of it (two_pose_joint.hpp), with every
// output written as for N scans, the axis within 1 deg and its position within 1% of the
// object's diagonal, and 1-sigma error bars that are neither zero nor so wide as to say nothing.
TEST(ProcessTwoScans, PliersAreRevoluteFromOneRelativeMotion) {
  TempDir dir("process_two_scans");
  const auto result = simulate_and_process(
      dir, "--object builtin:pliers --angles 0,30 --reposition --reposition-deg 15 --width 400 --height 300 --seed 1");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string scans = dir.file("scans"), out = dir.file("out");
  const jointscan::sim::ProcessScore score = jointscan::sim::score_process_output(scans, out);
  EXPECT_EQ(score.type, "revolute");
  ASSERT_TRUE(score.has_axis);
  EXPECT_LE(score.axis_error_deg, 1.0);
  EXPECT_LE(score.position_error_fraction, 0.01);
  for (const auto& [file, error] : score.angle_errors_deg) EXPECT_LE(error, 1.0) << file;
  EXPECT_GE(score.label_accuracy, 0.95);
  EXPECT_GT(score.axis_sigma_deg, 0.0);
  EXPECT_LT(score.axis_sigma_deg, 1.0);
  EXPECT_GT(score.point_sigma, 0.0);
  EXPECT_LT(score.point_sigma, 0.01 * score.object_diagonal);
  const json report = read_json(fs::path(out) / "report.json");
  ASSERT_EQ(report["scans"].size(), 2u);
  for (const char* mesh : {"part_base.ply", "part_moving.ply", "axis.ply", "overlay.ply"})
    EXPECT_GT(jointscan::read_ply((fs::path(out) / mesh).string()).faces.size(), 0u) << mesh;
  for (const auto& s : report["scans"]) EXPECT_TRUE(fs::exists(fs::path(out) / "labels" / s["file"].get<std::string>()));
}

TEST(ProcessBadInput, EmptyFolder) {
  TempDir dir("process_empty");
  fs::create_directories(dir.path() / "scans");
  const auto r = run_jointscan("process \"" + dir.file("scans") + "\" -o \"" + dir.file("out") + "\" --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no *.ply scans"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
}

// Two tiny simulated scans plus a corrupt one.
void make_scans(const TempDir& dir, int good) {
  const auto sim = run_jointscan("simulate --object builtin:pliers --scans 2 --width 200 --height 150 "
                                 "--seed 3 -o \"" + dir.file("sim") + "\"");
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  fs::create_directories(dir.path() / "scans");
  for (int i = 0; i < good; ++i) {
    const std::string name = "scan_0" + std::to_string(i) + ".ply";
    fs::copy_file(dir.path() / "sim" / name, dir.path() / "scans" / name);
  }
  std::ofstream(dir.path() / "scans" / "scan_99_corrupt.ply") << "ply\nformat ascii 1.0\nelement vertex 5\n";
}

TEST(ProcessBadInput, OneScanAndACorruptOne) {
  TempDir dir("process_one");
  make_scans(dir, 1);
  const auto r = run_jointscan("process \"" + dir.file("scans") + "\" -o \"" + dir.file("out") + "\" --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("need at least 2 readable scans"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("scan_99_corrupt.ply"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 2);
}

TEST(ProcessBadInput, CorruptScanAmongGoodOnesIsSkipped) {
  TempDir dir("process_corrupt");
  make_scans(dir, 2);
  const auto r = run_jointscan("process \"" + dir.file("scans") + "\" -o \"" + dir.file("out") + "\" --quiet");
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;  // two scans 0 and ~4 deg apart
  EXPECT_NE(r.err.find("scan_99_corrupt.ply"), std::string::npos) << r.err;
  const json report = read_json(dir.path() / "out" / "report.json");
  EXPECT_EQ(report["input"]["scans"].size(), 2u);
  bool named = false;
  for (const auto& w : report["warnings"]) named |= w.get<std::string>().find("scan_99_corrupt.ply") != std::string::npos;
  EXPECT_TRUE(named);
}

// testdata/pliers with the moving part of three scans replaced by a surface no other scan shows
// (the sensor-facing half of a sphere as large as the part, where the part was; e.g. a door
// seen from its inside once it opened past the sensor's line of sight): no joint (exit 1) and
// a message naming those scans, not a joint fitted to what the tracking made of them.
TEST(ProcessBadInput, MovingPartNotFoundInAQuarterOfTheScans) {
  TempDir dir("process_not_found");
  const fs::path scans = dir.path() / "scans";
  fs::create_directories(scans);
  const std::vector<std::string> replaced{"scan_05.ply", "scan_06.ply", "scan_07.ply"};
  for (const auto& entry : fs::directory_iterator(jointscan::test::testdata("pliers"))) {
    if (entry.path().extension() != ".ply") continue;
    const std::string name = entry.path().filename().string();
    jointscan::PointCloud cloud = jointscan::read_ply(entry.path().string());
    cloud.grid_rows = cloud.grid_cols = 0;
    cloud.grid.clear();
    if (std::count(replaced.begin(), replaced.end(), name)) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      std::size_t count = 0;
      for (std::size_t k = 0; k < cloud.size(); ++k)
        if (cloud.labels[k] == 1) c += cloud.points[k], ++count;
      ASSERT_GT(count, 100u) << name;
      c /= static_cast<double>(count);
      double radius2 = 0;
      for (std::size_t k = 0; k < cloud.size(); ++k)
        if (cloud.labels[k] == 1) radius2 += (cloud.points[k] - c).squaredNorm();
      const double radius = std::sqrt(radius2 / count);
      // Even points on the half facing the sensor (at the origin), a golden-angle spiral.
      const Eigen::Vector3d towards_sensor = -c.normalized();
      const Eigen::Matrix3d R = jointscan::smallest_rotation(Eigen::Vector3d::UnitZ(), towards_sensor);
      std::size_t m = 0;
      for (std::size_t k = 0; k < cloud.size(); ++k) {
        if (cloud.labels[k] != 1) continue;
        const double z = 1.0 - (m + 0.5) / count, r = std::sqrt(1 - z * z), a = 2.399963 * m++;
        cloud.points[k] = c + radius * (R * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z));
      }
    }
    cloud.labels.clear();
    jointscan::write_ply((scans / name).string(), cloud);
  }
  const auto r = run_jointscan("process \"" + scans.string() + "\" -o \"" + dir.file("out") + "\" --quiet");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("the moving part was not found in"), std::string::npos) << r.err;
  for (const auto& name : replaced) EXPECT_NE(r.err.find(name), std::string::npos) << name << ": " << r.err;
  const json report = read_json(dir.path() / "out" / "report.json");
  EXPECT_EQ(report["joint"]["type"], "rigid");
}

// testdata/pliers with the moving part cut out of scan_05 (out of view): no point of it
// measures its joint value, so it leaves the result (named in a warning) rather than get an
// angle from where the tracking started; the other seven meet the figures.
TEST(ProcessBadInput, ScanWithoutTheMovingPartLeavesTheResult) {
  TempDir dir("process_moving_out_of_view");
  const fs::path scans = dir.path() / "scans";
  fs::create_directories(scans);
  for (const auto& entry : fs::directory_iterator(jointscan::test::testdata("pliers"))) {
    const std::string name = entry.path().filename().string();
    if (name != "scan_05.ply") {
      fs::copy_file(entry.path(), scans / name);
      continue;
    }
    jointscan::PointCloud cloud = jointscan::read_ply(entry.path().string()), cut;
    for (std::size_t k = 0; k < cloud.size(); ++k)
      if (cloud.labels[k] != 1) cut.points.push_back(cloud.points[k]), cut.labels.push_back(cloud.labels[k]);
    ASSERT_LT(cut.size(), cloud.size());
    jointscan::write_ply((scans / name).string(), cut);
  }
  const std::string out = dir.file("out");
  const auto r = run_jointscan("process \"" + scans.string() + "\" -o \"" + out + "\" --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json report = read_json(fs::path(out) / "report.json");
  ASSERT_EQ(report["scans"].size(), 7u);
  for (const auto& s : report["scans"]) EXPECT_NE(s["file"], "scan_05.ply");
  for (const auto& name : report["input"]["scans"]) EXPECT_NE(name, "scan_05.ply");
  bool named = false;
  for (const auto& w : report["warnings"])
    named = named || w.get<std::string>().rfind("left out of the result: scan_05.ply", 0) == 0;
  EXPECT_TRUE(named) << report["warnings"];
  const jointscan::sim::ProcessScore score = jointscan::sim::score_process_output(scans.string(), out);
  ASSERT_TRUE(score.has_axis) << score.type;
  EXPECT_LE(score.axis_error_deg, 0.5);
  EXPECT_LE(score.position_error_fraction, 0.005);
  EXPECT_EQ(score.angle_errors_deg.size(), 7u);
  for (const auto& [file, error] : score.angle_errors_deg) EXPECT_LE(error, 0.5) << file;
}

// Every file under `dir` with its content.
std::map<std::string, std::string> contents_under(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) {
      std::ifstream in(e.path(), std::ios::binary);
      files[e.path().lexically_relative(dir).string()] =
          std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    }
  return files;
}

TEST(ProcessOutputFolder, NeverDeletesWhatItDidNotWrite) {
  TempDir dir("process_out_safety");
  make_scans(dir, 2);
  const fs::path scans = dir.path() / "scans";
  std::ofstream(dir.path() / "notes.txt") << "beside the scans";
  const auto before = contents_under(dir.path());
  for (const std::string& out : {scans.string(), scans.string() + "/.", scans.string() + "/", dir.path().string()}) {
    const auto r = run_jointscan("process \"" + scans.string() + "\" -o \"" + out + "\" --quiet");
    EXPECT_EQ(r.exit_code, 2) << out << ": " << r.err;
    EXPECT_NE(r.err.find("scan folder"), std::string::npos) << r.err;
    EXPECT_EQ(contents_under(dir.path()), before) << out;
  }
  const fs::path foreign = dir.path() / "mine";
  fs::create_directories(foreign);
  std::ofstream(foreign / "thesis.tex") << "mine";
  const auto r = run_jointscan("process \"" + scans.string() + "\" -o \"" + foreign.string() + "\" --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("did not write"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(foreign / "thesis.tex"));

  // Inside the scan folder is fine (scans are read from the folder itself, not its subfolders),
  // and a second run replaces the first one's output.
  const std::string inside = (scans / "out").string();
  for (int run = 0; run < 2; ++run) {
    const auto ok = run_jointscan("process \"" + scans.string() + "\" -o \"" + inside + "\" --quiet");
    EXPECT_TRUE(ok.exit_code == 0 || ok.exit_code == 1) << ok.err;
    EXPECT_TRUE(fs::exists(scans / "out" / "report.json"));
    const json report = read_json(scans / "out" / "report.json");
    EXPECT_EQ(report["input"]["scans"].size(), 2u) << "run " << run;
  }
  auto after = contents_under(dir.path());
  for (auto it = after.begin(); it != after.end();)
    it = it->first.rfind("scans/out/", 0) == 0 ? after.erase(it) : std::next(it);
  after.erase("mine/thesis.tex");
  EXPECT_EQ(after, before);
}

TEST(ProcessBadInput, UnwritableOutputFolder) {
  TempDir dir("process_unwritable");
  make_scans(dir, 2);
  std::ofstream(dir.path() / "a_file") << "x";
  const auto r = run_jointscan("process \"" + dir.file("scans") + "\" -o \"" +
                               (dir.path() / "a_file" / "out").string() + "\" --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cannot create the output folder"), std::string::npos) << r.err;
}

TEST(ProcessBadInput, MissingOutputOption) {
  const auto r = run_jointscan("process /nonexistent");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("-o OUT_DIR"), std::string::npos) << r.err;
}

}  // namespace
