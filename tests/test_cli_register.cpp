// `jointscan register` end to end (docs/cli.md#register): JSON output on a known motion, --init, --coarse,
// and every kind of bad input -> exit 2 with a message naming the file and the problem.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "jointscan/core/rotation.hpp"
#include "jointscan/io/ply.hpp"
#include "test_helpers.hpp"

namespace jointscan {
namespace {

// A bumpy asymmetric height field (as in test_registration.cpp), `n` random samples.
PointCloud surface(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 0.002);
  PointCloud c;
  for (int i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    c.points.emplace_back(x, y, 0.25 * std::sin(2.5 * x + 0.5) * std::cos(3 * y) + 0.15 * x * x + g(rng));
  }
  return c;
}

Eigen::Isometry3d known_motion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_about(Eigen::Vector3d(1, -2, 0.5).normalized(), 6.0 * M_PI / 180);
  T.translation() = Eigen::Vector3d(0.04, -0.03, 0.05);
  return T;
}

class CliRegister : public ::testing::Test {
 protected:
  void SetUp() override {
    target_ = dir_.file("target.ply");
    source_ = dir_.file("source.ply");
    write_ply(target_, surface(4000, 1));
    PointCloud s = surface(3000, 2);
    for (auto& p : s.points) p = known_motion().inverse() * p;
    write_ply(source_, s);
  }
  std::string q(const std::string& s) const { return "'" + s + "'"; }
  void write_text(const std::string& name, const std::string& text) const {
    std::ofstream(dir_.file(name), std::ios::binary) << text;
  }
  // Exit 2 and a message on stderr naming `file` and containing `what`.
  void expect_input_error(const std::string& args, const std::string& file,
                          const std::string& what) const {
    const auto r = test::run_jointscan("register " + args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  test::TempDir dir_{"cli_register"};
  std::string target_, source_;
};

TEST_F(CliRegister, JsonHasTheSpecKeysAndTheTransformIsRight) {
  const auto r = test::run_jointscan("register " + q(source_) + " " + q(target_) + " --coarse off --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"transform", "rmse", "inlier_fraction", "iterations", "converged"})
    EXPECT_TRUE(j.contains(key)) << key;
  Eigen::Matrix4d M;
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) M(a, b) = j["transform"][a][b].get<double>();
  const Eigen::Matrix4d truth = known_motion().matrix();
  EXPECT_LT(rotation_angle(M.topLeftCorner<3, 3>() * truth.topLeftCorner<3, 3>().transpose()),
            0.1 * M_PI / 180);
  EXPECT_LT((M.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm(), 0.003);
  EXPECT_EQ(M.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  EXPECT_TRUE(j["converged"].get<bool>());
  EXPECT_GT(j["inlier_fraction"].get<double>(), 0.9);
  EXPECT_GT(j["iterations"].get<int>(), 0);
  EXPECT_LT(j["rmse"].get<double>(), 0.01);
}

TEST_F(CliRegister, InitFileIsTheStartingPose) {
  // Starting from the truth, a capped single iteration must stay near it.
  std::ostringstream m;
  m.precision(17);
  const Eigen::Matrix4d T = known_motion().matrix();
  for (int a = 0; a < 4; ++a) m << T(a, 0) << " " << T(a, 1) << " " << T(a, 2) << " " << T(a, 3) << "\n";
  write_text("init.txt", "# truth\n" + m.str());
  const auto r = test::run_jointscan("register " + q(source_) + " " + q(target_) + " --init " +
                                     q(dir_.file("init.txt")) + " --coarse off --max-iterations 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["transform"][0][3].get<double>(), T(0, 3), 0.003);
  EXPECT_EQ(j["iterations"].get<int>(), 1);
}

TEST_F(CliRegister, HelpAndUsageErrors) {
  EXPECT_EQ(test::run_jointscan("register --help").exit_code, 0);
  EXPECT_EQ(test::run_jointscan("register " + q(source_)).exit_code, 2);
  EXPECT_EQ(test::run_jointscan("register " + q(source_) + " " + q(target_) + " --coarse maybe").exit_code, 2);
  EXPECT_EQ(test::run_jointscan("register " + q(source_) + " " + q(target_) + " --bogus").exit_code, 2);
  EXPECT_EQ(test::run_jointscan("register " + q(source_) + " " + q(target_) + " --kernel l2").exit_code, 2);
}

TEST_F(CliRegister, BadInputFilesExitTwoNamingTheFile) {
  const std::string missing = dir_.file("missing.ply");
  expect_input_error(q(missing) + " " + q(target_), missing, "no such file");
  write_text("empty.ply", "");
  expect_input_error(q(dir_.file("empty.ply")) + " " + q(target_), dir_.file("empty.ply"), "empty");
  write_text("notply.ply", "OFF\n3 1 0\n");
  expect_input_error(q(target_) + " " + q(dir_.file("notply.ply")), dir_.file("notply.ply"), "not a PLY");
  // Truncated binary: the header promises 1000 vertices, the data holds 10.
  std::string truncated = "ply\nformat binary_little_endian 1.0\nelement vertex 1000\n"
                          "property float x\nproperty float y\nproperty float z\nend_header\n";
  truncated.append(120, '\1');
  write_text("truncated.ply", truncated);
  expect_input_error(q(dir_.file("truncated.ply")) + " " + q(target_), dir_.file("truncated.ply"), "truncated");
  // Wrong counts: more vertex lines than declared.
  write_text("counts.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                           "property float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  expect_input_error(q(dir_.file("counts.ply")) + " " + q(target_), dir_.file("counts.ply"), "counts");
  // 12 vertices, 5 of them NaN: 7 valid points.
  PointCloud few;
  for (int i = 0; i < 12; ++i)
    few.points.emplace_back(i < 5 ? std::numeric_limits<double>::quiet_NaN() : i, i * 0.5, i * i);
  write_ply(dir_.file("few.ply"), few);
  expect_input_error(q(dir_.file("few.ply")) + " " + q(target_), dir_.file("few.ply"), "at least 10");
}

TEST_F(CliRegister, BadInitFilesExitTwo) {
  const std::string init = dir_.file("init.txt");
  expect_input_error(q(source_) + " " + q(target_) + " --init " + q(init), init, "cannot open");
  write_text("init.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0\n");
  expect_input_error(q(source_) + " " + q(target_) + " --init " + q(init), init, "16 numbers");
  write_text("init.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  expect_input_error(q(source_) + " " + q(target_) + " --init " + q(init), init, "rigid");
  write_text("init.txt", "1 0 0 0\n0 1 0 zero\n0 0 1 0\n0 0 0 1\n");
  expect_input_error(q(source_) + " " + q(target_) + " --init " + q(init), init, "not a finite number");
}

TEST(CliRegisterBunny, FromTheIdentityWithCoarseAuto) {
  const std::string dir = test::shared_data("stanford-bunny");
  if (dir.empty()) GTEST_SKIP() << "shared data absent";
  const auto r = test::run_jointscan("register '" + dir + "/bun045.ply' '" + dir +
                                     "/bun000.ply' --coarse auto --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  Eigen::Matrix3d R;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) R(a, b) = j["transform"][a][b].get<double>();
  // bun.conf: bun000 is the identity, bun045 has q = (x, y, z, w) below and
  // p_common = R(q)^T p + t, so R_000_from_045 = R(q)^T.
  const Eigen::Matrix3d R_ref =
      Eigen::Quaterniond(0.955586, 0.00548449, -0.294635, -0.0038555).normalized().toRotationMatrix().transpose();
  EXPECT_LT(rotation_angle(R * R_ref.transpose()) * 180 / M_PI, 0.5);
}

}  // namespace
}  // namespace jointscan
