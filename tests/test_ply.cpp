// PLY reading and writing: hand-made files with known content in every encoding, the real
// Stanford scans, and each kind of malformed file (must be an InputError naming the file).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"
#include "test_helpers.hpp"

namespace jointscan {
namespace {

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// The message of the InputError that reading `path` throws ("" when it does not throw).
std::string read_error(const std::string& path) {
  try {
    read_ply(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

PointCloud sample_cloud() {
  PointCloud c;
  for (int i = 0; i < 6; ++i) {
    c.points.emplace_back(0.1 * i + 1e-9, -2.5 * i, 1.0 / 3.0 + i);
    c.normals.push_back(Eigen::Vector3d(i, 1, 2).normalized());
    c.colors.push_back({static_cast<std::uint8_t>(i * 40), 7, 255});
    c.confidence.push_back(0.25f * i);
    c.labels.push_back(i % 3 - 1);
  }
  c.faces = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(3, 4, 5)};
  c.grid_rows = 2;
  c.grid_cols = 4;
  c.grid = {0, -1, 1, 2, -1, 3, 4, 5};
  return c;
}

class PlyRoundTrip : public ::testing::TestWithParam<PlyEncoding> {};

TEST_P(PlyRoundTrip, EveryAttributeSurvives) {
  test::TempDir dir("ply_roundtrip");
  const PointCloud c = sample_cloud();
  const std::string path = dir.file("c.ply");
  write_ply(path, c, GetParam());
  const PointCloud r = read_ply(path);
  ASSERT_EQ(r.size(), c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(r.points[i], c.points[i]) << i;  // doubles are written losslessly
    EXPECT_LT((r.normals[i] - c.normals[i]).norm(), 1e-6);
    EXPECT_EQ(r.colors[i], c.colors[i]);
    EXPECT_EQ(r.confidence[i], c.confidence[i]);
    EXPECT_EQ(r.labels[i], c.labels[i]);
  }
  EXPECT_EQ(r.faces, c.faces);
  EXPECT_EQ(r.grid_rows, 2);
  EXPECT_EQ(r.grid_cols, 4);
  EXPECT_EQ(r.grid, c.grid);
}

INSTANTIATE_TEST_SUITE_P(Encodings, PlyRoundTrip,
                         ::testing::Values(PlyEncoding::ascii, PlyEncoding::binary_little_endian,
                                           PlyEncoding::binary_big_endian));

TEST(Ply, AsciiWithUnknownLinesElementsPropertiesAndPolygons) {
  test::TempDir dir("ply_ascii");
  const std::string path = dir.file("a.ply");
  write_text(path,
             "ply\r\nformat ascii 1.0\r\ncomment hello\r\nobj_info is_mesh 0\r\n"
             "element camera 1\r\nproperty float view_px\r\nproperty list uchar float extra\r\n"
             "element vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
             "property uchar intensity\r\nproperty float confidence\r\n"
             "element face 1\r\nproperty uchar flags\r\nproperty list uchar int vertex_indices\r\n"
             "end_header\r\n"
             "7 3 1 2 3\r\n"
             "0 0 0 9 0.5\r\n1 0 0 9 0.5\r\n+1 1.5e0 0 9 1\r\n0 1 -2.25 9 1\r\n"
             "0 4 0 1 2 3\r\n");
  const PointCloud c = read_ply(path);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.points[2], Eigen::Vector3d(1, 1.5, 0));
  EXPECT_EQ(c.points[3], Eigen::Vector3d(0, 1, -2.25));
  EXPECT_TRUE(c.normals.empty());
  EXPECT_TRUE(c.colors.empty());
  ASSERT_EQ(c.confidence.size(), 4u);
  EXPECT_EQ(c.confidence[2], 1.0f);
  // The quad 0 1 2 3 is fanned into two triangles.
  ASSERT_EQ(c.faces.size(), 2u);
  EXPECT_EQ(c.faces[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(c.faces[1], Eigen::Vector3i(0, 2, 3));
}

// ASCII numbers read exactly as strtod reads them (correctly rounded), whatever their form:
// plain decimals (a scanner's usual output), long mantissas, exponents, signs, zeros.
TEST(Ply, AsciiNumbersAreCorrectlyRounded) {
  const std::vector<std::string> tokens = {
      "-0.0045", "0.0343579", "0.07184010", "-0.005", "3", "-0", "0.0", "5.", ".25", "-.5",
      "123456.789012", "0.1", "0.3", "2.2250738585072014", "9007199254740991",
      "9007199254740993", "0.12345678901234567890", "1e-5", "-1.5E+3", "1234567890123456789",
      "0.000000000000000000001", "0.0000000000000000000000001", "+7.25", "4503599627370497.5"};
  std::string body;
  for (std::size_t i = 0; i < tokens.size(); ++i) body += tokens[i] + (i % 3 == 2 ? "\n" : " ");
  const std::size_t n = tokens.size() / 3;
  test::TempDir dir("ply_numbers");
  const std::string path = dir.file("n.ply");
  write_text(path, "ply\nformat ascii 1.0\nelement vertex " + std::to_string(n) +
                       "\nproperty double x\nproperty double y\nproperty double z\nend_header\n" +
                       body);
  const PointCloud c = read_ply(path);
  ASSERT_EQ(c.size(), n);
  for (std::size_t i = 0; i < 3 * n; ++i) {
    const double expected = std::strtod(tokens[i].c_str(), nullptr);
    EXPECT_EQ(c.points[i / 3][i % 3], expected) << tokens[i];
    EXPECT_EQ(std::signbit(c.points[i / 3][i % 3]), std::signbit(expected)) << tokens[i];
  }
}

// vertices_only: the points (and their per-vertex attributes) as in a full read; faces and
// grid neither read nor checked, even when they are malformed or truncated.
TEST(Ply, VerticesOnlySkipsWhatFollowsTheVertices) {
  test::TempDir dir("ply_vertices_only");
  const std::string header =
      "ply\nformat ascii 1.0\nobj_info num_cols 2\nobj_info num_rows 1\n"
      "element camera 1\nproperty list uchar float extra\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property float confidence\n"
      "element face 1\nproperty list uchar int vertex_indices\n"
      "element range_grid 2\nproperty list uchar int vertex_indices\nend_header\n"
      "2 0.5 0.25\n0 0 0 1\n1 0 0 0.5\n0 1 -2.25 0\n";
  const std::string good = dir.file("good.ply"), bad = dir.file("bad.ply");
  write_text(good, header + "3 0 1 2\n1 2\n0\n");
  write_text(bad, header + "3 0 1 7\n1 x");  // a face beyond the vertices, a broken grid
  PlyReadOptions options;
  options.vertices_only = true;
  const PointCloud full = read_ply(good);
  ASSERT_EQ(full.faces.size(), 1u);
  ASSERT_EQ(full.grid.size(), 2u);
  EXPECT_THROW(read_ply(bad), InputError);
  for (const std::string& path : {good, bad}) {
    const PointCloud c = read_ply(path, nullptr, options);
    EXPECT_EQ(c.points, full.points);
    EXPECT_EQ(c.confidence, full.confidence);
    EXPECT_TRUE(c.faces.empty());
    EXPECT_TRUE(c.grid.empty());
    EXPECT_FALSE(c.has_grid());
  }
  // What comes before the vertices is still checked.
  const std::string early = dir.file("early.ply");
  write_text(early, "ply\nformat ascii 1.0\nelement camera 1\nproperty float a\n"
                    "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                    "end_header\nq 0 0 0\n");
  EXPECT_THROW(read_ply(early, nullptr, options), InputError);
}

// Big-endian bytes written by hand (independent of our writer): 1.5f = 3F C0 00 00.
TEST(Ply, BinaryBigEndianFromKnownBytes) {
  test::TempDir dir("ply_be");
  const std::string path = dir.file("be.ply");
  std::string data =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property double y\nproperty short z\nproperty int label\nend_header\n";
  const unsigned char bytes[] = {0x3F, 0xC0, 0x00, 0x00,                          // x = 1.5f
                                 0xC0, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // y = -2.5
                                 0xFF, 0xFE,                                      // z = -2
                                 0x00, 0x00, 0x01, 0x02};                         // label 258
  data.append(reinterpret_cast<const char*>(bytes), sizeof bytes);
  write_text(path, data);
  const PointCloud c = read_ply(path);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.points[0], Eigen::Vector3d(1.5, -2.5, -2));
  ASSERT_EQ(c.labels.size(), 1u);
  EXPECT_EQ(c.labels[0], 258);
}

TEST(Ply, BinaryLittleEndianFromKnownBytes) {
  test::TempDir dir("ply_le");
  const std::string path = dir.file("le.ply");
  std::string data =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nend_header\n";
  const unsigned char bytes[] = {0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0x00, 0x00,
                                 0x00, 0x00, 0x80, 0xBF, 10,   20,   30};  // 1.5 0 -1
  data.append(reinterpret_cast<const char*>(bytes), sizeof bytes);
  write_text(path, data);
  const PointCloud c = read_ply(path);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.points[0], Eigen::Vector3d(1.5, 0, -1));
  ASSERT_EQ(c.colors.size(), 1u);
  EXPECT_EQ(c.colors[0], (std::array<std::uint8_t, 3>{10, 20, 30}));
}

TEST(Ply, NonFinitePointsAreDroppedAndFacesAndGridRemapped) {
  test::TempDir dir("ply_nan");
  PointCloud c = sample_cloud();
  c.points[1].x() = std::numeric_limits<double>::quiet_NaN();
  c.points[4].z() = std::numeric_limits<double>::infinity();
  const std::string path = dir.file("n.ply");
  write_ply(path, c, PlyEncoding::ascii);
  PlyReadStats stats;
  const PointCloud r = read_ply(path, &stats);
  EXPECT_EQ(stats.vertices_in_file, 6u);
  EXPECT_EQ(stats.dropped_nonfinite, 2u);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r.points[1], c.points[2]);
  EXPECT_EQ(r.labels[3], c.labels[5]);
  EXPECT_TRUE(r.faces.empty());  // both triangles touched a dropped vertex
  EXPECT_EQ(r.grid, (std::vector<std::int32_t>{0, -1, -1, 1, -1, 2, -1, 3}));
}

// ASCII range grid cells in plain digits and in other number forms ("+1", "2.0", a list of
// two) give the same grid: the fast path hands over to the generic reader mid-element.
TEST(Ply, AsciiRangeGridCellsInAnyNumberForm) {
  test::TempDir dir("ply_grid");
  const std::string path = dir.file("grid.ply");
  write_text(path,
             "ply\nformat ascii 1.0\nobj_info num_cols 3\nobj_info num_rows 2\n"
             "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
             "element range_grid 6\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n0 1 0\n1 2\n0\n1 +1\n0\n2 0 1\n1.0 2.0\n");
  const PointCloud c = read_ply(path);
  EXPECT_EQ(c.grid, (std::vector<std::int32_t>{2, -1, 1, -1, 0, 2}));
}

TEST(Ply, StanfordBunnyScanWithRangeGrid) {
  const std::string path = test::shared_data("stanford-bunny/bun000.ply");
  if (path.empty()) GTEST_SKIP() << "shared data absent";
  const PointCloud c = read_ply(path);
  ASSERT_EQ(c.size(), 40256u);  // `element vertex 40256`
  EXPECT_EQ(c.grid_rows, 400);
  EXPECT_EQ(c.grid_cols, 512);
  ASSERT_EQ(c.grid.size(), 400u * 512u);
  // Every vertex sits in exactly one grid cell.
  std::vector<int> seen(c.size(), 0);
  for (const std::int32_t cell : c.grid)
    if (cell >= 0) ++seen[cell];
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int s) { return s == 1; }));
  // First vertex as in the file; the bunny is about 0.15 m across.
  EXPECT_EQ(c.points[0].cast<float>(), Eigen::Vector3f(-0.06325f, 0.0359793f, 0.0420873f));
  Eigen::Vector3d lo = c.points[0], hi = c.points[0];
  for (const auto& p : c.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  EXPECT_GT((hi - lo).norm(), 0.1);
  EXPECT_LT((hi - lo).norm(), 0.3);
}

// ---- malformed input: InputError naming the file and the problem

struct BadCase {
  const char* name;
  std::string content;
  const char* expected;  // a word the message must contain
};

// Each case, written to DIR/NAME.ply, fails with an InputError naming the file and the problem.
void expect_input_errors(const test::TempDir& dir, const std::vector<BadCase>& cases) {
  for (const BadCase& bad : cases) {
    const std::string path = dir.file(std::string(bad.name) + ".ply");
    write_text(path, bad.content);
    const std::string message = read_error(path);
    EXPECT_NE(message.find(path), std::string::npos) << bad.name << ": '" << message << "'";
    EXPECT_NE(message.find(bad.expected), std::string::npos) << bad.name << ": '" << message << "'";
  }
}

std::string binary_vertices(int declared, int written) {
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " +
                  std::to_string(declared) +
                  "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  s.append(static_cast<std::size_t>(written) * 12, '\0');
  return s;
}

TEST(Ply, MalformedFilesAreInputErrorsNamingFileAndProblem) {
  test::TempDir dir("ply_bad");
  const std::string ascii_head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\n";
  // A 2 x 2 range grid after 3 vertices (cells as the Stanford scans write them).
  const std::string grid_head = "ply\nformat ascii 1.0\nobj_info num_cols 2\nobj_info num_rows 2\n"
                                "element vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nelement range_grid 4\n"
                                "property list uchar int vertex_indices\nend_header\n";
  const std::vector<BadCase> cases = {
      {"empty", "", "empty"},
      {"not_ply", "solid cube\nfacet normal 0 0 1\n", "not a PLY"},
      {"no_end_header", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "end_header"},
      {"no_format", "ply\nelement vertex 0\nproperty float x\nend_header\n", "format"},
      {"bad_format", "ply\nformat utf16 1.0\nend_header\n", "format"},
      {"truncated_binary", binary_vertices(100, 60), "truncated"},
      {"truncated_binary_mid_vertex", binary_vertices(2, 1) + "abcd", "truncated"},
      {"huge_count", binary_vertices(2000000000, 3), "truncated"},
      {"ascii_fewer_vertices", ascii_head + "end_header\n1 2 3\n4 5 6\n", "truncated"},
      {"ascii_more_data", ascii_head + "end_header\n1 2 3\n4 5 6\n7 8 9\n1 1 1\n", "counts"},
      {"binary_more_data", binary_vertices(2, 3), "counts"},
      {"ascii_garbage", ascii_head + "end_header\n1 2 3\n4 x 6\n7 8 9\n", "not a number"},
      {"unsupported_type", "ply\nformat ascii 1.0\nelement vertex 1\nproperty int64 x\nend_header\n",
       "unsupported property type"},
      {"no_xyz", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
       "x, y and z"},
      {"face_index_out_of_range",
       ascii_head + "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                    "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
       "refers to vertex"},
      {"negative_count", "ply\nformat ascii 1.0\nelement vertex -4\nend_header\n", "element"},
      {"grid_index_out_of_range",
       grid_head + "0 0 0\n1 0 0\n0 1 0\n1 2\n0\n1 3\n0\n", "refers to vertex"},
      {"grid_negative_index", grid_head + "0 0 0\n1 0 0\n0 1 0\n1 2\n1 -1\n0\n0\n",
       "refers to vertex"},
      {"grid_truncated", grid_head + "0 0 0\n1 0 0\n0 1 0\n1 2\n0\n1 1\n", "truncated"},
      {"grid_garbage", grid_head + "0 0 0\n1 0 0\n0 1 0\n1 2\n0\n1 z\n0\n", "not a number"},
  };
  expect_input_errors(dir, cases);
}

// ---- hostile input (minimised from fuzzing, docs/robustness.md): an InputError naming the
// file, or a reading bounded by the bytes present; never a crash, a hang or a huge allocation.

std::string le_float(float v) {
  char b[4];
  std::memcpy(b, &v, 4);
  return std::string(b, 4);
}

TEST(Ply, HostileHeadersAreInputErrors) {
  test::TempDir dir("ply_hostile_header");
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::vector<BadCase> cases = {
      // A second vertex element after the faces would shrink the points below the faces'
      // indices (a NaN vertex then made drop_nonfinite read past the points).
      {"second_vertex",
       "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz +
           "element face 1\nproperty list uchar int vertex_indices\nelement vertex 1\n" + xyz +
           "end_header\n0 0 0\n1 0 0\nnan 1 0\n3 0 1 2\n0 0 0\n",
       "a second 'vertex' element"},
      {"second_grid",
       "ply\nformat ascii 1.0\nobj_info num_cols 1\nobj_info num_rows 1\nelement vertex 1\n" + xyz +
           "element range_grid 1\nproperty list uchar int vertex_indices\nelement range_grid 1\n"
           "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0\n1 0\n",
       "a second 'range_grid' element"},
      {"duplicate_property", "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\n"
                             "property double x\nproperty double y\nproperty double z\nend_header\n1 2 3 4\n",
       "property 'x' appears twice"},
      // Checked through a set: 200000 properties are read at once (were compared pairwise).
      {"many_properties", [] {
         std::string text = "ply\nformat ascii 1.0\nelement vertex 1\n";
         for (int k = 0; k < 200000; ++k) text += "property float p" + std::to_string(k) + "\n";
         return text + "property float p7\nend_header\n";
       }(), "property 'p7' appears twice"},
      {"too_many_vertices", "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\n" + xyz + "end_header\n",
       "32-bit indices"},
  };
  expect_input_errors(dir, cases);
}

// An element without properties occupies no bytes whatever its count: it is read at once
// (was: a loop over 2^63 items, a faces.reserve that threw length_error, an 8.6 GB grid).
TEST(Ply, PropertylessElementsWithHugeCountsTakeNoTimeAndNoMemory) {
  test::TempDir dir("ply_hostile_empty");
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::string huge = "9223372036854775807";
  for (const std::string format : {"ascii", "binary_little_endian"}) {
    const std::string body = format == "ascii" ? "1 2 3\n" : le_float(1) + le_float(2) + le_float(3);
    const std::string path = dir.file(format + ".ply");
    write_text(path, "ply\nformat " + format + " 1.0\nobj_info num_cols 65536\nobj_info num_rows 32768\n"
                     "element junk " + huge + "\nelement vertex 1\n" + xyz + "element face " + huge +
                     "\nelement range_grid 2147483648\nelement more_junk " + huge + "\nend_header\n" + body);
    const PointCloud c = read_ply(path);
    ASSERT_EQ(c.size(), 1u) << format;
    EXPECT_EQ(c.points[0], Eigen::Vector3d(1, 2, 3)) << format;
    EXPECT_TRUE(c.faces.empty()) << format;
    EXPECT_TRUE(c.grid.empty()) << format;
  }
  // With properties, such counts are caught against the bytes present.
  const std::string path = dir.file("face_count.ply");
  write_text(path, "ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + xyz + "element face " + huge +
                       "\nproperty list uchar int vertex_indices\nend_header\n" + le_float(1) + le_float(2) +
                       le_float(3) + std::string(3, '\0'));
  EXPECT_NE(read_error(path).find("truncated"), std::string::npos) << read_error(path);
}

// A label is an int: NaN, fractions and values beyond the int32 range are rejected (were cast
// to int, undefined behaviour), in the ASCII, the binary fixed-size and the binary generic path.
TEST(Ply, LabelsOutsideTheIntRangeAreInputErrors) {
  test::TempDir dir("ply_hostile_label");
  const std::string head = "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string v0 = le_float(0) + le_float(0) + le_float(0);
  const char* const label = "vertex 1 has label";
  const std::vector<BadCase> cases = {
      {"ascii_nan", "ply\nformat ascii 1.0\n" + head + "property float label\nend_header\n0 0 0 1\n0 0 0 nan\n", label},
      {"ascii_big", "ply\nformat ascii 1.0\n" + head + "property double label\nend_header\n0 0 0 1\n0 0 0 3e9\n", label},
      {"ascii_fraction", "ply\nformat ascii 1.0\n" + head + "property float label\nend_header\n0 0 0 1\n0 0 0 0.5\n", label},
      {"binary_nan", "ply\nformat binary_little_endian 1.0\n" + head + "property float label\nend_header\n" + v0 +
                         le_float(1) + v0 + le_float(std::nanf("")), label},
      {"binary_uint", "ply\nformat binary_little_endian 1.0\n" + head + "property uint label\nend_header\n" + v0 +
                          std::string("\x01\0\0\0", 4) + v0 + std::string("\xff\xff\xff\xff", 4), label},
      // A list property makes the records variable-sized: the generic binary path.
      {"binary_generic_big",
       "ply\nformat binary_little_endian 1.0\n" + head + "property float label\nproperty list uchar uchar extra\n"
       "end_header\n" + v0 + le_float(1) + std::string(1, '\0') + v0 + le_float(-3e9f) + std::string(1, '\0'), label},
  };
  expect_input_errors(dir, cases);
  // Labels at the ends of the range are read exactly.
  const std::string path = dir.file("extremes.ply");
  write_text(path, "ply\nformat ascii 1.0\n" + head + "property double label\nend_header\n"
                   "0 0 0 -2147483648\n0 0 0 2147483647\n");
  EXPECT_EQ(read_ply(path).labels, (std::vector<std::int32_t>{-2147483648, 2147483647}));
}

// ASCII numbers beyond double's range read as +-inf (the vertex is dropped as non-finite) or
// as zero, never as an unset value (from_chars leaves it so).
TEST(Ply, AsciiOverflowIsInfiniteAndUnderflowZero) {
  test::TempDir dir("ply_hostile_range");
  const std::string path = dir.file("range.ply");
  write_text(path, "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                   "property double z\nend_header\n1 1e400 2\n1e-400 -1e-400 3\n-1e999 0 0\n");
  PlyReadStats stats;
  const PointCloud c = read_ply(path, &stats);
  EXPECT_EQ(stats.dropped_nonfinite, 2u);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.points[0], Eigen::Vector3d(0, 0, 3));
}

// The reader works on bytes in memory as it does on the file.
TEST(Ply, ParseFromMemoryNamesTheSource) {
  const std::string text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                           "property float z\nend_header\n1 2 3\n";
  EXPECT_EQ(parse_ply(text, "memory").points.at(0), Eigen::Vector3d(1, 2, 3));
  try {
    parse_ply(text.substr(0, 40), "some name");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("some name: "), std::string::npos) << e.what();
  }
}

