// The robot models of `jointscan process` and `jointscan export`, checked by the formats' own
// tools: the URDF parsed by urdfdom (and `check_urdf`), the MJCF loaded and stepped by MuJoCo,
// whose joint set to each scan's reported value must put the moving part's mesh where the
// report's part poses put it (within 3 sensor-noise sigmas RMS). Bad input to `export`.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "jointscan/io/ply.hpp"
#include "json_helpers.hpp"
#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using jointscan::test::read_json;
using jointscan::test::run_jointscan;
using jointscan::test::vec;
using jointscan::test::TempDir;
using nlohmann::json;

Eigen::Isometry3d pose_of(const json& rows) {
  Eigen::Isometry3d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = rows[r][c].get<double>();
  return T;
}

double metres_per(const std::string& units) { return units == "mm" ? 1e-3 : units == "cm" ? 1e-2 : 1.0; }

// A testdata set processed once into a temporary folder, shared by the tests of a suite.
struct ProcessedSet {
  std::string name, units;
  std::unique_ptr<TempDir> dir;
  fs::path out;
  int exit_code = -1;
  std::string err;
};

jointscan::test::CommandResult process_scans(const std::string& scans, const fs::path& out, const std::string& units) {
  return run_jointscan("process --quiet --units " + units + " \"" + scans + "\" -o \"" + out.string() + "\"");
}

ProcessedSet process_testdata(const std::string& name, const std::string& units) {
  ProcessedSet set{name, units, std::make_unique<TempDir>("models_" + name), {}, -1, {}};
  set.out = set.dir->path() / "out";
  const auto r = process_scans(jointscan::test::testdata(name), set.out, units);
  set.exit_code = r.exit_code;
  set.err = r.err;
  return set;
}

// World positions of the vertices of MuJoCo geom `geom` in `data` (after mj_forward).
std::vector<Eigen::Vector3d> geom_vertices(const mjModel* m, const mjData* d, int geom) {
  const int mesh = m->geom_dataid[geom];
  std::vector<Eigen::Vector3d> out;
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(d->geom_xmat + 9 * geom);
  const Eigen::Map<const Eigen::Vector3d> t(d->geom_xpos + 3 * geom);
  for (int k = 0; k < m->mesh_vertnum[mesh]; ++k) {
    const float* v = m->mesh_vert + 3 * (m->mesh_vertadr[mesh] + k);
    out.push_back(R * Eigen::Vector3d(v[0], v[1], v[2]) + t);
  }
  return out;
}

