#include "jointscan/estimation/pose_io.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/input_file.hpp"

namespace jointscan {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool is_content(const std::string& line) {
  const std::string t = trim(line);
  return !t.empty() && t[0] != '#';
}

std::vector<std::string> split_whitespace(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream ss(line);
  std::string f;
  while (ss >> f) fields.push_back(f);
  return fields;
}

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) fields.push_back(trim(f));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

struct Location {
  const std::string& path;
  int line;
};

double parse_number(const std::string& text, const std::string& column, const Location& at) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0')
    throw InputError(located(at.path, at.line, column + ": '" + text + "' is not a number"));
  if (errno == ERANGE && std::abs(v) > 1.0)
    throw InputError(located(at.path, at.line, column + ": '" + text + "' is out of range"));
  if (!std::isfinite(v))
    throw InputError(located(at.path, at.line, column + " is " + text + " (not finite)"));
  return v;
}

// values = x y z qx qy qz qw
RigidPose make_pose(const std::array<double, 7>& v, const Location& at) {
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  // Normalised in two steps, first by the largest |component|, so that the norm neither
  // overflows (1e200) nor underflows (1e-200): any non-zero quaternion is a rotation.
  const double largest = q.coeffs().cwiseAbs().maxCoeff();
  if (largest == 0.0)
    throw InputError(located(at.path, at.line, "zero quaternion (qx = qy = qz = qw = 0 is no rotation)"));
  q.coeffs() /= largest;
  q.coeffs() /= q.coeffs().norm();
  RigidPose p;
  p.R = q.toRotationMatrix();
  p.t = Eigen::Vector3d(v[0], v[1], v[2]);
  return p;
}

const char* const kColumns[7] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};

// A pose line takes some 30 to 100 bytes: 256 MiB is millions of poses, and keeps what a
// file can make us allocate bounded (docs/robustness.md).
constexpr std::uintmax_t kMaxPoseFileBytes = std::uintmax_t{256} << 20;
// Longer lines are not poses; the cap keeps splitting one into fields bounded.
constexpr std::size_t kMaxPoseLineBytes = 65536;

}  // namespace

PoseFormat parse_pose_format(const std::string& name) {
  if (name == "auto") return PoseFormat::automatic;
  if (name == "xyzq") return PoseFormat::xyzq;
  if (name == "tum") return PoseFormat::tum;
  if (name == "csv") return PoseFormat::csv;
  throw UsageError("--format: '" + name + "' is not one of auto, xyzq, tum, csv");
}

const char* pose_format_name(PoseFormat format) {
  switch (format) {
    case PoseFormat::automatic: return "auto";
    case PoseFormat::xyzq: return "xyzq";
    case PoseFormat::tum: return "tum";
    case PoseFormat::csv: return "csv";
  }
  return "?";
}

namespace {

// The poses of `in`, parsed line by line as they are read: nothing but the poses is kept.
PoseFile parse_poses(std::istream& in, const std::string& path, PoseFormat format) {
  PoseFile result;
  result.format = format;
  std::array<int, 7> column{};  // index of tx..qw in a row
  std::size_t expected_columns = 0;
  bool have_layout = false;  // the first content line (csv: the header) has been seen
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    if (line_no == std::numeric_limits<int>::max())
      throw InputError(located(path, 0, "more lines than a pose file may have"));
    ++line_no;
    const Location at{path, line_no};
    if (line.size() > kMaxPoseLineBytes)
      throw InputError(located(path, at.line, "line longer than " + std::to_string(kMaxPoseLineBytes) +
                                                  " characters: not a pose"));
    if (!is_content(line)) continue;
    const std::string t = trim(line);
    if (!have_layout) {
      have_layout = true;
      if (format == PoseFormat::automatic)
        result.format = t.find(',') != std::string::npos   ? PoseFormat::csv
                        : split_whitespace(t).size() == 8 ? PoseFormat::tum
                                                          : PoseFormat::xyzq;
      if (result.format == PoseFormat::csv) {
        const auto header = split_commas(t);
        std::map<std::string, int> index;
        for (std::size_t k = 0; k < header.size(); ++k) index.emplace(header[k], static_cast<int>(k));
        for (int c = 0; c < 7; ++c) {
          const auto it = index.find(kColumns[c]);
          if (it == index.end())
            throw InputError(located(path, at.line,
                                     std::string("csv header lacks column '") + kColumns[c] +
                                         "' (needs tx,ty,tz,qx,qy,qz,qw)"));
          column[c] = it->second;
        }
        expected_columns = header.size();
        continue;
      }
      const int offset = result.format == PoseFormat::tum ? 1 : 0;
      for (int c = 0; c < 7; ++c) column[c] = c + offset;
      expected_columns = result.format == PoseFormat::tum ? 8 : 7;
    }
    const auto fields = result.format == PoseFormat::csv ? split_commas(t) : split_whitespace(t);
    const bool count_ok = result.format == PoseFormat::xyzq ? fields.size() >= expected_columns
                                                            : fields.size() == expected_columns;
    if (!count_ok)
      throw InputError(located(path, at.line,
                               std::to_string(fields.size()) + " columns, expected " +
                                   (result.format == PoseFormat::xyzq ? "at least " : "") +
                                   std::to_string(expected_columns) + " (" +
                                   pose_format_name(result.format) + " format)"));
    if (result.format == PoseFormat::tum) parse_number(fields[0], "timestamp", at);
    std::array<double, 7> v{};
    for (int c = 0; c < 7; ++c) v[c] = parse_number(fields[column[c]], kColumns[c], at);
    result.poses.push_back(make_pose(v, at));
    result.lines.push_back(at.line);
  }
  if (in.bad()) throw InputError(located(path, 0, "read error"));
  if (!have_layout) throw InputError(located(path, 0, "empty file: no poses"));
  if (result.poses.empty()) throw InputError(located(path, 0, "no poses (only a header)"));
  return result;
}

}  // namespace

PoseFile read_pose_file(const std::string& path, PoseFormat format) {
  check_input_file(path, "a pose file", kMaxPoseFileBytes);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(located(path, 0, "cannot open pose file (missing or unreadable)"));
  return parse_pose_text(in, path, format);
}

PoseFile parse_pose_text(std::istream& in, const std::string& source, PoseFormat format) {
  return read_with_memory_errors_as_input_errors(source, [&] { return parse_poses(in, source, format); });
}

}  // namespace jointscan
