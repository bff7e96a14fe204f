// `jointscan estimate` and `jointscan montecarlo` as docs/cli.md defines them (run as a process).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jointscan/estimation/pose_simulation.hpp"
#include "json_helpers.hpp"
#include "test_helpers.hpp"

using namespace jointscan;
using test::run_jointscan;
using test::vec;

namespace {

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::string write(const test::TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.file(name);
  std::ofstream(path) << text;
  return path;
}

// A noise-free door: joint of known truth, poses written as xyzq lines.
struct Door {
  RevoluteJoint truth;
  std::vector<RigidPose> poses;
};

Door make_door() {
  Door d;
  d.truth.axis_a = Eigen::Vector3d(0.2, -0.3, 0.9).normalized();
  d.truth.axis_b = Eigen::Vector3d(0, 1, 0.1).normalized();
  d.truth.center_a = Eigen::Vector3d(0.3, 0.05, -0.02);
  d.truth.center_b = Eigen::Vector3d(-0.4, 0.1, 1.2);
  std::vector<double> angles;
  for (int k = 0; k < 12; ++k) angles.push_back(k * 0.1);
  d.poses = revolute_poses(d.truth, angles);
  return d;
}

std::string xyzq_text(const std::vector<RigidPose>& poses) {
  std::ostringstream os;
  os.precision(17);
  for (const auto& p : poses) {
    const Eigen::Quaterniond q(p.R);
    os << p.t.x() << " " << p.t.y() << " " << p.t.z() << " " << q.x() << " " << q.y() << " "
       << q.z() << " " << q.w() << "\n";
  }
  return os.str();
}

}  // namespace

TEST(CliEstimate, JsonHasTheSpecKeysAndTheTrueJoint) {
  test::TempDir dir("cli_est_json");
  const Door door = make_door();
  const std::string path = write(dir, "door.txt", xyzq_text(door.poses));
  const auto r = run_jointscan("estimate --json " + quoted(path));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"type", "axis_A", "axis_B", "center_A", "center_B", "angles_deg",
                          "angle_range_deg", "rms_rotation_deg", "rms_translation",
                          "uncertainty", "models"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["type"], "revolute");
  EXPECT_LT(line_angle_deg(vec(j["axis_A"]), door.truth.axis_a), 1e-6);
  EXPECT_LT(line_angle_deg(vec(j["axis_B"]), door.truth.axis_b), 1e-6);
  EXPECT_LT(distance_to_line(vec(j["center_B"]), door.truth.center_b, door.truth.axis_b), 1e-9);
  EXPECT_LT(distance_to_line(vec(j["center_A"]), door.truth.center_a, door.truth.axis_a), 1e-9);
  ASSERT_EQ(j["angles_deg"].size(), door.poses.size());
  EXPECT_NEAR(std::abs(j["angles_deg"].back().get<double>()), 1.1 * 180 / M_PI, 1e-6);
  EXPECT_NEAR(j["angle_range_deg"].get<double>(), 1.1 * 180 / M_PI, 1e-6);
  EXPECT_LT(j["rms_translation"].get<double>(), 1e-9);
  EXPECT_TRUE(j["uncertainty"].contains("axis_deg"));
  // Every joint type is a candidate with its BIC score; the winner has the lowest.
  ASSERT_EQ(j["models"].size(), 7u);
  double best = 1e300;
  std::string best_type;
  for (const auto& m : j["models"])
    if (m["score"].get<double>() < best) best = m["score"].get<double>(), best_type = m["type"];
  EXPECT_EQ(best_type, "revolute");
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(CliEstimate, TextOutputAndEveryFormat) {
  test::TempDir dir("cli_est_formats");
  const Door door = make_door();
  std::ostringstream tum, csv;
  tum.precision(17);
  csv.precision(17);
  csv << "file,tx,ty,tz,qx,qy,qz,qw\n";
  for (std::size_t i = 0; i < door.poses.size(); ++i) {
    const auto& p = door.poses[i];
    const Eigen::Quaterniond q(p.R);
    tum << 100.0 + i << " " << p.t.x() << " " << p.t.y() << " " << p.t.z() << " " << q.x() << " "
        << q.y() << " " << q.z() << " " << q.w() << "\n";
    csv << "scan_" << i << ".ply," << p.t.x() << "," << p.t.y() << "," << p.t.z() << "," << q.x()
        << "," << q.y() << "," << q.z() << "," << q.w() << "\n";
  }
  const std::vector<std::pair<std::string, std::string>> files{
      {write(dir, "a.txt", xyzq_text(door.poses)), "xyzq"},
      {write(dir, "b.tum", tum.str()), "tum"},
      {write(dir, "c.csv", csv.str()), "csv"}};
  for (const auto& [path, format] : files) {
    for (const std::string& option : {std::string(), "--format " + format}) {
      const auto r = run_jointscan("estimate --json " + option + " " + quoted(path));
      ASSERT_EQ(r.exit_code, 0) << format << ": " << r.err;
      const auto j = nlohmann::json::parse(r.out);
      EXPECT_LT(line_angle_deg(vec(j["axis_B"]), door.truth.axis_b), 1e-6) << format;
      EXPECT_EQ(j["angles_deg"].size(), door.poses.size()) << format;
    }
  }
  const auto text = run_jointscan("estimate " + quoted(files[0].first));
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("axis"), std::string::npos);
  EXPECT_NE(text.out.find("center"), std::string::npos);
  EXPECT_FALSE(nlohmann::json::accept(text.out));  // text, not JSON
  EXPECT_EQ(run_jointscan("estimate --format ply " + quoted(files[0].first)).exit_code, 2);
  EXPECT_EQ(run_jointscan("estimate --bogus " + quoted(files[0].first)).exit_code, 2);
  EXPECT_EQ(run_jointscan("estimate").exit_code, 2);
  EXPECT_EQ(run_jointscan("estimate --help").exit_code, 0);
}

