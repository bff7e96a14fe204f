// Pose files (pose_io.hpp): every format of docs/file-formats.md#pose-files and every class of malformed input.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/estimation/pose_io.hpp"
#include "test_helpers.hpp"

using namespace jointscan;

namespace {

std::string write(const test::TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.file(name);
  std::ofstream(path) << text;
  return path;
}

// The InputError message for reading `path`, or "" when it reads fine.
std::string read_error(const std::string& path, PoseFormat format = PoseFormat::automatic) {
  try {
    read_pose_file(path, format);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Rotation by 90 degrees about z: q = (0, 0, sin 45, cos 45), written unnormalised x2.
const Eigen::Matrix3d kRz90 = rotation_about(Eigen::Vector3d::UnitZ(), M_PI / 2);

void expect_two_poses(const PoseFile& f) {
  ASSERT_EQ(f.poses.size(), 2u);
  EXPECT_LT((f.poses[0].R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((f.poses[0].t - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  EXPECT_LT((f.poses[1].R - kRz90).norm(), 1e-12);  // normalised quaternion
  EXPECT_LT((f.poses[1].t - Eigen::Vector3d(-4, 5.5, 6e-3)).norm(), 1e-12);
  // p_B = R p_A + t: A's x axis seen in B.
  EXPECT_LT((f.poses[1].R * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

}  // namespace

TEST(PoseIo, ReadsXyzqWithCommentsBlankLinesAndExtraColumns) {
  test::TempDir dir("pose_xyzq");
  const std::string path = write(dir, "p.txt",
                                 "# x y z qx qy qz qw\n"
                                 "1 2 3 0 0 0 1\n"
                                 "\n"
                                 "  -4 5.5 6e-3 0 0 1.41421356237309505 1.41421356237309505 77 extra\n");
  const PoseFile f = read_pose_file(path);
  EXPECT_EQ(f.format, PoseFormat::xyzq);
  expect_two_poses(f);
  EXPECT_EQ(f.lines, (std::vector<int>{2, 4}));
}

TEST(PoseIo, ReadsTum) {
  test::TempDir dir("pose_tum");
  const std::string path = write(dir, "p.tum",
                                 "# timestamp tx ty tz qx qy qz qw\n"
                                 "1305031102.175304 1 2 3 0 0 0 1\n"
                                 "1305031102.211214 -4 5.5 6e-3 0 0 0.5 0.5\n");
  const PoseFile f = read_pose_file(path);
  EXPECT_EQ(f.format, PoseFormat::tum);
  expect_two_poses(f);
  EXPECT_EQ(read_pose_file(path, PoseFormat::tum).poses.size(), 2u);
  // Read as xyzq the timestamp would be x: the explicit format wins.
  EXPECT_NEAR(read_pose_file(path, PoseFormat::xyzq).poses[0].t.x(), 1305031102.175304, 1e-6);
}

TEST(PoseIo, ReadsCsvByHeaderNamesInAnyOrder) {
  test::TempDir dir("pose_csv");
  const std::string path = write(dir, "poses.csv",
                                 "file,qw,tx,ty,tz,qx,qy,qz,note\n"
                                 "scan_00.ply,1,1,2,3,0,0,0,a\n"
                                 "scan_01.ply, 2 ,-4,5.5,6e-3,0,0,2,b\n");
  const PoseFile f = read_pose_file(path);
  EXPECT_EQ(f.format, PoseFormat::csv);
  expect_two_poses(f);
  EXPECT_EQ(f.lines, (std::vector<int>{2, 3}));
}

TEST(PoseIo, FormatNames) {
  EXPECT_EQ(parse_pose_format("auto"), PoseFormat::automatic);
  EXPECT_EQ(parse_pose_format("xyzq"), PoseFormat::xyzq);
  EXPECT_EQ(parse_pose_format("tum"), PoseFormat::tum);
  EXPECT_EQ(parse_pose_format("csv"), PoseFormat::csv);
  EXPECT_THROW(parse_pose_format("ply"), UsageError);
}

TEST(PoseIo, EachMalformedInputClassNamesFileAndLine) {
  test::TempDir dir("pose_bad");
  struct Case {
    std::string name, text, where, what;
  };
  const std::vector<Case> cases{
      {"empty.txt", "", ": ", "empty"},
      {"comments.txt", "# only a comment\n\n", ": ", "empty"},
      {"columns.txt", "1 2 3 0 0 0 1\n1 2 3 0 0 1\n", ":2: ", "columns"},
      {"tum_columns.txt", "0 1 2 3 0 0 0 1\n1 1 2 3 0 0 0 1 9\n", ":2: ", "columns"},
      {"csv_columns.csv", "tx,ty,tz,qx,qy,qz,qw\n1,2,3,0,0,0,1\n1,2,3,0,0,0\n", ":3: ", "columns"},
      {"csv_header.csv", "tx,ty,tz,qx,qy,qw\n1,2,3,0,0,1\n", ":1: ", "qz"},
      {"nan.txt", "1 2 3 0 0 0 1\n1 nan 3 0 0 0 1\n", ":2: ", "ty"},
      {"inf.txt", "1 2 3 0 0 0 1\n1 2 3 0 0 0 -inf\n", ":2: ", "qw"},
      {"zero_q.txt", "# c\n1 2 3 0 0 0 1\n1 2 3 0 0 0 0\n", ":3: ", "zero quaternion"},
      {"text.txt", "1 2 3 0 0 0 1\n1 2 3 0 0 0 1\n1 2 three 0 0 0 1\n", ":3: ", "'three' is not a number"},
      {"csv_text.csv", "tx,ty,tz,qx,qy,qz,qw\n1,2,3,0,0,0,1x\n", ":2: ", "not a number"},
      {"csv_empty_field.csv", "tx,ty,tz,qx,qy,qz,qw\n1,,3,0,0,0,1\n", ":2: ", "not a number"},
      {"header_only.csv", "tx,ty,tz,qx,qy,qz,qw\n", ": ", "no poses"},
      {"overflow.txt", "1 2 3 0 0 0 1e400\n", ":1: ", "out of range"},
      // Splitting a megabyte of fields would allocate 16 bytes and more per byte.
      {"long_line.txt", "1 2 3 0 0 0 1\n1 2 3 0 0 0 1" + std::string(70000, ' ') + "\n", ":2: ", "line longer than 65536"},
  };
  for (const auto& c : cases) {
    const std::string path = write(dir, c.name, c.text);
    const std::string message = read_error(path);
    EXPECT_NE(message.find(path + c.where), std::string::npos) << c.name << ": " << message;
    EXPECT_NE(message.find(c.what), std::string::npos) << c.name << ": " << message;
  }
  const std::string missing = dir.file("missing.txt");
  const std::string message = read_error(missing);
  EXPECT_NE(message.find(missing + ": "), std::string::npos) << message;
  EXPECT_NE(message.find("cannot open"), std::string::npos) << message;
  EXPECT_NE(read_error(dir.path().string()).find("directory"), std::string::npos);
}

// Quaternions far from unit length are normalised without overflow or underflow: (1e200, 0,
// 0, 1e200) and (1e-200, 0, 0, 1e-200) are both 90 degrees about x (the first was read as
// the identity, the second as a zero quaternion).
TEST(PoseIo, QuaternionsOfAnyMagnitudeAreNormalised) {
  test::TempDir dir("pose_scale");
  const Eigen::Matrix3d rx90 = rotation_about(Eigen::Vector3d::UnitX(), M_PI / 2);
  const PoseFile f = read_pose_file(write(dir, "scale.txt",
                                          "0 0 0 1e200 0 0 1e200\n0 0 0 1e-200 0 0 1e-200\n"
                                          "0 0 0 4.9e-324 0 0 4.9e-324\n0 0 0 1.7e308 0 0 1.7e308\n"));
  ASSERT_EQ(f.poses.size(), 4u);
  for (const RigidPose& p : f.poses) EXPECT_LT((p.R - rx90).norm(), 1e-12) << p.R;
}

// Only regular files are read: a device would grow without end, a FIFO would block.
TEST(PoseIo, DevicesPipesAndHugeFilesAreRejected) {
  test::TempDir dir("pose_special");
  EXPECT_NE(read_error("/dev/zero").find("/dev/zero: is not a regular file"), std::string::npos)
      << read_error("/dev/zero");
  const std::string fifo = dir.file("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(read_error(fifo).find(fifo + ": is not a regular file"), std::string::npos) << read_error(fifo);
  // A sparse file past the size cap is rejected before anything is read.
  const std::string huge = write(dir, "huge.txt", "0 0 0 0 0 0 1\n");
  std::filesystem::resize_file(huge, std::uintmax_t{257} << 20);
  EXPECT_NE(read_error(huge).find("more than a pose file may have"), std::string::npos) << read_error(huge);
}

// Poses are parsed from any stream, with the given name in messages.
TEST(PoseIo, ParseFromTextNamesTheSource) {
  std::istringstream good("# c\n1 2 3 0 0 0 1\n");
  EXPECT_EQ(parse_pose_text(good, "text").poses.size(), 1u);
  std::istringstream bad("1 2 3 0 0 0 1\n1 2 3 0 0 0 0\n");
  try {
    parse_pose_text(bad, "some name");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("some name:2: zero quaternion"), std::string::npos) << e.what();
  }
}
