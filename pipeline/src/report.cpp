#include "jointscan/pipeline/report.hpp"

#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/input_file.hpp"
#include "jointscan/io/json_eigen.hpp"

namespace jointscan::pipeline {

namespace {

using nlohmann::json;

// A report holds some kilobytes per scan: 64 MiB is tens of thousands of scans.
constexpr std::uintmax_t kMaxReportBytes = std::uintmax_t{64} << 20;

// A scan's part fits held: each within max_fit_rms, and each part with points on the other
// scans' points of that part (an RMS over no matched points says nothing).
bool fit_held(const ScanReport& s, const QualityReport& q) {
  auto held = [&](double rms, double overlap, std::size_t points) {
    return rms <= q.max_fit_rms && (points == 0 || overlap >= q.min_overlap);
  };
  return held(s.rms_base, s.overlap_base, s.points_base) && held(s.rms_moving, s.overlap_moving, s.points_moving);
}

json joint_json(const JointReport& j) {
  auto axis_or_null = [&](const Eigen::Vector3d& v) { return j.has_axis ? json_vector(v) : json(); };
  json out;
  out["type"] = j.type;
  out["axis"] = axis_or_null(j.axis);
  out["point"] = axis_or_null(j.point);
  out["axis_moving"] = axis_or_null(j.axis_moving);
  out["center_moving"] = axis_or_null(j.center_moving);
  out["axis_base"] = axis_or_null(j.axis_base);
  out["center_base"] = axis_or_null(j.center_base);
  out["angle_range_deg"] = j.angle_range_deg;
  out["uncertainty"] = j.has_axis ? json{{"axis_deg", j.uncertainty_axis_deg},
                                         {"point", j.uncertainty_point}}
                                  : json{{"axis_deg", nullptr}, {"point", nullptr}};
  return out;
}

}  // namespace

std::string report_json(const Report& report) {
  json out;
  out["jointscan_version"] = report.version;
  out["units"] = report.units;
  out["input"] = {{"folder", report.folder}, {"reference", report.reference},
                  {"scans", report.scans}};
  out["joint"] = joint_json(report.joint);
  json scans = json::array();
  for (const auto& s : report.scan_reports) {
    scans.push_back({{"file", s.file},
                     {"joint_angle_deg", s.joint_angle_deg},
                     {"pose_base", json_matrix(s.pose_base.matrix())},
                     {"pose_moving", json_matrix(s.pose_moving.matrix())},
                     {"points", s.points},
                     {"points_base", s.points_base},
                     {"points_moving", s.points_moving},
                     {"rms_base", s.rms_base},
                     {"rms_moving", s.rms_moving},
                     {"noise_sigma", s.noise_sigma},
                     {"joint_displacement", s.joint_displacement}});
  }
  out["scans"] = scans;
  const QualityReport& q = report.quality;
  json quality_scans = json::array();
  for (const auto& s : report.scan_reports) {
    auto in_sigmas = [&](double rms) { return q.noise_sigma > 0 ? json(rms / q.noise_sigma) : json(); };
    quality_scans.push_back({{"file", s.file},
                             {"fit_base_sigma", in_sigmas(s.rms_base)},
                             {"fit_moving_sigma", in_sigmas(s.rms_moving)},
                             {"overlap_base", s.overlap_base},
                             {"overlap_moving", s.overlap_moving},
                             {"fit_held", fit_held(s, q)}});
  }
  out["quality"] = {{"noise_sigma", q.noise_sigma},
                    {"chain_agreement", q.chain_agreement},
                    {"max_fit_rms", q.max_fit_rms},
                    {"scans", quality_scans}};
  out["parts"] = {
      {"base", {{"points", report.base_model_points}, {"mesh", "part_base.ply"}}},
      {"moving", {{"points", report.moving_model_points}, {"mesh", "part_moving.ply"}}}};
  out["warnings"] = report.warnings;
  return out.dump(2) + "\n";
}

namespace {

// Reads report.json's keys with their types checked; `where` is the key path so far
// ("scans[2].pose_base"), so that a problem names the key as well as the file.
class ReportReader {
 public:
  explicit ReportReader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw InputError(located(path_, 0, "not a jointscan report: " + where + " " + what));
  }
  const json& key(const json& object, const std::string& where, const char* name) const {
    if (!object.is_object()) fail(where, "is not an object");
    const auto it = object.find(name);
    if (it == object.end()) fail(where.empty() ? name : where + "." + name, "is missing");
    return *it;
  }
  std::string text(const json& j, const std::string& where) const {
    if (!j.is_string()) fail(where, "is not a string");
    return j.get<std::string>();
  }
  // Below kMaxInputMagnitude: a translation of 1.7e308 read as valid made poses.csv's
  // T_base_from_moving infinite (and a joint range of that size, the models' limits).
  double number(const json& j, const std::string& where) const {
    if (!j.is_number() || !(std::abs(j.get<double>()) < kMaxInputMagnitude))
      fail(where, "is not a finite number below 1e150 in magnitude");
    return j.get<double>();
  }
  std::size_t count(const json& j, const std::string& where) const {
    if (!j.is_number_unsigned()) fail(where, "is not a count");
    return j.get<std::size_t>();
  }
  const json& array(const json& j, const std::string& where, std::size_t size = 0) const {
    if (!j.is_array() || (size > 0 && j.size() != size))
      fail(where, size > 0 ? "is not an array of " + std::to_string(size) : "is not an array");
    return j;
  }
  std::vector<std::string> texts(const json& j, const std::string& where) const {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < array(j, where).size(); ++i)
      out.push_back(text(j[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }
  Eigen::Vector3d vector(const json& j, const std::string& where) const {
    array(j, where, 3);
    return {number(j[0], where + "[0]"), number(j[1], where + "[1]"), number(j[2], where + "[2]")};
  }
  // A 4x4 rigid transform, row-major; its rotation block must be orthonormal.
  Eigen::Isometry3d pose(const json& j, const std::string& where) const {
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      const std::string row = where + "[" + std::to_string(r) + "]";
      array(array(j, where, 4)[r], row, 4);
      for (int c = 0; c < 4; ++c) T(r, c) = number(j[r][c], row + "[" + std::to_string(c) + "]");
    }
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    if (!(R.transpose() * R).isIdentity(1e-6) || !(R.determinant() > 0) ||
        !T.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)))
      fail(where, "is not a rigid transform");
    Eigen::Isometry3d pose;
    pose.matrix() = T;
    return pose;
  }