void expect_urdf_matches_report(const fs::path& out) {
  const json report = read_json(out / "report.json");
  const auto model = urdf::parseURDFFile((out / "model.urdf").string());
  ASSERT_TRUE(model) << "urdfdom rejects " << (out / "model.urdf");
  ASSERT_TRUE(model->getLink("base") && model->getLink("moving"));
  EXPECT_EQ(model->getRoot()->name, "base");
  const auto joint = model->getJoint("joint");
  ASSERT_TRUE(joint);
  const std::string type = report["joint"]["type"];
  EXPECT_EQ(joint->type, type == "prismatic" ? urdf::Joint::PRISMATIC : urdf::Joint::REVOLUTE) << type;
  const Eigen::Vector3d axis(joint->axis.x, joint->axis.y, joint->axis.z);
  EXPECT_NEAR(axis.dot(vec(report["joint"]["axis"])), 1.0, 1e-9);
  // The joint's line passes through the report's axis point (metres, reference frame).
  const double s = metres_per(report["units"]);
  const Eigen::Vector3d origin(joint->parent_to_joint_origin_transform.position.x,
                               joint->parent_to_joint_origin_transform.position.y,
                               joint->parent_to_joint_origin_transform.position.z);
  EXPECT_LT((origin - s * vec(report["joint"]["point"])).cross(axis).norm(), 1e-6);  // 9 digits written
  ASSERT_TRUE(joint->limits);
  for (const auto& scan : report["scans"]) {
    const double q = type == "prismatic" ? s * scan["joint_displacement"].get<double>()
                                         : scan["joint_angle_deg"].get<double>() * M_PI / 180.0;
    EXPECT_GT(q, joint->limits->lower);
    EXPECT_LT(q, joint->limits->upper);
  }
  for (const char* name : {"base", "moving"}) {
    const auto link = model->getLink(name);
    ASSERT_TRUE(link->inertial) << name;
    EXPECT_GT(link->inertial->mass, 0) << name;
    ASSERT_TRUE(link->visual && link->visual->geometry->type == urdf::Geometry::MESH) << name;
    const auto* mesh = static_cast<const urdf::Mesh*>(link->visual->geometry.get());
    EXPECT_TRUE(fs::exists(out / mesh->filename)) << mesh->filename;
  }
  if (fs::exists("/usr/bin/check_urdf")) {
    const std::string cmd = "check_urdf \"" + (out / "model.urdf").string() + "\" >/dev/null 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
}

// The simulator's relative motion of the report's moving part seen from its base, reference
// frame: the report's part model frames are the reference scan's, so the truth's motion of its
// moving part (pose_base^-1 pose_moving of ground_truth.json) is conjugated by the reference's
// base pose and taken relative to the reference. The pipeline names the parts itself (the
// larger, best-agreed part is the base: for the pliers' two similar halves it may be the
// simulator's moving one), so the motion is inverted when that fits the report better.
std::vector<Eigen::Isometry3d> true_motions(const json& report, const json& truth) {
  std::map<std::string, Eigen::Isometry3d> T_base_from_moving;
  for (const auto& s : truth["scans"])
    T_base_from_moving[s["file"]] = pose_of(s["pose_base"]).inverse() * pose_of(s["pose_moving"]);
  const std::string reference = report["input"]["reference"];
  Eigen::Isometry3d X;
  for (const auto& s : truth["scans"])
    if (s["file"] == reference) X = pose_of(s["pose_base"]);
  std::vector<Eigen::Isometry3d> motions;
  double as_named = 0, swapped = 0;
  for (const auto& s : report["scans"]) {
    const Eigen::Isometry3d Q = X * T_base_from_moving[s["file"]] * T_base_from_moving[reference].inverse() * X.inverse();
    const Eigen::Isometry3d T = pose_of(s["pose_base"]).inverse() * pose_of(s["pose_moving"]);
    as_named += (Q.matrix() - T.matrix()).norm();
    swapped += (Q.inverse().matrix() - T.matrix()).norm();
    motions.push_back(Q);
  }
  if (swapped < as_named)
    for (auto& Q : motions) Q = Q.inverse();
  return motions;
}

struct PoseCheck {
  std::vector<double> model_vs_report, model_vs_truth, report_vs_truth;  // RMS, noise sigmas
};

// Loads model.xml in MuJoCo, sets the joint to each scan's reported value and measures the
// moving mesh's vertices against where the report's poses put them (pose_base^-1 pose_moving,
// the moving part in the base's frame) and where the simulator's truth does, as the RMS in
// the simulated sensor's noise sigmas (the scans' own estimates, the report's noise_sigma,
// run some 20% below it). `origin_m` is the model's origin in the reference frame (metres).
PoseCheck mjcf_pose_check(const fs::path& out, const fs::path& truth_file, const Eigen::Vector3d& origin_m) {
  const json report = read_json(out / "report.json");
  const json truth_json = read_json(truth_file);
  const std::vector<Eigen::Isometry3d> truth = true_motions(report, truth_json);
  const double sigma = truth_json["sensor"]["noise_sigma"].get<double>();
  const double s = metres_per(report["units"]);
  PoseCheck check;
  char error[1000] = "";
  mjModel* m = mj_loadXML((out / "model.xml").string().c_str(), nullptr, error, sizeof error);
  EXPECT_TRUE(m) << error;
  if (!m) return check;
  mjData* d = mj_makeData(m);
  EXPECT_EQ(m->njnt, 1);
  const int geom = mj_name2id(m, mjOBJ_GEOM, "moving");
  EXPECT_GE(geom, 0);
  mj_forward(m, d);
  const std::vector<Eigen::Vector3d> zero = geom_vertices(m, d, geom);
  // At zero the mesh is the process output's part_moving.ply, in metres from the model's
  // origin: the same bounding box.
  const auto ply = jointscan::read_ply((out / "part_moving.ply").string());
  Eigen::AlignedBox3d ply_box, mj_box;
  for (const auto& p : ply.points) ply_box.extend(s * p - origin_m);
  for (const auto& p : zero) mj_box.extend(p);
  EXPECT_LT((ply_box.min() - mj_box.min()).norm() + (ply_box.max() - mj_box.max()).norm(),
            1e-5 * ply_box.diagonal().norm());
  const bool prismatic = report["joint"]["type"] == "prismatic";
  for (std::size_t i = 0; i < report["scans"].size(); ++i) {
    const json& scan = report["scans"][i];
    d->qpos[0] = prismatic ? s * scan["joint_displacement"].get<double>()
                           : scan["joint_angle_deg"].get<double>() * M_PI / 180.0;
    mj_forward(m, d);
    const std::vector<Eigen::Vector3d> moved = geom_vertices(m, d, geom);
    const Eigen::Isometry3d T_report = pose_of(scan["pose_base"]).inverse() * pose_of(scan["pose_moving"]);
    double vs_report = 0, vs_truth = 0, report_truth = 0;
    for (std::size_t k = 0; k < zero.size(); ++k) {
      const Eigen::Vector3d v = (zero[k] + origin_m) / s;  // reference frame, scan units
      const Eigen::Vector3d model = (moved[k] + origin_m) / s;
      vs_report += (model - T_report * v).squaredNorm();
      vs_truth += (model - truth[i] * v).squaredNorm();
      report_truth += (T_report * v - truth[i] * v).squaredNorm();
    }
    const double n = static_cast<double>(zero.size());
    check.model_vs_report.push_back(std::sqrt(vs_report / n) / sigma);
    check.model_vs_truth.push_back(std::sqrt(vs_truth / n) / sigma);
    check.report_vs_truth.push_back(std::sqrt(report_truth / n) / sigma);
  }
  // Stepped under gravity from the reference pose: the state stays finite.
  mj_resetData(m, d);
  for (int i = 0; i < 500; ++i) mj_step(m, d);
  EXPECT_TRUE(std::isfinite(d->qpos[0]));
  EXPECT_FALSE(d->warning[mjWARN_BADQACC].number > 0);
  mj_deleteData(d);
  mj_deleteModel(m);
  return check;
}

// Every scan: the model within 3 sensor-noise sigmas of the report's pose. Its distance from the
// truth is printed, not checked: it is the estimated joint's error, not the model's.
void expect_model_poses(const PoseCheck& check, const json& report) {
  ASSERT_EQ(check.model_vs_report.size(), report["scans"].size());
  for (std::size_t i = 0; i < check.model_vs_report.size(); ++i) {
    const std::string file = report["scans"][i]["file"];
    std::cout << file << ": model vs report " << check.model_vs_report[i] << ", vs truth " << check.model_vs_truth[i]
              << ", report vs truth " << check.report_vs_truth[i] << " noise sigmas (RMS)\n";
    EXPECT_LT(check.model_vs_report[i], 3.0) << file;
  }
}

// The models of a process output checked against its report: the URDF by urdfdom and
// check_urdf, the MJCF loaded, posed per scan and stepped in MuJoCo (`truth_file`: the
// simulator's ground_truth.json of the scans, for the noise sigma and the printed truth).
void expect_models_match_report(const fs::path& out, const fs::path& truth_file, const Eigen::Vector3d& origin_m) {
  expect_urdf_matches_report(out);
  expect_model_poses(mjcf_pose_check(out, truth_file, origin_m), read_json(out / "report.json"));
}

class RobotModels : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(RobotModels, UrdfParsesAndMjcfPutsTheMovingPartWhereTheReportDoes) {
  const auto [name, units] = GetParam();
  const ProcessedSet set = process_testdata(name, units);
  ASSERT_EQ(set.exit_code, 0) << set.err;
  const fs::path truth = fs::path(jointscan::test::testdata(name)) / "ground_truth.json";
  expect_models_match_report(set.out, truth, Eigen::Vector3d::Zero());
  const json report = read_json(set.out / "report.json");

  // export rewrites them, here in the base-centroid frame with a denser material: the base's
  // centre of mass is the origin and the masses scale with the density.
  const auto before = urdf::parseURDFFile((set.out / "model.urdf").string());
  const auto r = run_jointscan("export \"" + set.out.string() + "\" --frame base-centroid --density 2000");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto after = urdf::parseURDFFile((set.out / "model.urdf").string());
  ASSERT_TRUE(before && after);
  const auto& com_before = before->getLink("base")->inertial->origin.position;
  const auto& com_after = after->getLink("base")->inertial->origin.position;
  EXPECT_LT(std::sqrt(com_after.x * com_after.x + com_after.y * com_after.y + com_after.z * com_after.z), 1e-9);
  EXPECT_NEAR(after->getLink("moving")->inertial->mass, 2 * before->getLink("moving")->inertial->mass,
              1e-6 * before->getLink("moving")->inertial->mass);
  expect_model_poses(mjcf_pose_check(set.out, truth, Eigen::Vector3d(com_before.x, com_before.y, com_before.z)),
                     report);

  // A model file in a folder that does not exist: exit 2 before anything is written.
  const auto stl_time = fs::last_write_time(set.out / "part_base.stl");
  const auto bad = run_jointscan("export \"" + set.out.string() + "\" --urdf \"" +
                                 (set.dir->path() / "missing" / "m.urdf").string() + "\"");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("does not exist"), std::string::npos) << bad.err;
  EXPECT_EQ(fs::last_write_time(set.out / "part_base.stl"), stl_time);
}

