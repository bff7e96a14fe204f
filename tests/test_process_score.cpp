// The acceptance scoring of a `process` output (simulation/process_score.hpp) on a prismatic
// joint: a report made of the simulator's own part poses scores no error, a known error in one
// scan's displacement or rotation is measured as that error, and a scan the output left out
// costs its points' labels.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "jointscan/io/json_eigen.hpp"
#include "jointscan/simulation/process_score.hpp"
#include "jointscan/simulation/scan_session.hpp"
#include "test_helpers.hpp"

namespace jointscan::sim {
namespace {

namespace fs = std::filesystem;
using Eigen::Matrix4d;
using Eigen::Vector3d;
using nlohmann::json;

Matrix4d homogeneous(const json& m) { return matrix_from_json(m); }

class PrismaticScore : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream(dir.file("drawer.json")) << jointscan::test::drawer_description();
    const ArticulatedObject object = load_object_description(dir.file("drawer.json"));
    ScanPlan plan;
    plan.joint_values = {0.05, 0.15, 0.3};
    plan.reposition = true;
    plan.reposition_shift = 0.05;
    PinholeCamera camera;
    camera.width = 160;
    camera.height = 120;
    const SensorSetup setup = default_sensor_setup(object, plan, camera);
    write_session(simulate_session(object, setup, plan, true, true), object, setup, plan, {scans.string()});
    truth = json::parse(std::ifstream(scans / "ground_truth.json"));

    // The output as a perfect `process` would write it: every point's true label, the
    // simulator's part poses with the reference scan's frame as both model frames.
    fs::create_directories(out / "labels");
    const json& ref = truth["scans"][0];
    const Matrix4d ref_from_base = homogeneous(ref["pose_base"]).inverse();
    const Matrix4d ref_from_moving = homogeneous(ref["pose_moving"]).inverse();
    report["joint"] = {{"type", "prismatic"}, {"axis", truth["axis_dir"]}, {"point", truth["axis_point"]}};
    for (const json& s : truth["scans"]) {
      fs::copy_file(scans / s["file"].get<std::string>(), out / "labels" / s["file"].get<std::string>());
      report["input"]["scans"].push_back(s["file"]);
      report["scans"].push_back({{"file", s["file"]},
                                 {"joint_angle_deg", 0.0},
                                 {"pose_base", json_matrix(Matrix4d(homogeneous(s["pose_base"]) * ref_from_base))},
                                 {"pose_moving",
                                  json_matrix(Matrix4d(homogeneous(s["pose_moving"]) * ref_from_moving))}});
    }
  }

  ProcessScore score() {
    std::ofstream(out / "report.json") << report.dump();
    return score_process_output(scans.string(), out.string());
  }

  // Moves scan 2's moving part by `motion` (in the reference frame) before its pose.
  void move_scan_2(const Matrix4d& motion) {
    json& pose = report["scans"][2]["pose_moving"];
    pose = json_matrix(Matrix4d(homogeneous(pose) * motion));
  }

  test::TempDir dir{"process_score"};
  fs::path scans = dir.path() / "scans", out = dir.path() / "out";
  json truth, report;
};

TEST_F(PrismaticScore, TheSimulatorsOwnPosesScoreNoError) {
  const ProcessScore s = score();
  ASSERT_TRUE(s.prismatic);
  ASSERT_TRUE(s.has_axis);
  EXPECT_NEAR(s.axis_error_deg, 0.0, 1e-6);
  EXPECT_NEAR(s.max_displacement_error_fraction, 0.0, 1e-9);
  EXPECT_NEAR(s.max_angle_error_deg, 0.0, 1e-6);
  EXPECT_DOUBLE_EQ(s.position_error_fraction, 0.0);  // a slide has no axis position
  EXPECT_DOUBLE_EQ(s.label_accuracy, 1.0);
  EXPECT_TRUE(meets(s));
}

TEST_F(PrismaticScore, TheAxisReversedWithItsDisplacementsScoresNoError) {
  const Vector3d axis = -Vector3d(truth["axis_dir"][0], truth["axis_dir"][1], truth["axis_dir"][2]);
  report["joint"]["axis"] = json_vector(axis);
  EXPECT_NEAR(score().max_displacement_error_fraction, 0.0, 1e-9);
}

TEST_F(PrismaticScore, ADisplacementErrorIsMeasuredAgainstTheDiagonal) {
  const double diagonal = score().object_diagonal;
  ASSERT_GT(diagonal, 0.0);
  const Vector3d axis(truth["axis_dir"][0], truth["axis_dir"][1], truth["axis_dir"][2]);
  Matrix4d slide = Matrix4d::Identity();
  slide.topRightCorner<3, 1>() = 0.008 * diagonal * axis;
  move_scan_2(slide);
  const ProcessScore s = score();
  EXPECT_NEAR(s.max_displacement_error_fraction, 0.008, 1e-9);
  EXPECT_FALSE(meets(s));                                 // beyond 0.5%
  EXPECT_TRUE(meets(s, widened(ProcessTolerances{}, 2)));  // within twice that
  EXPECT_TRUE(meets(s, kDepthCameraTolerances));          // within 1%
}

TEST_F(PrismaticScore, ATurnOfTheSlidingPartIsAnAngleError) {
  Matrix4d turn = Matrix4d::Identity();
  turn.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7 * M_PI / 180.0, Vector3d::UnitX()).toRotationMatrix();
  move_scan_2(turn);
  const ProcessScore s = score();
  EXPECT_NEAR(s.max_angle_error_deg, 0.7, 1e-6);
  EXPECT_FALSE(meets(s));
  EXPECT_TRUE(meets(s, kDepthCameraTolerances));
}

TEST_F(PrismaticScore, AScanLeftOutHasItsPointsUnassigned) {
  const ProcessScore all = score();
  const std::string file = report["scans"][2]["file"];
  report["scans"].erase(2);
  report["input"]["scans"].erase(2);
  fs::remove(out / "labels" / file);
  const ProcessScore s = score();
  EXPECT_EQ(s.scans_left_out, 1);
  const json& left = truth["scans"][2];
  std::size_t object_points = 0;
  for (const json& t : truth["scans"]) object_points += t["points_base"].get<std::size_t>() + t["points_moving"].get<std::size_t>();
  const double lost = static_cast<double>(left["points_base"].get<std::size_t>() + left["points_moving"].get<std::size_t>());
  EXPECT_NEAR(s.label_accuracy, all.label_accuracy - lost / object_points, 1e-12);
  EXPECT_EQ(s.angle_errors_deg.size(), 2u);
}

}  // namespace
}  // namespace jointscan::sim
