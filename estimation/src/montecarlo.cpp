#include "jointscan/estimation/montecarlo.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "jointscan/core/parallel.hpp"
#include "jointscan/estimation/crlb.hpp"
#include "jointscan/estimation/joint_simulation.hpp"
#include "jointscan/estimation/model_selection.hpp"
#include "jointscan/estimation/paper_estimator.hpp"

namespace jointscan {

const char* const kMonteCarloProtocolNotes =
    "Protocol (paper section 4.2; choices the paper leaves open are marked *):\n"
    "  1. random joint: la, lb uniform on the unit sphere; * centers ca, cb uniform in the\n"
    "     cube [-10, 10]^3 mm around each part's origin (part frames near the joint);\n"
    "  2. * N joint angles drawn independently, uniformly from [phi0, phi0 + range], phi0\n"
    "     uniform in [0, 360) deg; noise-free poses R_i = R(lb, phi_i) R0, t_i = cb - R_i ca;\n"
    "  3. noise: t_i += dt, |dt| uniform in [0, 10] mm, random direction; R_i = R(l, dtheta) R_i,\n"
    "     dtheta uniform in [0, 5] deg about a random axis l;\n"
    "  4. estimate; 5. errors: axis = angle between estimated and true axis lines (deg);\n"
    "     * center = distance from the estimated center to the true axis line in the same\n"
    "     part's frame (mm), since any point of the axis is a valid center.\n"
    "  Every trial has its own seed derived from (--seed, range, N, trial): results do not\n"
    "  depend on the number of threads. crlb = the axis error bound (docs/estimator.md) as an RMS,\n"
    "  sqrt(2 sigma^2 / (N (1 - Rbar^2))), sigma^2 = (5 deg)^2 / 9, Rbar = sin(T/2) / (T/2).";

namespace {

constexpr double kDegToRad = M_PI / 180.0;
const char* const kParams[4] = {"axis_A", "axis_B", "center_A", "center_B"};

std::vector<double> joint_angles(const MonteCarloProtocol& protocol, double range_rad,
                                 int samples, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double phi0 = 2.0 * M_PI * unit(rng);
  std::vector<double> angles(samples);
  for (int k = 0; k < samples; ++k) {
    const double fraction = protocol.spread == MonteCarloProtocol::AngleSpread::even
                                ? (samples > 1 ? double(k) / (samples - 1) : 0.0)
                                : unit(rng);
    angles[k] = phi0 + fraction * range_rad;
  }
  return angles;
}

}  // namespace

SimulatedTrial simulate_trial(const MonteCarloProtocol& protocol, double range_deg, int samples,
                              int trial) {
  std::seed_seq seq{static_cast<std::uint32_t>(protocol.seed),
                    static_cast<std::uint32_t>(protocol.seed >> 32),
                    static_cast<std::uint32_t>(std::llround(range_deg * 1000.0)),
                    static_cast<std::uint32_t>(samples), static_cast<std::uint32_t>(trial)};
  std::mt19937_64 rng(seq);
  SimulatedTrial t;
  const bool gaussian = protocol.noise_kind == MonteCarloProtocol::Noise::gaussian;
  if (protocol.joint != JointType::revolute) {
    JointSimulation sim;
    sim.type = protocol.joint;
    sim.samples = samples;
    sim.range_deg = range_deg;
    sim.travel = protocol.travel;
    sim.center_offset = protocol.center_offset > 0 ? protocol.center_offset : protocol.center_extent;
    sim.gaussian_noise = gaussian;
    sim.gaussian = protocol.gaussian;
    sim.paper_noise = protocol.noise;
    sim.outlier_fraction = protocol.outlier_fraction;
    SimulatedJoint s = simulate_joint(sim, rng);
    t.truth = s.frame;
    t.angles_rad = std::move(s.angles_rad);
    t.poses = std::move(s.poses);
    t.outlier = std::move(s.outlier);
    return t;
  }
  t.truth = random_revolute_joint(rng, protocol.center_extent);
  if (protocol.center_offset > 0) {
    t.truth.center_a = protocol.center_offset * random_unit_vector(rng);
    t.truth.center_b = protocol.center_offset * random_unit_vector(rng);
  }
  t.angles_rad = joint_angles(protocol, range_deg * kDegToRad, samples, rng);
  t.poses = revolute_poses(t.truth, t.angles_rad);
  for (auto& p : t.poses)
    p = gaussian ? add_gaussian_pose_noise(p, protocol.gaussian, rng) : add_pose_noise(p, protocol.noise, rng);
  t.outlier.assign(t.poses.size(), false);
  if (protocol.outlier_fraction > 0) {
    // Random poses: uniform rotation, translation uniform in the box of the true translations
    // grown by the center distance (as joint_simulation.hpp).
    Eigen::Vector3d lo = t.poses.front().t, hi = lo;
    for (const auto& p : t.poses) lo = lo.cwiseMin(p.t), hi = hi.cwiseMax(p.t);
    const double grow = std::max(protocol.center_offset, protocol.center_extent);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (std::size_t i = 0; i < t.poses.size(); ++i) {
      if (unit(rng) >= protocol.outlier_fraction) continue;
      t.outlier[i] = true;
      t.poses[i].R = Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized().toRotationMatrix();
      for (int c = 0; c < 3; ++c) t.poses[i].t[c] = lo[c] - grow + (hi[c] - lo[c] + 2 * grow) * unit(rng);
    }
  }
  return t;
}

std::vector<MonteCarloMethod> builtin_montecarlo_methods() {
  using Method = PaperEstimatorOptions::AxisMethod;
  auto with = [](Method m) {
    return [m](const std::vector<RigidPose>& poses) {
      PaperEstimatorOptions options;
      options.axis_method = m;
      return estimate_revolute(poses, options).joint;
    };
  };
  return {{"paper", with(Method::closed_form), {}}, {"method_a", with(Method::method_a), {}}};
}

std::vector<MonteCarloMethod> ml_montecarlo_methods(const MonteCarloProtocol& protocol) {
  std::vector<MonteCarloMethod> methods;
  methods.push_back({"ml",
                     [](const std::vector<RigidPose>& poses) {
                       const JointFit f = fit_joint(JointType::revolute, poses);
                       return RevoluteJoint{f.axis_a, f.axis_b, f.center_a, f.center_b};
                     },
                     {}});
  if (protocol.noise_kind == MonteCarloProtocol::Noise::gaussian) {
    const NoiseLevel noise = protocol.gaussian;
    methods.push_back({"crlb", {}, [noise](const SimulatedTrial& t) {
                         const RevoluteBound b = revolute_crlb_se3(t.truth, t.angles_rad, noise);
                         return std::vector<double>{b.axis_a_deg, b.axis_b_deg, b.center_a, b.center_b};
                       }});
  }
  return methods;
}

std::vector<double> joint_errors(const RevoluteJoint& e, const RevoluteJoint& truth) {
  return {line_angle_deg(e.axis_a, truth.axis_a), line_angle_deg(e.axis_b, truth.axis_b),
          distance_to_line(e.center_a, truth.center_a, truth.axis_a),
          distance_to_line(e.center_b, truth.center_b, truth.axis_b)};
}

std::vector<MonteCarloRow> run_montecarlo(const MonteCarloProtocol& protocol,
                                          const std::vector<MonteCarloMethod>& methods,
                                          int threads) {
  struct Condition {
    double range_deg;
    int samples;
  };
  std::vector<Condition> conditions;
  for (double r : protocol.ranges_deg)
    for (int n : protocol.samples) conditions.push_back({r, n});
  const int trials = std::max(0, protocol.trials);
  const std::size_t n_jobs = conditions.size() * trials;
  const std::size_t n_methods = methods.size();
  // errors[(job * n_methods + method) * 4 + param]; each job writes only its own slots.
  std::vector<double> errors(n_jobs * n_methods * 4, 0.0);
  parallel_for(static_cast<int>(n_jobs), threads, [&](int job) {
    const Condition& c = conditions[job / trials];
    const SimulatedTrial t = simulate_trial(protocol, c.range_deg, c.samples, job % trials);
    for (std::size_t m = 0; m < n_methods; ++m) {
      const auto err = methods[m].bound ? methods[m].bound(t) : joint_errors(methods[m].estimate(t.poses), t.truth);
      std::copy(err.begin(), err.end(), errors.begin() + (job * n_methods + m) * 4);
    }
  });

  std::vector<MonteCarloRow> rows;
  for (std::size_t m = 0; m < n_methods; ++m)
    for (std::size_t ci = 0; ci < conditions.size(); ++ci)
      for (int p = 0; p < 4; ++p) {
        double sum = 0, sum2 = 0;
        for (int tr = 0; tr < trials; ++tr) {
          const double v = errors[((ci * trials + tr) * n_methods + m) * 4 + p];
          sum += v;
          sum2 += v * v;
        }
        MonteCarloRow row{methods[m].name, conditions[ci].range_deg, conditions[ci].samples,
                          kParams[p], 0.0, 0.0};
        if (methods[m].bound) {
          if (trials > 0) row.mean = std::sqrt(sum2 / trials);  // RMS of the per-trial bounds
        } else {
          if (trials > 0) row.mean = sum / trials;
          if (trials > 1) row.sd = std::sqrt(std::max(0.0, (sum2 - sum * row.mean) / (trials - 1)));
        }
        rows.push_back(row);
      }
  return rows;
}

std::vector<MonteCarloRow> crlb_rows(const MonteCarloProtocol& protocol) {
  const double max_rot = protocol.noise.max_rotation_deg * kDegToRad;
  const double sigma2 = max_rot * max_rot / 9.0;
  std::vector<MonteCarloRow> rows;
  for (double r : protocol.ranges_deg)
    for (int n : protocol.samples) {
      const double half = 0.5 * r * kDegToRad;
      const double rbar = half > 0 ? std::sin(half) / half : 1.0;
      const double spread = 1.0 - rbar * rbar;
      const double rms_deg =
          spread > 0 && n > 0 ? std::sqrt(2.0 * sigma2 / (n * spread)) / kDegToRad : 90.0;
      for (const char* param : {"axis_A", "axis_B"})
        rows.push_back({"crlb", r, n, param, std::min(90.0, rms_deg), 0.0});
    }
  return rows;
}

std::vector<ClassificationRow> run_classification(const MonteCarloProtocol& protocol, int threads) {
  std::vector<ClassificationRow> rows;
  for (double r : protocol.ranges_deg)
    for (int n : protocol.samples) rows.push_back({protocol.joint, r, n, {}, std::max(0, protocol.trials)});
  const int trials = std::max(0, protocol.trials);
  const std::size_t n_jobs = rows.size() * trials;
  std::vector<int> selected(n_jobs, 0);  // each job writes its own slot
  JointSelectionOptions selection_options;
  selection_options.threads = 1;  // the trials already run in parallel
  parallel_for(static_cast<int>(n_jobs), threads, [&](int job) {
    const ClassificationRow& c = rows[job / trials];
    const SimulatedTrial t = simulate_trial(protocol, c.range_deg, c.samples, job % trials);
    selected[job] = static_cast<int>(select_joint_type(t.poses, selection_options).best().type);
  });
  for (std::size_t job = 0; job < n_jobs; ++job) ++rows[job / trials].counts[selected[job]];
  return rows;
}

}  // namespace jointscan
