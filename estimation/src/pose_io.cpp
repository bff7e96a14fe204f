#include "jointscan/estimation/pose_io.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "jointscan/errors.hpp"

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
  const double norm = q.norm();
  if (!(norm > 1e-12)) throw InputError(located(at.path, at.line, "zero quaternion"));
  q.coeffs() /= norm;
  RigidPose p;
  p.R = q.toRotationMatrix();
  p.t = Eigen::Vector3d(v[0], v[1], v[2]);
  return p;
}

const char* const kColumns[7] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};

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

PoseFile read_pose_file(const std::string& path, PoseFormat format) {
  if (std::filesystem::is_directory(path))
    throw InputError(located(path, 0, "is a directory, not a pose file"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(located(path, 0, "cannot open pose file (missing or unreadable)"));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  if (in.bad()) throw InputError(located(path, 0, "read error"));

  std::size_t first = 0;
  while (first < lines.size() && !is_content(lines[first])) ++first;
  if (first == lines.size()) throw InputError(located(path, 0, "empty file: no poses"));

  PoseFile result;
  result.format = format;
  if (format == PoseFormat::automatic) {
    const std::string& l = lines[first];
    result.format = l.find(',') != std::string::npos       ? PoseFormat::csv
                    : split_whitespace(l).size() == 8 ? PoseFormat::tum
                                                           : PoseFormat::xyzq;
  }

  std::array<int, 7> column{};  // index of tx..qw in a row
  std::size_t expected_columns = 0;
  std::size_t start = first;
  if (result.format == PoseFormat::csv) {
    const Location at{path, static_cast<int>(first + 1)};
    const auto header = split_commas(trim(lines[first]));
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
    start = first + 1;
  } else {
    const int offset = result.format == PoseFormat::tum ? 1 : 0;
    for (int c = 0; c < 7; ++c) column[c] = c + offset;
    expected_columns = result.format == PoseFormat::tum ? 8 : 7;
  }

  for (std::size_t i = start; i < lines.size(); ++i) {
    if (!is_content(lines[i])) continue;
    const Location at{path, static_cast<int>(i + 1)};
    const std::string t = trim(lines[i]);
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
  if (result.poses.empty()) throw InputError(located(path, 0, "no poses (only a header)"));
  return result;
}

}  // namespace jointscan
