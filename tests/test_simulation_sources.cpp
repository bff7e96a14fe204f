// Objects and scan sets from other sources: URDF robot descriptions (a small one written
// here, and the Sektion cabinet of ../shared/data), and semi-real sets made from registered
// real scans (small synthetic scans here, and the Stanford bunny of ../shared/data): the moved
// part's points are exactly the originals moved rigidly, the rest unchanged.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>
#include <fstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/simulation/real_scan_session.hpp"
#include "jointscan/simulation/urdf_object.hpp"
#include "test_helpers.hpp"

namespace jointscan::sim {
namespace {

using Eigen::Vector3d;

// A base box with a lid hinged about an axis given by a rotated joint origin, a drawer on a
// prismatic joint whose mesh is a package:// OBJ, a mimic of the lid's hinge on the lid and a
// knob on the body that mimics the drawer's slide (twice its value, upwards).
void write_test_package(const test::TempDir& dir) {
  std::filesystem::create_directories(dir.path() / "pkg/meshes");
  std::filesystem::create_directories(dir.path() / "pkg/urdf");
  std::ofstream(dir.file("pkg/package.xml")) << "<package><!-- <name>wrong</name> --><name>testbox</name></package>";
  std::ofstream(dir.file("pkg/meshes/drawer.obj")) << "v 0 0 0\nv 0.2 0 0\nv 0.2 0.2 0\nv 0 0.2 0\nf 1 2 3 4\n";
  std::ofstream(dir.file("pkg/urdf/box.urdf")) << R"(<?xml version="1.0"?>
<robot name="box">
  <link name="body"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <link name="lid"><visual><origin xyz="0.5 0 0"/><geometry><box size="1 1 0.05"/></geometry></visual></link>
  <link name="drawer"><collision><geometry>
    <mesh filename="package://testbox/meshes/drawer.obj" scale="2 1 1"/>
  </geometry></collision></link>
  <link name="flap"><visual><geometry><sphere radius="0.05"/></geometry></visual></link>
  <joint name="hinge" type="revolute">
    <parent link="body"/><child link="lid"/>
    <origin xyz="-0.5 0 0.5" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="body"/><child link="drawer"/>
    <origin xyz="0.5 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="flap_joint" type="revolute">
    <parent link="lid"/><child link="flap"/>
    <origin xyz="1 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="hinge" multiplier="2" offset="0"/>
  </joint>
  <link name="knob"><visual><geometry><sphere radius="0.05"/></geometry></visual></link>
  <joint name="knob_joint" type="prismatic">
    <parent link="body"/><child link="knob"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/>
    <mimic joint="slide" multiplier="2" offset="0"/>
  </joint>
</robot>
)";
}

TEST(UrdfObject, JointFramesMovingSubtreeAndPackagePaths) {
  test::TempDir dir("urdf");
  write_test_package(dir);
  const std::string urdf = dir.file("pkg/urdf/box.urdf");
  UrdfSelection hinge;
  hinge.moving_joint = "hinge";
  hinge.joint_values = {{"slide", 0.25}};
  const ArticulatedObject lid = load_urdf_object(urdf, hinge);
  // rpy (pi/2, 0, 0) turns the joint's z axis to -y.
  EXPECT_NEAR((lid.joint.axis - Vector3d(0, -1, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((lid.joint.point - Vector3d(-0.5, 0, 0.5)).norm(), 0.0, 1e-12);
  EXPECT_EQ(lid.joint.type, JointType::revolute);
  EXPECT_DOUBLE_EQ(lid.joint.min_value, -1.0);
  EXPECT_DOUBLE_EQ(lid.joint.max_value, 2.0);
  EXPECT_EQ(lid.units, "m");
  // The moving part is the lid and its mimic child (held at 0): the lid box, turned by the
  // origin's roll, spans x in [-0.5, 0.5] and the flap sphere sits at x = 0.5.
  const auto [lid_lo, lid_hi] = bounding_box(lid.moving);
  EXPECT_NEAR(lid_lo.x(), -0.5, 1e-9);
  EXPECT_NEAR(lid_hi.x(), 0.55, 1e-3);  // the flap's sphere (radius 0.05) at the lid's end
  // The drawer (base part here) is at slide = 0.25, its OBJ scaled by 2 in x: x from 0.75 to 1.15.
  const auto [base_lo, base_hi] = bounding_box(lid.base);
  EXPECT_NEAR(base_hi.x(), 0.5 + 0.25 + 0.4, 1e-6);  // (OpenMesh reads floats)
  EXPECT_NEAR(base_lo.x(), -0.5, 1e-9);
  EXPECT_NEAR(base_hi.z(), 0.5 + 2 * 0.25 + 0.05, 1e-9);  // the knob follows the slide

  UrdfSelection slide;
  slide.moving_joint = "slide";
  const ArticulatedObject drawer = load_urdf_object(urdf, slide);
  EXPECT_EQ(drawer.joint.type, JointType::prismatic);
  EXPECT_NEAR((drawer.joint.axis - Vector3d::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(drawer.joint.max_value, 0.4);
  EXPECT_EQ(drawer.moving.triangles.size(), 2u);  // the one OBJ quad, fanned
  // A mimic of the moving joint stays at its offset: the knob's top pole at z = 0.55.
  auto has_vertex_at = [](const TriangleMesh& m, const Vector3d& p) {
    return std::any_of(m.vertices.begin(), m.vertices.end(), [&](const Vector3d& v) { return (v - p).norm() < 1e-9; });
  };
  EXPECT_TRUE(has_vertex_at(drawer.base, Vector3d(0, 0, 0.55)));
  EXPECT_TRUE(has_vertex_at(lid.base, Vector3d(0, 0, 1.05)));

  // Bad selections name the file and the problem.
  UrdfSelection none;  // two movable joints: the user must choose
  try {
    load_urdf_object(urdf, none);
    FAIL() << "no joint chosen";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("box.urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("hinge, slide"), std::string::npos) << e.what();
  }
  UrdfSelection unknown;
  unknown.moving_joint = "elbow";
  EXPECT_THROW(load_urdf_object(urdf, unknown), InputError);
  UrdfSelection outside = slide;
  outside.moving_joint = "hinge";
  outside.joint_values = {{"slide", 0.9}};
  EXPECT_THROW(load_urdf_object(urdf, outside), InputError);
}

// The reader's message for a hostile URDF text: an InputError naming the file and `problem`.
void expect_urdf_error(const std::string& urdf, const std::string& problem, const std::string& joint = "") {
  test::TempDir dir("urdf_bad");
  const std::string file = dir.file("bad.urdf");
  std::ofstream(file) << urdf;
  UrdfSelection selection;
  selection.moving_joint = joint;
  try {
    load_urdf_object(file, selection);
    FAIL() << "accepted a URDF with " << problem;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file + ": "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(problem), std::string::npos) << e.what();
  }
}

std::string box_link(const std::string& name) {
  return "<link name=\"" + name + "\"><visual><geometry><box size=\"1 1 1\"/></geometry></visual></link>";
}

// Found by fuzzing (docs/robustness.md): TinyXML parses nested elements recursively, and a
// 1.4 MB file of 200000 nested elements overflowed the stack (SIGSEGV in Release).
TEST(UrdfObject, DeeplyNestedElementsAreRejectedBeforeParsing) {
  std::string deep = "<robot name=\"r\">";
  for (int i = 0; i < 200000; ++i) deep += "<a>";
  for (int i = 0; i < 200000; ++i) deep += "</a>";
  expect_urdf_error(deep + "</robot>", "elements nested deeper than 256 levels");
  // Comments, quoted '>' and self-closing elements are no nesting: a valid file still loads.
  std::string flat = "<robot name=\"flat\"><!-- <a><a><a> -->" + box_link("a") + box_link("b") +
                     "<joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>"
                     "<origin xyz=\"0 0 2\"/><axis xyz=\"0 0 1\"/></joint></robot>";
  for (int i = 0; i < 300; ++i) flat.insert(flat.size() - 8, "<!-- <x> --><y v=\"<z>\"/>");
  test::TempDir dir("urdf_flat");
  std::ofstream(dir.file("flat.urdf")) << flat;
  EXPECT_EQ(load_urdf_object(dir.file("flat.urdf"), {}).name, "flat:j");
}

// A link that is the child of two joints was walked once per path to it: 24 such diamonds in
// a row (a 6 kB file) made 2^24 copies of the links below (it ran for ever); a loop of joints
// left the moving part empty, with a message about triangles, and leaked urdfdom's links
// (found by fuzzing with LeakSanitizer).
TEST(UrdfObject, JointsThatAreNotATreeAreRejected) {
  std::string diamond = "<robot name=\"d\">" + box_link("l0") + box_link("m") +
                        "<joint name=\"hinge\" type=\"continuous\"><parent link=\"l0\"/><child link=\"m\"/>"
                        "<axis xyz=\"0 0 1\"/></joint>";
  for (int i = 0; i < 24; ++i) {
    const std::string from = "l" + std::to_string(i), to = "l" + std::to_string(i + 1);
    diamond += box_link(to);
    for (const char* j : {"a", "b"})
      diamond += "<joint name=\"" + std::string(j) + std::to_string(i) + "\" type=\"fixed\"><parent link=\"" +
                 from + "\"/><child link=\"" + to + "\"/></joint>";
  }
  expect_urdf_error(diamond + "</robot>", "link 'l1' is the child of two joints, 'a0' and 'b0'");

  const std::string loop = "<robot name=\"loop\">" + box_link("r") + box_link("a") + box_link("b") +
                           "<joint name=\"ab\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>"
                           "<axis xyz=\"0 0 1\"/></joint><joint name=\"ba\" type=\"fixed\"><parent "
                           "link=\"b\"/><child link=\"a\"/></joint></robot>";
  expect_urdf_error(loop, "joint 'ba' closes a loop: link 'a' is below itself");
}

// Broke fuzz_urdf's checks (a hand-made input): an axis of 1e200 had an infinite norm and was
// normalised to zero (the scans were written with a wrong ground truth); a prismatic range of
// +-1e300 ended in a message about --min-range, an option the user never gave.
TEST(UrdfObject, NumbersTooLargeToComputeWithAreRefused) {
  auto joint = [](const std::string& axis, const std::string& limit) {
    return "<robot name=\"r\">" + box_link("a") + box_link("b") +
           "<joint name=\"j\" type=\"prismatic\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"" + axis +
           "\"/><limit " + limit + " effort=\"1\" velocity=\"1\"/></joint></robot>";
  };
  expect_urdf_error(joint("1e200 0 1e200", "lower=\"0\" upper=\"1\""),
                    "joint 'j': axis value 1e+200 is too large (magnitudes must stay below 1e+150)");
  expect_urdf_error(joint("1 0 0", "lower=\"-1e300\" upper=\"1e300\""), "joint 'j': limit value -1e+300 is too large");
  expect_urdf_error(joint("0 0 0", "lower=\"0\" upper=\"1\""), "joint 'j' has a zero axis");
  // Large and still computable: the axis is normalised, the limits kept.
  test::TempDir dir("urdf_large");
  std::ofstream(dir.file("large.urdf")) << joint("1e100 0 0", "lower=\"0\" upper=\"1e100\"");
  const ArticulatedObject o = load_urdf_object(dir.file("large.urdf"), {});
  EXPECT_NEAR((o.joint.axis - Vector3d::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_EQ(o.joint.max_value, 1e100);
}

// A package.xml with a 300 kB comment overflowed the stack of std::regex, which looked for its
// <name> (SIGSEGV in Release); the name is found by plain searches now, comments skipped.
TEST(UrdfObject, PackageXmlWithALongCommentIsRead) {
  test::TempDir dir("urdf_pkg");
  std::filesystem::create_directories(dir.path() / "pkg/meshes");
  std::ofstream(dir.file("pkg/package.xml"))
      << "<package><!-- <name>wrong</name>" << std::string(300000, 'x') << " --><name>\n  longdoc </name></package>";
  std::ofstream(dir.file("pkg/meshes/plate.obj")) << "v 0 0 0\nv 0.2 0 0\nv 0.2 0.2 0\nf 1 2 3\n";
  std::ofstream(dir.file("pkg/r.urdf"))
      << "<robot name=\"r\">" + box_link("a") +
             "<link name=\"b\"><visual><geometry><mesh filename=\"package://longdoc/meshes/plate.obj\"/></geometry>"
             "</visual></link><joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>"
             "<axis xyz=\"0 0 1\"/></joint></robot>";
  const ArticulatedObject o = load_urdf_object(dir.file("pkg/r.urdf"), {});
  EXPECT_EQ(o.moving.triangles.size(), 1u);  // the OBJ's one triangle
}

TEST(UrdfObject, SektionCabinetDoorAndDrawerLoadWithTheirJoints) {
  const std::string urdf = test::shared_data("cad/sektion/sektion_cabinet_model/urdf/sektion_cabinet_2.urdf");
  if (urdf.empty()) GTEST_SKIP() << "../shared/data/cad/sektion is absent";
  UrdfSelection door;
  door.moving_joint = "door_right_joint";
  const ArticulatedObject o = load_urdf_object(urdf, door);
  EXPECT_NEAR((o.joint.axis - Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((o.joint.point - Vector3d(0.3162, 0.3757, -0.12973)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(o.joint.max_value, 1.57, 1e-12);
  // The door hangs from its hinge towards -y across the front (x near the hinge's 0.3162).
  const auto [lo, hi] = bounding_box(o.moving);
  EXPECT_GT(hi.x(), 0.3162 - 0.05);
  EXPECT_LT(lo.x(), 0.3162 + 0.05);
  EXPECT_LT(lo.y(), 0.1);
  EXPECT_LE(hi.y(), 0.3757 + 0.02);
  const auto [base_lo, base_hi] = bounding_box(o.base);
  EXPECT_GT(base_hi.z() - base_lo.z(), 0.5);  // the cabinet body is in the base

  UrdfSelection drawer;
  drawer.moving_joint = "drawer_top_joint";
  drawer.joint_values = {{"door_right_joint", 30.0}};
  const ArticulatedObject d = load_urdf_object(urdf, drawer);
  EXPECT_EQ(d.joint.type, JointType::prismatic);
  EXPECT_NEAR((d.joint.axis - Vector3d::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(d.joint.max_value, 0.4, 1e-12);
  EXPECT_GT(d.moving.triangles.size(), 100u);
}

// Two small organized scans of points in a 10 x 10 grid, registered by a .conf.
struct TinyScans {
  std::string dir, conf;
  std::vector<PointCloud> clouds;
  std::vector<RigidPose> T_common_from_scan;
};
TinyScans write_tiny_scans(const test::TempDir& dir) {
  TinyScans t;
  t.dir = dir.path().string();
  t.conf = dir.file("scans.conf");
  std::ofstream conf(t.conf);
  conf.precision(17);
  conf << "camera 0 0 0 0 0 0 1\n";
  const Eigen::Quaterniond q[2] = {Eigen::Quaterniond::Identity(),
                                  Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vector3d(0.2, 1, 0.1).normalized()))};
  // The second view turned about the grid's centre, so both cover the same region.
  const Vector3d centre(0, 0, 0.5);
  const Vector3d t_common[2] = {Vector3d::Zero(), centre - q[1].toRotationMatrix().transpose() * centre};
  for (int s = 0; s < 2; ++s) {
    PointCloud c;
    c.grid_rows = c.grid_cols = 10;
    for (int r = 0; r < 10; ++r)
      for (int col = 0; col < 10; ++col) {
        c.grid.push_back(static_cast<int>(c.points.size()));
        c.points.emplace_back(0.01 * col - 0.05, 0.01 * r - 0.05, 0.5 + 0.001 * ((r * 7 + col * 3 + s) % 5));
      }
    const std::string name = "s" + std::to_string(s) + ".ply";
    write_ply(dir.file(name), c, PlyEncoding::ascii);
    t.clouds.push_back(c);
    conf << "bmesh " << name << " " << t_common[s].x() << " " << t_common[s].y() << " " << t_common[s].z() << " "
         << q[s].x() << " " << q[s].y() << " " << q[s].z() << " " << q[s].w() << "\n";
    // p_common = R(q)^T p + t
    t.T_common_from_scan.push_back({q[s].toRotationMatrix().transpose(), t_common[s]});
  }
  return t;
}

// The moved part equals the rigidly moved originals (exactly, up to rounding), the rest is
// untouched, and the ground truth's poses say the same.
void check_moved_part(const RealScanPlan& plan, const ScanSession& session) {
  ASSERT_EQ(session.scans.size(), plan.scans.size());
  for (std::size_t i = 0; i < plan.scans.size(); ++i) {
    const PointCloud original = read_ply(plan.scans[i].file);
    const SimulatedScan& scan = session.scans[i];
    ASSERT_EQ(scan.cloud.size(), original.size());
    EXPECT_EQ(scan.cloud.grid, original.grid);
    const RigidPose& T_cs = plan.scans[i].T_common_from_scan;
    const RigidPose motion = moving_in_base(plan.joint, plan.joint_values[i]);
    std::size_t moved = 0;
    double worst = 0.0, scale = 0.0;
    for (std::size_t k = 0; k < original.size(); ++k) {
      const Vector3d p = original.points[k], p_common = T_cs.R * p + T_cs.t;
      scale = std::max(scale, p.norm());
      if (!plan.cut.contains(p_common)) {
        EXPECT_EQ(scan.cloud.labels[k], kLabelBase);
        EXPECT_EQ(scan.cloud.points[k], p);  // bit for bit
        continue;
      }
      ++moved;
      EXPECT_EQ(scan.cloud.labels[k], kLabelMoving);
      // Independently: into the common frame, moved, back: R_cs^T (M p_common - t_cs).
      const Vector3d expected = T_cs.R.transpose() * (motion.R * p_common + motion.t - T_cs.t);
      worst = std::max(worst, (scan.cloud.points[k] - expected).norm());
      // The ground-truth poses carry the part's model point (= p_common) to the scan point.
      const Vector3d from_pose = scan.pose_moving.R * p_common + scan.pose_moving.t;
      EXPECT_LT((from_pose - scan.cloud.points[k]).norm(), 1e-12 * (1 + scale));
    }
    EXPECT_LT(worst, 1e-12 * (1 + scale)) << "scan " << i;
    EXPECT_GT(moved, 0u);
    EXPECT_LT(moved, original.size());
    ::testing::Test::RecordProperty("moved_points_scan" + std::to_string(i), static_cast<int>(moved));
  }
}

TEST(RealScanSession, CutPartTurnsAboutItsHingeExactly) {
  test::TempDir dir("real_scans");
  const TinyScans tiny = write_tiny_scans(dir);
  RealScanPlan plan;
  plan.scans = read_stanford_conf(tiny.conf, tiny.dir);
  ASSERT_EQ(plan.scans.size(), 2u);
  for (int s = 0; s < 2; ++s)
    EXPECT_LT((plan.scans[s].T_common_from_scan.R - tiny.T_common_from_scan[s].R).norm(), 1e-9);
  plan.cut = parse_part_cut("plane:0.01,0,0,1,0.2,0");
  plan.joint.type = JointType::revolute;
  plan.joint.axis = Vector3d(0, 1, 0);
  plan.joint.point = Vector3d(0.01, 0, 0.5);
  plan.joint_values = {0.1, 0.5};
  const ScanSession session = session_from_real_scans(plan);
  check_moved_part(plan, session);
  // The axis in the reference frame (scan 0's), as the simulator writes it.
  const RigidPose T_ref_from_common = session.scans[0].pose_base;
  EXPECT_NEAR(session.axis_dir_ref.dot(T_ref_from_common.R * plan.joint.axis), 1.0, 1e-12);

  plan.cut = parse_part_cut("box:-1,-1,-1,0,0,1");
  plan.joint.type = JointType::prismatic;
  plan.joint_values = {0.0, 0.02};
  check_moved_part(plan, session_from_real_scans(plan));

  plan.cut = parse_part_cut("plane:5,0,0,1,0,0");  // beyond every point
  EXPECT_THROW(session_from_real_scans(plan), InputError);
  EXPECT_THROW(parse_part_cut("sphere:1,2,3"), UsageError);
  EXPECT_THROW(parse_part_cut("box:0,0,0,1,-1,1"), UsageError);
}

TEST(RealScanSession, StanfordBunnyEarsTurnAboutTheirHinge) {
  const std::string dir = test::shared_data("stanford-bunny");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/stanford-bunny is absent";
  RealScanPlan plan;
  const std::vector<RegisteredScan> all = read_stanford_conf(dir + "/bun.conf", dir);
  ASSERT_EQ(all.size(), 10u);
  plan.scans = {all[0], all[1]};  // bun000, bun045
  plan.cut = parse_part_cut("plane:0,0.15,0,0,1,0");
  plan.joint.type = JointType::revolute;
  plan.joint.axis = Vector3d::UnitZ();
  plan.joint.point = Vector3d(-0.045, 0.15, -0.02);
  plan.joint_values = {0.0, 20.0 * M_PI / 180.0};
  check_moved_part(plan, session_from_real_scans(plan));
}

}  // namespace
}  // namespace jointscan::sim
