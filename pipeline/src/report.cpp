#include "jointscan/pipeline/report.hpp"

#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jointscan/io/json_eigen.hpp"

namespace jointscan::pipeline {

namespace {

using nlohmann::json;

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
                     {"rms_moving", s.rms_moving}});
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
                             {"fit_held", s.rms_base <= q.max_fit_rms && s.rms_moving <= q.max_fit_rms}});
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
