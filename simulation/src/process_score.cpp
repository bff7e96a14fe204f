#include "jointscan/simulation/process_score.hpp"

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "jointscan/core/rotation.hpp"
#include "jointscan/io/json_eigen.hpp"
#include "jointscan/io/ply.hpp"

namespace jointscan::sim {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

Eigen::Vector3d vec(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

// Labels: counts[true][output] over every scan; the box of the reference's object points. A
// scan the output left out (not in input.scans, no labels file) has all its points unassigned.
void score_labels(const json& truth, const std::set<std::string>& reported, const std::string& scan_dir,
                  const std::string& out_dir, ProcessScore* score) {
  std::size_t counts[2][3] = {};
  Eigen::AlignedBox3d box;
  for (const auto& s : truth.at("scans")) {
    const std::string file = s.at("file");
    const bool left_out = reported.count(file) == 0;
    score->scans_left_out += left_out;
    const PointCloud input = read_ply((fs::path(scan_dir) / file).string());
    const PointCloud labelled = left_out ? PointCloud{} : read_ply((fs::path(out_dir) / "labels" / file).string());
    if (!left_out && labelled.labels.size() != input.labels.size())
      throw std::runtime_error((fs::path(out_dir) / "labels" / file).string() + ": " +
                               std::to_string(labelled.labels.size()) + " labels for " +
                               std::to_string(input.labels.size()) + " scan points");
    for (std::size_t k = 0; k < input.labels.size(); ++k) {
      const int t = input.labels[k], e = left_out ? 2 : labelled.labels[k];
      if (t != 0 && t != 1) continue;
      if (e >= 0 && e <= 2) ++counts[t][e];
      if (file == truth.at("reference_file")) box.extend(input.points[k]);
    }
  }
  score->parts_swapped = counts[0][1] + counts[1][0] > counts[0][0] + counts[1][1];
  const std::size_t right = score->parts_swapped ? counts[0][1] + counts[1][0] : counts[0][0] + counts[1][1];
  std::size_t total = 0;
  for (const auto& row : counts)
    for (std::size_t c : row) total += c;
  score->label_accuracy = total ? static_cast<double>(right) / total : 0.0;
  score->object_diagonal = box.isEmpty() ? 0.0 : box.diagonal().norm();
}

// The axis line's errors (direction; position across the line, revolute only) and the
// report's 1-sigma of them.
void score_axis_line(const json& truth, const json& joint, const Eigen::Vector3d& axis,
                     const Eigen::Vector3d& true_axis, ProcessScore* score) {
  score->axis_error_deg = line_angle_deg(axis, true_axis);
  if (!score->prismatic) {
    const Eigen::Vector3d d = vec(truth.at("axis_point")) - vec(joint.at("point"));
    score->position_error = (d - d.dot(axis) * axis).norm();
    score->position_error_fraction = score->object_diagonal > 0 ? score->position_error / score->object_diagonal : 0.0;
  }
  if (joint.contains("uncertainty")) {
    const json& sigma = joint.at("uncertainty");
    if (sigma.value("axis_deg", json()).is_number()) score->axis_sigma_deg = sigma.at("axis_deg").get<double>();
    if (sigma.value("point", json()).is_number()) score->point_sigma = sigma.at("point").get<double>();
  }
}

// Per reported scan, the joint-angle error (revolute) or the moving part's rotation and
// displacement error (prismatic), the estimated values turned by `sign` onto the truth's
// direction of the axis and parts.
void score_joint_values(const json& truth, const json& report, const std::set<std::string>& reported,
                        const std::string& out_dir, const Eigen::Vector3d& axis, double sign,
                        ProcessScore* score) {
  std::map<std::string, const json*> estimated;
  for (const auto& s : report.at("scans")) estimated[s.at("file")] = &s;
  for (const auto& s : truth.at("scans")) {
    const std::string file = s.at("file");
    if (reported.count(file) == 0) continue;  // left out: no angle, its labels counted unassigned
    const auto found = estimated.find(file);
    if (found == estimated.end())
      throw std::runtime_error((fs::path(out_dir) / "report.json").string() + ": no scan " + file);
    const json& e = *found->second;
    double error = 0;
    if (score->prismatic) {
      // The moving part seen from the base (both model frames are the reference scan's, where
      // this is the identity): its translation along the axis is the displacement, and any
      // rotation is an error, a slide turns nothing.
      const Eigen::Matrix4d base_from_moving =
          matrix_from_json(e.at("pose_base")).inverse() * matrix_from_json(e.at("pose_moving"));
      const double displacement = sign * axis.dot(base_from_moving.topRightCorner<3, 1>());
      const double fraction = score->object_diagonal > 0
                                  ? std::abs(displacement - s.at("joint_offset").get<double>()) / score->object_diagonal
                                  : 0.0;
      score->max_displacement_error_fraction = std::max(score->max_displacement_error_fraction, fraction);
      error = rotation_angle(base_from_moving.topLeftCorner<3, 3>()) * 180.0 / M_PI;
    } else {
      error = std::abs(sign * e.at("joint_angle_deg").get<double>() - s.at("joint_angle_deg").get<double>());
    }
    score->angle_errors_deg.emplace_back(file, error);
    score->max_angle_error_deg = std::max(score->max_angle_error_deg, error);
  }
}

}  // namespace

ProcessTolerances widened(const ProcessTolerances& t, double factor) {
  return {factor * t.axis_deg, factor * t.position_fraction, factor * t.angle_deg,
          1.0 - factor * (1.0 - t.label_accuracy)};
}

bool meets(const ProcessScore& s, const ProcessTolerances& t) {
  return s.has_axis && s.axis_error_deg <= t.axis_deg && s.position_error_fraction <= t.position_fraction &&
         s.max_displacement_error_fraction <= t.position_fraction && s.max_angle_error_deg <= t.angle_deg &&
         s.label_accuracy >= t.label_accuracy;
}

ProcessScore score_process_output(const std::string& scan_dir, const std::string& out_dir) {
  const json truth = read_json(fs::path(scan_dir) / "ground_truth.json");
  const json report = read_json(fs::path(out_dir) / "report.json");
  ProcessScore score;
  std::set<std::string> reported;
  for (const auto& file : report.at("input").at("scans")) reported.insert(file.get<std::string>());
  score_labels(truth, reported, scan_dir, out_dir, &score);

  const json& joint = report.at("joint");
  score.type = joint.at("type");
  score.true_type = truth.at("joint_type");
  score.prismatic = truth.at("joint_type") == "prismatic";
  score.has_axis = joint.contains("axis") && joint.at("axis").is_array();
  if (!score.has_axis) return score;
  const Eigen::Vector3d axis = vec(joint.at("axis")).normalized();
  const Eigen::Vector3d true_axis = vec(truth.at("axis_dir")).normalized();
  score_axis_line(truth, joint, axis, true_axis, &score);
  const double sign = (axis.dot(true_axis) > 0 ? 1.0 : -1.0) * (score.parts_swapped ? -1.0 : 1.0);
  score_joint_values(truth, report, reported, out_dir, axis, sign, &score);
  return score;
}

}  // namespace jointscan::sim
