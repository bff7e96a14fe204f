// jointscan montecarlo: the paper's simulation study (section 4.2; docs/cli.md#montecarlo).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/estimation/joint_models.hpp"
#include "jointscan/estimation/montecarlo.hpp"

namespace jointscan::apps {
namespace {

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) items.push_back(item);
  return items;
}

void print_csv(const std::vector<MonteCarloRow>& rows) {
  std::printf("method,range_deg,samples,param,mean,sd\n");
  for (const auto& r : rows)
    std::printf("%s,%g,%d,%s,%.6f,%.6f\n", r.method.c_str(), r.range_deg, r.samples,
                r.param.c_str(), r.mean, r.sd);
}

// One line per method and condition: mean (sd) of each parameter.
void print_table(const std::vector<MonteCarloRow>& rows) {
  const std::vector<std::string> params{"axis_A", "axis_B", "center_A", "center_B"};
  std::printf("%-10s %6s %6s  %-17s %-17s %-17s %-17s\n", "method", "range", "N",
              "axis_A [deg]", "axis_B [deg]", "center_A [mm]", "center_B [mm]");
  std::map<std::string, const MonteCarloRow*> cell;
  std::vector<std::string> order;
  for (const auto& r : rows) {
    char key[128];
    std::snprintf(key, sizeof key, "%s|%g|%d", r.method.c_str(), r.range_deg, r.samples);
    if (!cell.count(std::string(key) + "|axis_A")) order.push_back(key);
    cell[std::string(key) + "|" + r.param] = &r;
  }
  for (const auto& key : order) {
    const MonteCarloRow* any = cell.at(key + "|axis_A");
    std::printf("%-10s %6g %6d ", any->method.c_str(), any->range_deg, any->samples);
    for (const auto& p : params) {
      const auto it = cell.find(key + "|" + p);
      char text[64] = "-";
      if (it != cell.end())
        std::snprintf(text, sizeof text, any->method == "crlb" ? "%.3f (rms)" : "%.3f (%.3f)",
                      it->second->mean, it->second->sd);
      std::printf(" %-17s", text);
    }
    std::printf("\n");
  }
}


// Confusion matrix of the type selection: one line per simulated type and condition.
void print_classification(const std::vector<ClassificationRow>& rows, bool csv) {
  if (csv) {
    std::printf("joint,range_deg,samples");
    for (JointType t : kAllJointTypes) std::printf(",%s", joint_type_name(t));
    std::printf(",correct\n");
  } else {
    std::printf("%-12s %6s %6s ", "simulated", "range", "N");
    for (JointType t : kAllJointTypes) std::printf(" %11s", joint_type_name(t));
    std::printf("  correct\n");
  }
  for (const auto& r : rows) {
    const double correct = r.trials > 0 ? double(r.counts[static_cast<int>(r.simulated)]) / r.trials : 0.0;
    if (csv) {
      std::printf("%s,%g,%d", joint_type_name(r.simulated), r.range_deg, r.samples);
      for (int c : r.counts) std::printf(",%d", c);
      std::printf(",%.4f\n", correct);
    } else {
      std::printf("%-12s %6g %6d ", joint_type_name(r.simulated), r.range_deg, r.samples);
      for (int c : r.counts) std::printf(" %11d", c);
      std::printf("  %.1f%%\n", 100.0 * correct);
    }
  }
}

}  // namespace