 private:
  std::string path_;
};

Report parse_report_json(const std::string& text, const std::string& path, const std::string& expected_version) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw InputError(located(path, 0, "not valid JSON"));
  const ReportReader r(path);
  Report report;
  report.version = r.text(r.key(j, "", "jointscan_version"), "jointscan_version");
  if (report.version != expected_version)
    throw InputError(located(path, 0, "written by jointscan " + report.version + ", this is jointscan " +
                                          expected_version + ": run process again"));
  report.units = r.text(r.key(j, "", "units"), "units");
  if (!metres_per_unit(report.units)) r.fail("units", "is not m, cm or mm");
  const json& input = r.key(j, "", "input");
  report.folder = r.text(r.key(input, "input", "folder"), "input.folder");
  report.reference = r.text(r.key(input, "input", "reference"), "input.reference");
  report.scans = r.texts(r.key(input, "input", "scans"), "input.scans");

  const json& joint = r.key(j, "", "joint");
  JointReport& jr = report.joint;
  jr.type = r.text(r.key(joint, "joint", "type"), "joint.type");
  jr.has_axis = !r.key(joint, "joint", "axis").is_null();
  if (jr.has_axis) {
    auto vec = [&](const char* name) { return r.vector(r.key(joint, "joint", name), std::string("joint.") + name); };
    jr.axis = vec("axis");
    jr.point = vec("point");
    jr.axis_moving = vec("axis_moving");
    jr.center_moving = vec("center_moving");
    jr.axis_base = vec("axis_base");
    jr.center_base = vec("center_base");
    if (std::abs(jr.axis.norm() - 1.0) > 1e-6) r.fail("joint.axis", "is not a unit vector");
    const json& u = r.key(joint, "joint", "uncertainty");
    jr.uncertainty_axis_deg = r.number(r.key(u, "joint.uncertainty", "axis_deg"), "joint.uncertainty.axis_deg");
    jr.uncertainty_point = r.number(r.key(u, "joint.uncertainty", "point"), "joint.uncertainty.point");
  }
  jr.angle_range_deg = r.number(r.key(joint, "joint", "angle_range_deg"), "joint.angle_range_deg");

  const json& scans = r.array(r.key(j, "", "scans"), "scans");
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const std::string at = "scans[" + std::to_string(i) + "]";
    const json& s = scans[i];
    auto num = [&](const char* name) { return r.number(r.key(s, at, name), at + "." + name); };
    auto cnt = [&](const char* name) { return r.count(r.key(s, at, name), at + "." + name); };
    ScanReport sr;
    sr.file = r.text(r.key(s, at, "file"), at + ".file");
    sr.joint_angle_deg = num("joint_angle_deg");
    sr.pose_base = r.pose(r.key(s, at, "pose_base"), at + ".pose_base");
    sr.pose_moving = r.pose(r.key(s, at, "pose_moving"), at + ".pose_moving");
    sr.points = cnt("points");
    sr.points_base = cnt("points_base");
    sr.points_moving = cnt("points_moving");
    sr.rms_base = num("rms_base");
    sr.rms_moving = num("rms_moving");
    sr.noise_sigma = num("noise_sigma");
    sr.joint_displacement = num("joint_displacement");
    report.scan_reports.push_back(sr);
  }
  if (report.scan_reports.empty()) r.fail("scans", "is empty");
  const json& parts = r.key(j, "", "parts");
  report.base_model_points = r.count(r.key(r.key(parts, "parts", "base"), "parts.base", "points"), "parts.base.points");
  report.moving_model_points =
      r.count(r.key(r.key(parts, "parts", "moving"), "parts.moving", "points"), "parts.moving.points");
  report.warnings = r.texts(r.key(j, "", "warnings"), "warnings");
  return report;
}

}  // namespace

Report read_report(const std::string& path, const std::string& expected_version) {
  return parse_report(read_input_text(path, "a report", kMaxReportBytes), path, expected_version);
}

Report parse_report(const std::string& text, const std::string& path, const std::string& expected_version) {
  return read_with_memory_errors_as_input_errors(path, [&] { return parse_report_json(text, path, expected_version); });
}

std::optional<double> metres_per_unit(const std::string& units) {
  if (units == "m") return 1.0;
  if (units == "cm") return 0.01;
  if (units == "mm") return 0.001;
  return std::nullopt;
}

std::string poses_csv(const Report& report) {
  std::ostringstream out;
  out << std::setprecision(12) << "file,tx,ty,tz,qx,qy,qz,qw\n";
  for (const auto& s : report.scan_reports) {
    const Eigen::Isometry3d T_base_from_moving = s.pose_base.inverse() * s.pose_moving;
    const Eigen::Quaterniond q(T_base_from_moving.linear());
    const Eigen::Vector3d t = T_base_from_moving.translation();
    out << s.file << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << q.x() << ','
        << q.y() << ',' << q.z() << ',' << q.w() << '\n';
  }
  return out.str();
}

}  // namespace jointscan::pipeline
