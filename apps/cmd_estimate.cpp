// jointscan estimate POSES_FILE: joint type and parameters from relative poses (docs/cli.md#estimate).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/estimation/model_selection.hpp"
#include "jointscan/estimation/paper_estimator.hpp"
#include "jointscan/estimation/pose_io.hpp"
#include "jointscan/io/json_eigen.hpp"

namespace jointscan::apps {
namespace {

nlohmann::json estimate_json(const RevoluteEstimate& e, const PoseFile& file) {
  const auto& poses = file.poses;
  std::vector<double> angles, rot_res, trans_res;
  for (const auto& f : e.poses) {
    angles.push_back(f.angle_deg);
    rot_res.push_back(f.rotation_residual_deg);
    trans_res.push_back(f.translation_residual);
  }
  const auto& u = e.uncertainty;
  const auto& d = e.diagnostics;
  nlohmann::json j;
  j["type"] = "revolute";
  j["axis_A"] = json_vector(e.joint.axis_a);
  j["axis_B"] = json_vector(e.joint.axis_b);
  j["center_A"] = json_vector(e.joint.center_a);
  j["center_B"] = json_vector(e.joint.center_b);
  j["angles_deg"] = angles;
  j["angle_range_deg"] = d.angle_range_deg;
  j["rms_rotation_deg"] = e.rms_rotation_deg;
  j["rms_translation"] = e.rms_translation;
  // Infinite (undetermined) values print as null.
  j["uncertainty"] = {{"axis_deg", u.axis_deg},
                      {"center_A", u.center_a},
                      {"center_B", u.center_b},
                      {"rotation_noise_deg", u.rotation_noise_deg},
                      {"translation_noise", u.translation_noise},
                      {"method",
                       "axis: the bound sqrt(2 sigma^2 / (N (1 - Rbar^2))) with noise and angle spread from the "
                       "residuals; "
                       "centers: first-order propagation of the translation residual noise "
                       "through (11), distance from the true axis line"}};
  const double mean_cost = e.poses.empty() ? 0.0
                          : axis_cost(poses, {e.joint.axis_a, e.joint.axis_b}) / e.poses.size();
  j["models"] = nlohmann::json::array(
      {{{"type", "revolute"},
        {"score", mean_cost},
        {"score_kind", "mean cost (9), 1 - lb^T R_i la (lower is better)"}}});
  j["rotation_residuals_deg"] = rot_res;
  j["translation_residuals"] = trans_res;
  j["center_null_direction"] = std::vector<double>(e.center_null_direction.data(),
                                                   e.center_null_direction.data() + 6);
  j["diagnostics"] = {{"num_poses", d.num_poses},
                      {"format", pose_format_name(file.format)},
                      {"singular_values", json_vector(d.singular_values)},
                      {"singular_value_gap", d.singular_value_gap}};
  j["warnings"] = d.warnings;
  return j;
}

constexpr double kRadToDeg = 180.0 / M_PI;

bool has_axis(JointType t) { return t != JointType::rigid && t != JointType::spherical; }
bool has_center(JointType t) {
  return t == JointType::revolute || t == JointType::helical || t == JointType::cylindrical ||
         t == JointType::spherical;
}

// The selected joint over the paper's keys (docs/file-formats.md#estimate-json): type, parameters
// of the winner (meaning of axis_* / center_* per type: joint_models.hpp), its angles, residuals,
// outliers, uncertainty, and every candidate with its score under `models`. The paper's estimate stays under "paper".
void apply_selection(nlohmann::json& j, const JointSelection& sel) {
  const JointFit& w = sel.best();
  nlohmann::json paper = {{"axis_A", j["axis_A"]}, {"axis_B", j["axis_B"]}, {"center_A", j["center_A"]},
                          {"center_B", j["center_B"]}, {"uncertainty", j["uncertainty"]},
                          {"center_null_direction", j["center_null_direction"]}};
  j.erase("center_null_direction");
  j["paper"] = paper;
  j["type"] = joint_type_name(w.type);
  const nlohmann::json null;
  j["axis_A"] = has_axis(w.type) ? json_vector(w.axis_a) : null;
  j["axis_B"] = has_axis(w.type) ? json_vector(w.axis_b) : null;
  j["center_A"] = json_vector(w.center_a);
  j["center_B"] = json_vector(w.center_b);
  if (w.type == JointType::rigid || w.type == JointType::prismatic) {
    nlohmann::json R = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) R.push_back({w.rest.R(r, 0), w.rest.R(r, 1), w.rest.R(r, 2)});
    j["rotation_B_from_A"] = R;
  }
  if (w.type == JointType::helical) j["pitch_per_turn"] = w.pitch * 2 * M_PI;
  if (!w.displacements.empty()) j["displacements"] = w.displacements;
  std::vector<double> angles, rot, trans;
  for (double a : w.angles_rad) angles.push_back(a * kRadToDeg);
  double sum_r = 0, sum_t = 0;
  int inliers = 0;
  std::vector<int> outliers;
  for (std::size_t i = 0; i < w.outlier.size(); ++i) {
    rot.push_back(w.rotation_residual_rad[i] * kRadToDeg);
    trans.push_back(w.translation_residual[i]);
    if (w.outlier[i]) {
      outliers.push_back(static_cast<int>(i));
      continue;
    }
    sum_r += rot.back() * rot.back(), sum_t += trans.back() * trans.back(), ++inliers;
  }
  j["angles_deg"] = angles;
  j["angle_range_deg"] = angles.empty() ? 0.0 : circular_range_deg(angles);
  j["rms_rotation_deg"] = inliers ? std::sqrt(sum_r / inliers) : 0.0;  // over the inliers
  j["rms_translation"] = inliers ? std::sqrt(sum_t / inliers) : 0.0;
  j["rotation_residuals_deg"] = rot;
  j["translation_residuals"] = trans;
  j["outliers"] = outliers;  // 0-based pose indices (input order)
  const auto& u = w.uncertainty;
  j["uncertainty"] = {{"axis_deg", u.axis_a_deg},
                      {"axis_A_deg", u.axis_a_deg},
                      {"axis_B_deg", u.axis_b_deg},
                      {"center_A", u.center_a},
                      {"center_B", u.center_b},
                      {"rotation_noise_deg", w.noise.rotation_rad * kRadToDeg},
                      {"translation_noise", w.noise.translation},
                      {"method",
                       "1-sigma from the covariance of the SE(3) maximum-likelihood fit (inverse "
                       "Fisher information, joint angles marginalised): RMS angle of each axis, RMS "
                       "perpendicular displacement of the axis at each center; zero for types "
                       "without an axis"}};
  // Every candidate as scored at the shared noise (model_selection.hpp).
  nlohmann::json models = nlohmann::json::array();
  for (std::size_t k = 0; k < sel.candidates.size(); ++k) {
    const JointFit& c = sel.candidates[k];
    models.push_back({{"type", joint_type_name(c.type)},
                      {"score", c.bic},
                      {"score_kind", "BIC = sum_i min(s_i, 6 ln 6N) + k ln 6N (lower is better)"},
                      {"chi2", c.chi2},
                      {"num_parameters", c.num_parameters},
                      {"num_outliers", c.num_outliers},
                      {"rejected", static_cast<bool>(sel.rejected[k])},
                      {"relative_misfit", std::isfinite(sel.relative_misfit[k]) ? nlohmann::json(sel.relative_misfit[k])
                                                                                : nlohmann::json()}});
  }
  j["models"] = models;
  j["selection"] = {{"lowest_score", joint_type_name(sel.candidates[sel.bic_winner].type)},
                    {"rule",
                     "lowest BIC among the types not rejected (rejected: a type containing it "
                     "gave a noise estimate that a maximal type's residuals reject as too large, "
                     "so it does not hold the motion), unless its extra freedoms are not "
                     "significant at 3 sigma against a nested type, or a type with fewer "
                     "parameters leaves a misfit (relative_misfit) of at most 5% of the motion"}};
}

void print_text(const nlohmann::json& j, const std::string& path) {
  const auto vec = [](const nlohmann::json& v) {
    if (v.is_null()) return std::string("-");
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
    return std::string(buf);
  };
  const auto& u = j["uncertainty"];
  std::printf("%s joint from %zu poses (%s), %zu outlier poses\n", j["type"].get<std::string>().c_str(),
              j["rotation_residuals_deg"].size(), path.c_str(), j["outliers"].size());
  std::printf("  axis   A: %s   B: %s   +- %.3g / %.3g deg\n", vec(j["axis_A"]).c_str(), vec(j["axis_B"]).c_str(),
              u["axis_A_deg"].get<double>(), u["axis_B_deg"].get<double>());
  std::printf("  center A: %s   +- %.3g\n", vec(j["center_A"]).c_str(), u["center_A"].get<double>());
  std::printf("  center B: %s   +- %.3g\n", vec(j["center_B"]).c_str(), u["center_B"].get<double>());
  std::printf("  joint-angle range %.3f deg; rms inlier residuals: rotation %.4g deg, translation %.4g\n",
              j["angle_range_deg"].get<double>(), j["rms_rotation_deg"].get<double>(),
              j["rms_translation"].get<double>());
  std::printf("  noise: rotation %.4g deg per axis, translation %.4g per coordinate\n",
              u["rotation_noise_deg"].get<double>(), u["translation_noise"].get<double>());
  std::printf("  candidates (BIC, lower is better):");
  for (const auto& m : j["models"]) std::printf(" %s %.1f", m["type"].get<std::string>().c_str(), m["score"].get<double>());
  std::printf("\n");
  const std::string lowest = j["selection"]["lowest_score"];
  if (lowest != j["type"])
    std::printf("  selected %s over the lowest score (%s): %s\n", j["type"].get<std::string>().c_str(), lowest.c_str(),
                j["selection"]["rule"].get<std::string>().c_str());
}

}  // namespace

