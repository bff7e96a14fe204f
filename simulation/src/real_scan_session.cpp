#include "jointscan/simulation/real_scan_session.hpp"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/json_eigen.hpp"
#include "jointscan/io/ply.hpp"
#include "scan_set_files.hpp"

namespace jointscan::sim {

namespace {

RigidPose compose(const RigidPose& a, const RigidPose& b) { return {a.R * b.R, a.R * b.t + a.t}; }
RigidPose inverse(const RigidPose& a) { return {a.R.transpose(), -a.R.transpose() * a.t}; }

// Six comma-separated numbers after "NAME:".
std::array<double, 6> six_numbers(const std::string& text, const std::string& what) {
  std::array<double, 6> v{};
  std::stringstream in(text);
  std::string item;
  for (double& x : v) {
    if (!std::getline(in, item, ',')) throw UsageError(what + " needs six comma-separated numbers");
    char* end = nullptr;
    x = std::strtod(item.c_str(), &end);
    if (end == item.c_str() || *end != '\0' || !std::isfinite(x))
      throw UsageError(what + ": '" + item + "' is not a number");
  }
  if (std::getline(in, item, ',')) throw UsageError(what + " needs six comma-separated numbers");
  return v;
}

}  // namespace

bool PartCut::contains(const Eigen::Vector3d& p) const {
  if (shape == Shape::plane) return (p - a).dot(b) > 0.0;
  return (p.array() >= a.array()).all() && (p.array() <= b.array()).all();
}

PartCut parse_part_cut(const std::string& spec) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  if (colon == std::string::npos || (kind != "plane" && kind != "box"))
    throw UsageError("--cut must be plane:PX,PY,PZ,NX,NY,NZ or box:X0,Y0,Z0,X1,Y1,Z1, not '" + spec + "'");
  const auto v = six_numbers(spec.substr(colon + 1), "--cut " + kind);
  PartCut cut;
  cut.shape = kind == "plane" ? PartCut::Shape::plane : PartCut::Shape::box;
  cut.a = Eigen::Vector3d(v[0], v[1], v[2]);
  cut.b = Eigen::Vector3d(v[3], v[4], v[5]);
  if (cut.shape == PartCut::Shape::plane && !(cut.b.norm() > 0.0)) throw UsageError("--cut plane: zero normal");
  if (cut.shape == PartCut::Shape::box && !(cut.b.array() > cut.a.array()).all())
    throw UsageError("--cut box: the max corner must exceed the min corner");
  return cut;
}

std::vector<RegisteredScan> read_stanford_conf(const std::string& conf_path, const std::string& scan_dir) {
  std::ifstream in(conf_path);
  if (!in) throw InputError(located(conf_path, 0, "cannot open the registration file"));
  std::vector<RegisteredScan> scans;
  int line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    std::istringstream words(line);
    std::string keyword, file;
    if (!(words >> keyword) || keyword != "bmesh") continue;
    double t[3], q[4];
    if (!(words >> file >> t[0] >> t[1] >> t[2] >> q[0] >> q[1] >> q[2] >> q[3]))
      throw InputError(located(conf_path, line_number, "expected `bmesh FILE tx ty tz qx qy qz qw`"));
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    if (!(std::abs(quat.norm() - 1.0) < 1e-3))
      throw InputError(located(conf_path, line_number, "the quaternion is not of unit length"));
    RegisteredScan scan;
    scan.file = (std::filesystem::path(scan_dir) / file).string();
    // bun.conf's convention: p_common = R(q)^T p + t.
    scan.T_common_from_scan.R = quat.normalized().toRotationMatrix().transpose();
    scan.T_common_from_scan.t = Eigen::Vector3d(t[0], t[1], t[2]);
    scans.push_back(scan);
  }
  if (scans.empty()) throw InputError(located(conf_path, 0, "no `bmesh FILE tx ty tz qx qy qz qw` line"));
  return scans;
}

ArticulatedObject described_object(const RealScanPlan& plan) {
  ArticulatedObject object;
  object.name = plan.name;
  object.units = plan.units;
  object.joint = plan.joint;
  object.joint.axis.normalize();
  return object;
}

ScanSession session_from_real_scans(const RealScanPlan& plan) {
  if (plan.scans.empty() || plan.scans.size() != plan.joint_values.size())
    throw InputError("from-scans: one joint value per scan is needed");
  const ArticulatedObject object = described_object(plan);
  ScanSession session;
  session.scanned = true;
  std::size_t moving_total = 0, base_total = 0;
  for (std::size_t i = 0; i < plan.scans.size(); ++i) {
    const RegisteredScan& source = plan.scans[i];
    SimulatedScan scan;
    scan.joint_value = plan.joint_values[i];
    scan.cloud = read_ply(source.file);
    if (scan.cloud.size() == 0) throw InputError(located(source.file, 0, "the scan has no points"));
    const RigidPose T_scan_from_common = inverse(source.T_common_from_scan);
    const RigidPose motion = moving_in_base(object.joint, scan.joint_value);
    scan.pose_base = T_scan_from_common;
    scan.pose_moving = compose(T_scan_from_common, motion);
    // A point of the part: into the common frame, moved by the joint, back into the scan's.
    const RigidPose T_moved = compose(scan.pose_moving, source.T_common_from_scan);
    scan.cloud.labels.assign(scan.cloud.size(), kLabelBase);
    scan.cloud.normals.clear();  // the scans' own normals and faces would not follow the part
    scan.cloud.faces.clear();
    for (std::size_t k = 0; k < scan.cloud.size(); ++k) {
      Eigen::Vector3d& p = scan.cloud.points[k];
      if (!plan.cut.contains(source.T_common_from_scan.R * p + source.T_common_from_scan.t)) continue;
      p = T_moved.R * p + T_moved.t;
      scan.cloud.labels[k] = kLabelMoving;
      ++moving_total;
    }
    base_total += scan.cloud.size();
    scan.T_world_from_sensor = source.T_common_from_scan;
    session.scans.push_back(std::move(scan));
  }
  if (moving_total == 0 || moving_total == base_total)
    throw InputError("from-scans: the --cut puts " + std::string(moving_total == 0 ? "no" : "every") +
                     " point in the moving part");
  session.T_world_from_sensor = session.scans.front().T_world_from_sensor;
  set_reference_axis(session, object);
  return session;
}

void write_real_scan_session(const ScanSession& session, const RealScanPlan& plan, const SessionOutput& output) {
  nlohmann::json gt = scan_set_ground_truth(session, described_object(plan));
  nlohmann::json files = nlohmann::json::array();
  for (const auto& s : plan.scans) files.push_back(s.file);
  gt["source"] = {{"kind", "real scans, a part cut off and moved by the joint (from-scans)"},
                  {"scans", files},
                  {"cut", {{"shape", plan.cut.shape == PartCut::Shape::plane ? "plane" : "box"},
                           {plan.cut.shape == PartCut::Shape::plane ? "point" : "min", json_vector(plan.cut.a)},
                           {plan.cut.shape == PartCut::Shape::plane ? "normal" : "max", json_vector(plan.cut.b)}}},
                  {"frame", "axis_base, center_base and the cut are in the registration's common frame"}};
  for (std::size_t i = 0; i < session.scans.size(); ++i) gt["scans"][i]["source_file"] = plan.scans[i].file;
  write_scan_set(session, gt, 1, output);
}

}  // namespace jointscan::sim