TEST(CliEstimate, MalformedInputExits2WithFileAndLine) {
  test::TempDir dir("cli_est_bad");
  struct Case {
    std::string name, text, where;
  };
  const std::vector<Case> cases{
      {"empty.txt", "", ": "},
      {"columns.txt", "1 2 3 0 0 0 1\n1 2 3 0 0\n", ":2: "},
      {"nan.txt", "1 2 3 0 0 0 1\n1 2 3 nan 0 0 1\n", ":2: "},
      {"zero_q.txt", "1 2 3 0 0 0 1\n\n1 2 3 0 0 0 0\n", ":3: "},
      {"text.txt", "1 2 3 0 0 0 1\nx y z a b c d\n", ":2: "},
  };
  for (const auto& c : cases) {
    const std::string path = write(dir, c.name, c.text);
    const auto r = run_jointscan("estimate " + quoted(path));
    EXPECT_EQ(r.exit_code, 2) << c.name;
    EXPECT_NE(r.err.find(path + c.where), std::string::npos) << c.name << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << c.name;
  }
  const std::string missing = dir.file("missing.txt");
  const auto r = run_jointscan("estimate " + quoted(missing));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
  // A device is refused at once (reading it grew to gigabytes).
  const auto device = run_jointscan("estimate /dev/zero");
  EXPECT_EQ(device.exit_code, 2);
  EXPECT_NE(device.err.find("/dev/zero: is not a regular file"), std::string::npos) << device.err;
}

TEST(CliEstimate, DegenerateMotionExits1WithAReason) {
  test::TempDir dir("cli_est_degenerate");
  // Parts that do not move are a rigid joint (joint-type selection), not an error.
  const std::string still = write(dir, "still.txt", "1 2 3 0 0 0 1\n1 2 3 0 0 0 1\n1 2 3 0 0 0 1\n");
  const auto r = run_jointscan("estimate --json " + quoted(still));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["type"], "rigid");
  // Too few poses and no motion: no result.
  const auto two_still = run_jointscan("estimate --json " + quoted(write(dir, "two_still.txt", "1 2 3 0 0 0 1\n1 2 3 0 0 0 1\n")));
  EXPECT_EQ(two_still.exit_code, 1);
  EXPECT_TRUE(two_still.out.empty());
  EXPECT_NE(two_still.err.find("same rotation"), std::string::npos) << two_still.err;
  // A weak but usable motion succeeds and warns on stderr.
  Door door = make_door();
  door.poses.resize(2);
  const auto w = run_jointscan("estimate --json " + quoted(write(dir, "two.txt", xyzq_text(door.poses))));
  EXPECT_EQ(w.exit_code, 0) << w.err;
  EXPECT_NE(w.err.find("warning"), std::string::npos);
  EXPECT_TRUE(nlohmann::json::accept(w.out));
}

TEST(CliMontecarlo, CsvHasTheSpecHeaderAndOneRowPerMethodConditionAndParam) {
  const auto r = run_jointscan("montecarlo --trials 20 --seed 3 --csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "method,range_deg,samples,param,mean,sd");
  int paper = 0, method_a = 0, crlb = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<std::string> f;
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 6u) << line;
    paper += f[0] == "paper";
    method_a += f[0] == "method_a";
    if (f[0] == "crlb") {
      ++crlb;
      EXPECT_EQ(std::stod(f[5]), 0.0);
      EXPECT_EQ(f[3].rfind("axis_", 0), 0u);
    }
    EXPECT_GT(std::stod(f[4]), 0.0) << line;
  }
  EXPECT_EQ(paper, 36);
  EXPECT_EQ(method_a, 36);
  EXPECT_EQ(crlb, 18);
  // Same seed, same output; --methods selects.
  EXPECT_EQ(run_jointscan("montecarlo --trials 20 --seed 3 --csv").out, r.out);
  const auto only = run_jointscan("montecarlo --trials 5 --methods paper --csv");
  ASSERT_EQ(only.exit_code, 0);
  EXPECT_EQ(std::count(only.out.begin(), only.out.end(), '\n'), 1 + 36);
  EXPECT_EQ(run_jointscan("montecarlo --methods nope").exit_code, 2);
  EXPECT_EQ(run_jointscan("montecarlo --trials 0").exit_code, 2);
  const auto help = run_jointscan("montecarlo --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("true axis line"), std::string::npos);
  const auto table = run_jointscan("montecarlo --trials 5");
  EXPECT_EQ(table.exit_code, 0);
  EXPECT_NE(table.out.find("axis_A [deg]"), std::string::npos);
}