INSTANTIATE_TEST_SUITE_P(Testdata, RobotModels,
                         ::testing::Values(std::make_pair("pliers", "mm"), std::make_pair("cabinet", "m")),
                         [](const auto& info) { return std::string(info.param.first); });

// A simulated Sektion drawer: the top drawer of the shared data's URDF kitchen cabinet
// (simulation/README.md, "Sets for an evaluation"), 8 laser scans pulled out 0.1 to 0.3 m with
// the cabinet fixed. process finds the simulator's joint type (prismatic), and the models of its
// result hold the checks above for every scan. At 288 x 216 the base mesh has some 170 k faces;
// MuJoCo 2.2 refuses an STL of more than 200 k (docs/robot-models.md), as at 320 x 240.
TEST(RobotModelsSektionDrawer, UrdfParsesAndMjcfPutsTheDrawerWhereTheReportDoes) {
  const std::string urdf = jointscan::test::shared_data("cad/sektion/sektion_cabinet_model/urdf/sektion_cabinet_2.urdf");
  if (urdf.empty()) GTEST_SKIP() << "../shared/data/cad/sektion is absent";
  TempDir dir("models_drawer");
  const fs::path scans = dir.path() / "scans", out = dir.path() / "out";
  const auto simulated = run_jointscan("simulate --object \"" + urdf +
                                       "\" --joint drawer_top_joint --angles 0.1,0.13,0.16,0.19,0.22,0.25,0.28,0.3 "
                                       "--width 288 --height 216 --seed 1 -o \"" + scans.string() + "\"");
  ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
  const auto processed = process_scans(scans.string(), out, "m");
  ASSERT_EQ(processed.exit_code, 0) << processed.err;
  const json truth = read_json(scans / "ground_truth.json");
  EXPECT_EQ(read_json(out / "report.json")["joint"]["type"], truth["joint_type"]);
  expect_models_match_report(out, scans / "ground_truth.json", Eigen::Vector3d::Zero());
}