int run_montecarlo(int argc, char** argv) {
  int trials = 1000, seed = 1, threads = 0;
  std::string methods_text = "paper,method_a,crlb", noise_text = "paper", joint_text = "revolute";
  double rot_noise_deg = -1, trans_noise = -1, center_offset = 0, outliers = 0, travel = 50;
  std::vector<double> ranges;
  std::vector<int> samples;
  bool csv = false, classify = false;
  cli::ArgParser parser("montecarlo [options]",
                        "The simulation study of the paper (section 4.2): mean and standard "
                        "deviation of the\nerrors of la, lb (deg) and ca, cb (mm) over random "
                        "trials, for rotation ranges\n45, 90, 180 deg x 50, 100, 200 poses.");
  parser.option("--trials", "N", "trials per condition (default 1000)", &trials);
  parser.option("--seed", "S", "random seed, a whole number >= 0 (default 1)", &seed);
  parser.option("--methods", "LIST",
                "comma-separated methods: paper, method_a, ml, crlb (default paper,method_a,crlb)",
                &methods_text);
  parser.option("--noise", "paper|gaussian",
                "the paper's uniform noise (default) or Gaussian noise (sigma per axis / coordinate)",
                &noise_text);
  parser.option("--rot-noise-deg", "S",
                "rotation noise: paper: max angle (default 5); gaussian: sigma per axis (default 1)",
                &rot_noise_deg);
  parser.option("--trans-noise", "T",
                "translation noise, mm: paper: max length (default 10); gaussian: sigma per "
                "coordinate (default 1)",
                &trans_noise);
  parser.option("--center-offset", "D",
                "true centers at distance D mm from each part's origin (default: the paper "
                "protocol's cube)",
                &center_offset);
  parser.option("--ranges", "LIST", "rotation ranges in degrees (default 45,90,180)", &ranges);
  parser.option("--samples", "LIST", "poses per sequence (default 50,100,200)", &samples);
  parser.option("--outliers", "F", "fraction of poses replaced by random poses (default 0)", &outliers);
  parser.option("--joint", "TYPE",
                "simulated joint: rigid, prismatic, revolute (default), helical, cylindrical, "
                "spherical, planar; a comma list or 'all' with --classify",
                &joint_text);
  parser.option("--travel", "L", "translation range of the other joint types, mm (default 50)", &travel);
  parser.flag("--classify", "print the confusion matrix of the joint-type selection instead", &classify);
  parser.option("--threads", "N", "worker threads (default: all cores); results do not depend on it",
                &threads);
  parser.flag("--csv", "print CSV: method,range_deg,samples,param,mean,sd", &csv);
  parser.epilog(std::string(kMonteCarloProtocolNotes) +
                "\n  Beyond the paper: gaussian noise R = exp(w) R, w ~ N(0, s^2 I), t += N(0, T^2 I);\n"
                "  --outliers: random poses (uniform rotation, translation in the sequences' box\n"
                "  grown by the center distance); ml = SE(3) maximum likelihood (joint_models.hpp);\n"
                "  crlb with gaussian noise: the full SE(3) model's bound (numeric Fisher\n"
                "  information) for axis and center rows, RMS over the trials, sd 0.");
  if (!parser.parse(argc, argv)) return 0;
  if (trials < 1) throw UsageError("--trials must be at least 1");
  if (seed < 0) throw UsageError("--seed must be >= 0");
  if (threads < 0) throw UsageError("--threads must be >= 0");
  if (!(outliers >= 0 && outliers < 1)) throw UsageError("--outliers must be in [0, 1)");
  if (!(center_offset >= 0)) throw UsageError("--center-offset must be >= 0");
  if (!(travel > 0)) throw UsageError("--travel must be > 0");

  MonteCarloProtocol protocol;
  protocol.trials = trials;
  protocol.seed = static_cast<std::uint64_t>(seed);
  if (noise_text == "gaussian") {
    protocol.noise_kind = MonteCarloProtocol::Noise::gaussian;
    if (rot_noise_deg >= 0) protocol.gaussian.rotation_rad = rot_noise_deg * M_PI / 180.0;
    if (trans_noise >= 0) protocol.gaussian.translation = trans_noise;
    if (!(protocol.gaussian.rotation_rad > 0 && protocol.gaussian.translation > 0))
      throw UsageError("gaussian noise needs --rot-noise-deg and --trans-noise > 0");
  } else if (noise_text == "paper") {
    if (rot_noise_deg >= 0) protocol.noise.max_rotation_deg = rot_noise_deg;
    if (trans_noise >= 0) protocol.noise.max_translation = trans_noise;
  } else {
    throw UsageError("--noise: '" + noise_text + "' is neither paper nor gaussian");
  }
  if (!ranges.empty()) protocol.ranges_deg = ranges;
  if (!samples.empty()) protocol.samples = samples;
  for (double r : protocol.ranges_deg)
    if (!(r > 0 && r <= 360)) throw UsageError("--ranges: each range must be in (0, 360]");
  for (int n : protocol.samples)
    if (n < 3) throw UsageError("--samples: each count must be at least 3");
  protocol.center_offset = center_offset;
  protocol.outlier_fraction = outliers;
  protocol.travel = travel;
  std::vector<JointType> joints;
  for (const auto& name : joint_text == "all" ? std::vector<std::string>{} : split_list(joint_text)) {
    JointType t;
    if (!parse_joint_type(name, &t)) throw UsageError("--joint: unknown joint type '" + name + "'");
    joints.push_back(t);
  }
  if (joint_text == "all") joints.assign(kAllJointTypes.begin(), kAllJointTypes.end());
  if (joints.empty()) throw UsageError("--joint: empty list");
  if (classify) {
    std::vector<ClassificationRow> rows;
    for (JointType t : joints) {
      protocol.joint = t;
      const auto r = run_classification(protocol, threads);
      rows.insert(rows.end(), r.begin(), r.end());
    }
    print_classification(rows, csv);
    return 0;
  }
  if (joints.size() != 1) throw UsageError("--joint: a list of types needs --classify");
  protocol.joint = joints.front();

  auto builtin = builtin_montecarlo_methods();
  const auto beyond = ml_montecarlo_methods(protocol);
  builtin.insert(builtin.end(), beyond.begin(), beyond.end());
  const bool gaussian = protocol.noise_kind == MonteCarloProtocol::Noise::gaussian;
  std::vector<MonteCarloMethod> chosen;
  bool paper_crlb = false;
  const auto names = split_list(methods_text);
  if (names.empty()) throw UsageError("--methods: empty list");
  for (const auto& name : names) {
    if (name == "crlb" && !gaussian) {
      paper_crlb = true;  // the rotation-only bound of docs/estimator.md#error-bound, closed form
      continue;
    }
    bool found = false;
    for (const auto& m : builtin)
      if (m.name == name) {
        chosen.push_back(m);
        found = true;
      }
    if (!found) throw UsageError("--methods: unknown method '" + name + "' (paper, method_a, ml, crlb)");
  }
  auto rows = run_montecarlo(protocol, chosen, threads);
  if (paper_crlb) {
    const auto bound = crlb_rows(protocol);
    rows.insert(rows.end(), bound.begin(), bound.end());
  }
  if (csv)
    print_csv(rows);
  else
    print_table(rows);
  return 0;
}

}  // namespace jointscan::apps
