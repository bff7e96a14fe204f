// `jointscan simulate` end to end: the files a user gets, and exit 2 with a clear message for
// each kind of bad input (nothing written then).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "jointscan/io/ply.hpp"
#include "test_helpers.hpp"

namespace jointscan {
namespace {

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// A description with box parts; `joint` is spliced in.
std::string box_object(const std::string& joint, const std::string& base_mesh = R"({"box": {"min": [0,0,0], "max": [1,1,0.2]}})") {
  return R"({"name": "boxes", "units": "m", "base": {"meshes": [)" + base_mesh +
         R"(]}, "moving": {"meshes": [{"box": {"min": [0,0,0.2], "max": [1,0.1,1]}}]}, "joint": )" + joint + "}";
}

TEST(CliSimulate, HelpExplainsEveryOption) {
  const auto r = test::run_jointscan("simulate --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* option : {"--object", "--scans", "--angles", "--noise", "--seed", "-o", "--width", "--table",
                             "--reposition", "--dropout", "--outliers", "--mixed-pixels", "--ascii", "--unorganized",
                             "--sensor", "--floor", "--walls", "--handheld", "--joint", "--joint-values",
                             "--from-scans", "--poses", "--cut", "--hinge", "--slide"})
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
}

TEST(CliSimulate, WritesScansPosesAndGroundTruth) {
  test::TempDir dir("cli_sim");
  const std::string out = dir.file("out");
  const auto r = test::run_jointscan("simulate --object builtin:pliers --scans 3 --width 200 --height 150 --seed 3 -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out + "/ground_truth.json");
  const nlohmann::json gt = nlohmann::json::parse(in);
  EXPECT_EQ(gt["reference_file"], "scan_00.ply");
  ASSERT_EQ(gt["scans"].size(), 3u);
  EXPECT_DOUBLE_EQ(gt["scans"][2]["joint_angle_deg"].get<double>(), 30.0);  // default: the whole range
  for (const auto& s : gt["scans"]) {
    const PointCloud cloud = read_ply(out + "/" + s["file"].get<std::string>());
    EXPECT_EQ(cloud.size(), s["points"].get<std::size_t>());
    EXPECT_EQ(cloud.labels.size(), cloud.size());
    EXPECT_EQ(cloud.grid_rows, 150);
    EXPECT_EQ(cloud.grid_cols, 200);
    EXPECT_GT(s["points_moving"].get<int>(), 100);
    EXPECT_GT(s["points_base"].get<int>(), 100);
  }
  // poses.txt: one pose line per scan.
  std::ifstream poses(out + "/poses.txt");
  int lines = 0;
  for (std::string line; std::getline(poses, line);) lines += !line.empty() && line[0] != '#';
  EXPECT_EQ(lines, 3);
}

TEST(CliSimulate, AsciiUnorganizedScansWithATable) {
  test::TempDir dir("cli_sim_ascii");
  const auto r = test::run_jointscan("simulate --object builtin:laptop --angles 60,100 --width 80 --height 60 "
                                     "--table --ascii --unorganized -o " + dir.file("o"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(dir.file("o/scan_01.ply"));
  std::string first, second;
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(second, "format ascii 1.0");
  const PointCloud cloud = read_ply(dir.file("o/scan_01.ply"));
  EXPECT_FALSE(cloud.has_grid());
  EXPECT_GT(std::count(cloud.labels.begin(), cloud.labels.end(), 3), 100);  // table points
}

struct BadInput {
  std::string name, args, message;
};

TEST(CliSimulate, BadInputExitsTwoWithAClearMessage) {
  test::TempDir dir("cli_sim_bad");
  write_text(dir.file("missing_mesh.json"), box_object(R"({"type": "revolute", "axis": [1,0,0], "range_deg": [0, 90]})",
                                                       R"({"file": "no_such_mesh.stl"})"));
  write_text(dir.file("malformed.json"), R"({"name": "x", "base": {"meshes": [)");
  write_text(dir.file("zero_axis.json"), box_object(R"({"type": "revolute", "axis": [0,0,0], "range_deg": [0, 90]})"));
  std::string furlongs = box_object(R"({"type": "revolute", "axis": [1,0,0], "range_deg": [0, 90]})");
  furlongs.replace(furlongs.find(R"("m")"), 3, R"("furlong")");
  write_text(dir.file("furlongs.json"), furlongs);
  write_text(dir.file("good.json"), box_object(R"({"type": "revolute", "axis": [1,0,0], "point": [0,0,0.2], "range_deg": [0, 90]})"));
  // Hostile descriptions (docs/robustness.md): a message naming the file and its field, never
  // "internal error", a crash (the 60000-deep transform), or a message about an option.
  const std::string revolute = R"({"type": "revolute", "axis": [1,0,0], "range_deg": [0, 90]})";
  write_text(dir.file("overflow.json"), box_object(R"({"type": "revolute", "axis": [1e400,0,0], "range_deg": [0, 90]})"));
  write_text(dir.file("huge_box.json"), box_object(revolute, R"({"box": {"min": [0,0,0], "max": [1e308,1,1]}})"));
  write_text(dir.file("huge_range.json"), box_object(R"({"type": "prismatic", "axis": [1,0,0], "range": [0, 1e300]})"));
  write_text(dir.file("deep.json"), box_object(revolute, R"({"box": {"min": [0,0,0], "max": [1,1,1]}, "transform": )" +
                                                           std::string(60000, '[') + std::string(60000, ']') + "}"));
  std::filesystem::create_directory(dir.file("folder.json"));
  const std::vector<BadInput> cases = {
      {"missing mesh", "--object " + dir.file("missing_mesh.json"), "no_such_mesh.stl: mesh file not found"},
      {"unknown builtin", "--object builtin:teapot", "unknown builtin object 'teapot'"},
      {"malformed JSON", "--object " + dir.file("malformed.json"), "malformed.json: malformed JSON"},
      {"zero-length axis", "--object " + dir.file("zero_axis.json"), "zero_axis.json: the joint axis has zero length"},
      {"angle outside range", "--object builtin:pliers --angles 0,45", "45 deg is outside the range [0, 30] deg"},
      {"angle outside range (file)", "--object " + dir.file("good.json") + " --angles -10,20", "outside the range [0, 90]"},
      {"missing description", "--object " + dir.file("nope.json"), "nope.json: cannot open"},
      {"bad number", "--object builtin:pliers --noise abc", "--noise"},
      {"unknown sensor", "--sensor sonar", "unknown sensor 'sonar'"},
      {"laser noise on another sensor", "--sensor tof --noise 0.1", "--noise and --noise-growth set the laser model"},
      {"table and floor", "--table --floor", "choose one"},
      {"units unknown to a metric sensor", "--object " + dir.file("furlongs.json") + " --sensor structured-light",
       "units 'furlong'"},
      {"joint without URDF", "--joint door", "FILE.urdf only"},
      {"from-scans without poses", "--from-scans " + dir.path().string() + " --cut plane:0,0,0,1,0,0 --hinge 0,0,0,0,0,1",
       "--poses"},
      {"from-scans bad cut", "--from-scans " + dir.path().string() + " --poses x.conf --cut ball:1 --hinge 0,0,0,0,0,1",
       "--cut must be"},
      {"number beyond double", "--object " + dir.file("overflow.json"), "overflow.json: malformed JSON"},
      {"box of 1e308", "--object " + dir.file("huge_box.json"), "huge_box.json: 'max' value 1e+308 is too large"},
      {"prismatic range 1e300", "--object " + dir.file("huge_range.json"), "huge_range.json: 'range' value 1e+300 is too large"},
      {"nested 60000 deep", "--object " + dir.file("deep.json"), "deep.json: nested deeper than 64 levels"},
      {"a directory", "--object " + dir.file("folder.json"), "folder.json: is a directory"},
      {"a device", "--object /dev/zero", "/dev/zero: is not a regular file"},
  };
  for (const auto& c : cases) {
    const std::string out = dir.file("out_" + std::to_string(&c - cases.data()));
    const auto r = test::run_jointscan("simulate " + c.args + " -o " + out);
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out + "/ground_truth.json")) << c.name;
  }
  const auto no_out = test::run_jointscan("simulate --object builtin:pliers");
  EXPECT_EQ(no_out.exit_code, 2);
  EXPECT_NE(no_out.err.find("missing -o"), std::string::npos) << no_out.err;
  // The good description works (so the failures above are the bad parts, not the format).
  EXPECT_EQ(test::run_jointscan("simulate --object " + dir.file("good.json") + " --scans 2 --width 40 --height 30 -o " +
                                dir.file("good_out")).exit_code, 0);
}

// Each sensor on a hand-held scan of the pliers (mm) with floor and walls: the files, the
// background label and the sensor's model in the ground truth.
TEST(CliSimulate, SensorsAndScenes) {
  test::TempDir dir("cli_sim_sensors");
  for (const std::string sensor : {"structured-light", "tof"}) {
    const std::string out = dir.file(sensor);
    const auto r = test::run_jointscan("simulate --object builtin:pliers --sensor " + sensor +
                                       " --floor --walls --handheld --scans 3 --width 160 --height 120 -o " + out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(out + "/ground_truth.json");
    const nlohmann::json gt = nlohmann::json::parse(in);
    EXPECT_EQ(gt["sensor"]["model"], sensor);
    EXPECT_EQ(gt["background_motion"], "static with the base");
    for (const auto& s : gt["scans"]) {
      EXPECT_GT(s["points_table"].get<int>(), 1000) << sensor;  // floor and walls, label 3
      EXPECT_GT(s["points_moving"].get<int>(), 100) << sensor;
      EXPECT_TRUE(s.contains("pose_world_from_sensor"));
    }
  }
}

// The Sektion cabinet's top drawer from its URDF, and the bunny's ears from its real scans.
TEST(CliSimulate, UrdfObjectsAndSetsFromRealScans) {
  const std::string sektion = test::shared_data("cad/sektion/sektion_cabinet_model/urdf/sektion_cabinet_2.urdf");
  const std::string bunny = test::shared_data("stanford-bunny");
  if (sektion.empty() || bunny.empty()) GTEST_SKIP() << "../shared/data/cad/sektion or stanford-bunny is absent";
  test::TempDir dir("cli_sim_sources");
  auto ground_truth = [&](const std::string& out) {
    std::ifstream in(out + "/ground_truth.json");
    return nlohmann::json::parse(in);
  };
  auto r = test::run_jointscan("simulate --object " + sektion + " --joint drawer_top_joint --joint-values "
                               "door_right_joint=30 --angles 0.1,0.3 --width 160 --height 120 -o " + dir.file("drawer"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json gt = ground_truth(dir.file("drawer"));
  EXPECT_EQ(gt["joint_type"], "prismatic");
  EXPECT_EQ(gt["units"], "m");
  EXPECT_NEAR(gt["scans"][1]["joint_offset"].get<double>(), 0.2, 1e-12);
  for (const auto& s : gt["scans"]) EXPECT_GT(s["points_moving"].get<int>(), 100);
  r = test::run_jointscan("simulate --object " + sektion + " -o " + dir.file("none"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("choose the moving joint with --joint"), std::string::npos) << r.err;

  r = test::run_jointscan("simulate --from-scans " + bunny + " --poses " + bunny + "/bun.conf --scan-files "
                          "bun000.ply,bun045.ply --cut plane:0,0.15,0,0,1,0 --hinge -0.045,0.15,-0.02,0,0,1 "
                          "--angles 0,20 -o " + dir.file("ears"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  gt = ground_truth(dir.file("ears"));
  ASSERT_EQ(gt["scans"].size(), 2u);
  EXPECT_EQ(gt["scans"][0]["pose_base"], gt["scans"][0]["pose_moving"]);  // at angle 0
  EXPECT_DOUBLE_EQ(gt["scans"][1]["joint_angle_deg"].get<double>(), 20.0);
  // bun000's frame is the common frame (identity in bun.conf): the axis is as given.
  EXPECT_NEAR(gt["axis_dir"][2].get<double>(), 1.0, 1e-12);
  const PointCloud moved = read_ply(dir.file("ears/scan_01.ply")), original = read_ply(bunny + "/bun045.ply");
  ASSERT_EQ(moved.size(), original.size());
  const long moving = std::count(moved.labels.begin(), moved.labels.end(), 1);
  EXPECT_EQ(moving, gt["scans"][1]["points_moving"].get<long>());
  EXPECT_GT(moving, 1000);
  r = test::run_jointscan("simulate --from-scans " + bunny + " --poses " + bunny + "/bun.conf --scan-files nope.ply "
                          "--cut plane:0,0.15,0,0,1,0 --hinge 0,0,0,0,0,1 -o " + dir.file("bad"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("'nope.ply' is not listed"), std::string::npos) << r.err;
}

// testdata/README.md's commands reproduce the committed testdata (same seeds, same scans).
TEST(CliSimulate, TestdataReadmeCommandsReproduceTheTestdata) {
  std::ifstream readme(test::testdata("README.md"));
  ASSERT_TRUE(readme) << "testdata/README.md missing";
  test::TempDir dir("cli_sim_testdata");
  int commands = 0;
  for (std::string line; std::getline(readme, line);) {
    const std::string prefix = "jointscan simulate ", out_flag = " -o testdata/";
    const auto at = line.find(out_flag);
    if (line.rfind(prefix, 0) != 0 || at == std::string::npos) continue;
    const std::string set = line.substr(at + out_flag.size());
    const std::string out = dir.file(set);
    const auto r = test::run_jointscan(line.substr(std::string("jointscan ").size(), at - 10) + " -o " + out);
    ASSERT_EQ(r.exit_code, 0) << line << "\n" << r.err;
    ++commands;
    for (const auto& entry : std::filesystem::directory_iterator(test::testdata(set))) {
      const std::string name = entry.path().filename().string();
      const std::string fresh = out + "/" + name;
      ASSERT_TRUE(std::filesystem::exists(fresh)) << set << "/" << name << " not regenerated";
      if (entry.path().extension() == ".ply") {
        const PointCloud a = read_ply(entry.path().string()), b = read_ply(fresh);
        ASSERT_EQ(a.size(), b.size()) << set << "/" << name;
        EXPECT_EQ(a.labels, b.labels) << set << "/" << name;
        EXPECT_EQ(a.grid, b.grid) << set << "/" << name;
        double worst = 0.0, extent = 0.0;
        for (std::size_t k = 0; k < a.size(); ++k) {
          worst = std::max(worst, (a.points[k] - b.points[k]).norm());
          extent = std::max(extent, a.points[k].norm());
        }
        EXPECT_LE(worst, 1e-9 * extent) << set << "/" << name;
      } else if (entry.path().extension() == ".json") {
        std::ifstream fa(entry.path()), fb(fresh);
        const auto ja = nlohmann::json::parse(fa), jb = nlohmann::json::parse(fb);
        EXPECT_EQ(ja["scans"].size(), jb["scans"].size()) << set;
        for (std::size_t i = 0; i < ja["scans"].size(); ++i) {
          EXPECT_EQ(ja["scans"][i].value("points", 0), jb["scans"][i].value("points", 0)) << set << " scan " << i;
          EXPECT_NEAR(ja["scans"][i]["pose_base"][0][3].get<double>(), jb["scans"][i]["pose_base"][0][3].get<double>(),
                      1e-9 * (1.0 + std::abs(ja["scans"][i]["pose_base"][0][3].get<double>())));
        }
      }
    }
  }
  EXPECT_EQ(commands, 3);
}

}  // namespace
}  // namespace jointscan