// A folder that is not a process output, and a report from another version or with a key
// missing: exit 2 naming the problem, nothing written.
TEST(ExportBadInput, NotAProcessOutputOrAnotherVersion) {
  TempDir dir("export_bad");
  auto r = run_jointscan("export \"" + dir.path().string() + "\"");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a jointscan process output"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_empty(dir.path()));

  r = run_jointscan("export \"" + dir.file("missing") + "\"");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a folder"), std::string::npos) << r.err;

  std::ofstream(dir.file("report.json")) << R"({"jointscan_version": "0.0.0-other", "units": "m"})";
  r = run_jointscan("export \"" + dir.path().string() + "\"");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("written by jointscan 0.0.0-other"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("model.urdf")));

  const std::string version = run_jointscan("--version").out.substr(std::string("jointscan ").size());
  std::ofstream(dir.file("report.json"))
      << R"({"jointscan_version": ")" << version.substr(0, version.find('\n')) << R"(", "units": "m", "input": {}})";
  r = run_jointscan("export \"" + dir.path().string() + "\"");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("input.folder is missing"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("model.urdf")) || fs::exists(dir.file("part_base.stl")));

  r = run_jointscan("export \"" + dir.path().string() + "\" --frame sideways");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--frame"), std::string::npos) << r.err;
}

}  // namespace