TEST(Ply, MissingFileAndDirectoryAreInputErrors) {
  test::TempDir dir("ply_missing");
  EXPECT_NE(read_error(dir.file("nope.ply")).find("no such file"), std::string::npos);
  EXPECT_NE(read_error(dir.path().string()).find("is a directory"), std::string::npos);
  EXPECT_NE(read_error("/dev/zero").find("/dev/zero: is not a regular file"), std::string::npos);
}

// The file is read, not mapped: one that holds fewer bytes than fstat said when it was opened
// (truncated by another program while being read, which raised SIGBUS when mapped) is an
// InputError. A sysfs file is such a file every time: its size is a page, its text a few bytes.
TEST(Ply, FileShorterThanItsSizeWhenOpenedIsAnInputError) {
  const std::string sysfs = "/sys/devices/system/cpu/online";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(sysfs, ec) || std::filesystem::file_size(sysfs, ec) < 64)
    GTEST_SKIP() << sysfs << " is not a sysfs file of a page here";
  const std::string error = read_error(sysfs);
  EXPECT_NE(error.find(sysfs + ": shrank while it was read ("), std::string::npos) << error;
}

TEST(Ply, WriteIntoMissingFolderFailsAndLeavesNothing) {
  test::TempDir dir("ply_write");
  const std::string path = dir.file("missing/c.ply");
  EXPECT_THROW(write_ply(path, sample_cloud()), InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
}  // namespace jointscan