int run_estimate(int argc, char** argv) {
  std::string path, format_name = "auto";
  std::vector<double> reference;
  bool json = false;
  cli::ArgParser parser(
      "estimate [options] POSES_FILE",
      "Joint type and parameters (axis and center in both parts' frames, joint angles,\n"
      "residuals, outlier poses, 1-sigma uncertainties) from a sequence of poses of part A seen\n"
      "from part B: every joint type (rigid, prismatic, revolute, helical, cylindrical,\n"
      "spherical, planar) is fitted by SE(3) maximum likelihood from the paper's closed form\n"
      "(cost (9), centers by (11)) and the type is selected by BIC. For prismatic the direction\n"
      "is in axis_A/axis_B, for planar the plane normal. Fewer than 3 poses: the paper's estimate\n"
      "alone, exit 1 when they do not determine an axis.");
  parser.positional("POSES_FILE", "one pose per line (B_from_A: p_B = R p_A + t)", &path);
  parser.option("--format", "F",
                "auto (default), xyzq (x y z qx qy qz qw, extra columns ignored), tum (timestamp "
                "x y z qx qy qz qw), csv (header naming tx,ty,tz,qx,qy,qz,qw). auto: a comma "
                "-> csv, 8 columns -> tum, else xyzq",
                &format_name);
  parser.option("--reference-point", "X,Y,Z",
                "point in B's frame: center_B is the axis point nearest it (default: the mean "
                "position of A's origin in B, i.e. the mean of the translations)",
                &reference);
  double rot_noise_deg = 0, trans_noise = 0;
  parser.option("--rot-noise-deg", "S",
                "known rotation noise per axis (deg); with --trans-noise replaces the estimate",
                &rot_noise_deg);
  parser.option("--trans-noise", "T", "known translation noise per coordinate (input units)", &trans_noise);
  parser.flag("--json", "print one JSON object", &json);
  if (!parser.parse(argc, argv)) return 0;
  const PoseFormat format = parse_pose_format(format_name);
  PaperEstimatorOptions options;
  if (!reference.empty()) {
    if (reference.size() != 3) throw UsageError("--reference-point needs three numbers X,Y,Z");
    options.reference_point_b = Eigen::Vector3d(reference[0], reference[1], reference[2]);
  }

  const PoseFile file = read_pose_file(path, format);
  const RevoluteEstimate e = estimate_revolute(file.poses, options);
  if (file.poses.size() < 3) {
    // Too few poses to choose a type: the paper's revolute estimate alone.
    for (const auto& w : e.diagnostics.warnings) std::cerr << "jointscan estimate: warning: " << w << "\n";
    std::cerr << "jointscan estimate: warning: fewer than 3 poses: no joint-type selection, the paper's revolute estimate\n";
    if (!e.diagnostics.axis_determined)
      throw NoResultError(path + ": " + (e.diagnostics.warnings.empty() ? std::string("degenerate motion")
                                                                        : e.diagnostics.warnings.front()));
    std::cout << estimate_json(e, file).dump(2) << "\n";
    return 0;
  }
  JointSelectionOptions selection_options;
  if (rot_noise_deg > 0 && trans_noise > 0)
    selection_options.noise = NoiseLevel{rot_noise_deg / kRadToDeg, trans_noise};
  else if (rot_noise_deg != 0 || trans_noise != 0)
    throw UsageError("--rot-noise-deg and --trans-noise go together, both > 0");
  JointSelection selection = select_joint_type(file.poses, selection_options);
  JointFit& best = selection.selected;
  if (options.reference_point_b && has_center(best.type) && best.type != JointType::spherical) {
    const double slide = best.axis_b.dot(*options.reference_point_b - best.center_b);
    best.center_a += slide * best.axis_a;
    best.center_b += slide * best.axis_b;
  }
  if (has_axis(best.type) && best.type != JointType::prismatic && best.type != JointType::planar)
    for (const auto& w : e.diagnostics.warnings) std::cerr << "jointscan estimate: warning: " << w << "\n";
  nlohmann::json j = estimate_json(e, file);
  apply_selection(j, selection);
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    print_text(j, path);
  }
  return 0;
}

}  // namespace jointscan::apps
