// jointscan register SOURCE.ply TARGET.ply: rigid alignment of two scans (docs/cli.md#register).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <exception>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/core/parallel.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/io/json_eigen.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/registration/global_alignment.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/registration/robust_icp.hpp"

namespace jointscan::apps {
namespace {

using registration::RegistrationResult;

// A 4x4 row-major matrix as 16 whitespace-separated numbers ('#' starts a comment), which
// must be a rigid transform (orthonormal rotation, last row 0 0 0 1).
Eigen::Isometry3d read_transform(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(located(path, 0, "cannot open the --init transform"));
  std::vector<double> values;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    line = line.substr(0, line.find('#'));
    std::istringstream words(line);
    for (std::string word; words >> word;) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(word, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != word.size() || !std::isfinite(v))
        throw InputError(located(path, line_no, "'" + word + "' is not a finite number"));
      values.push_back(v);
    }
  }
  if (values.size() != 16)
    throw InputError(located(path, 0, "expected 16 numbers (a 4x4 row-major matrix), found " +
                                          std::to_string(values.size())));
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = values[4 * r + c];
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-6 ||
      (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw InputError(located(path, 0, "not a rigid transform (rotation part must be "
                                      "orthonormal with determinant +1, last row 0 0 0 1)"));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = project_to_rotation(R);
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

PointCloud read_scan(const std::string& path) {
  PlyReadStats stats;
  PlyReadOptions points_only;  // faces and range grids play no part in the alignment
  points_only.vertices_only = true;
  PointCloud cloud = read_ply(path, &stats, points_only);
  if (stats.dropped_nonfinite > 0)
    std::cerr << "jointscan register: warning: " << path << ": dropped "
              << stats.dropped_nonfinite << " NaN/inf points\n";
  if (cloud.size() < 10)
    throw InputError(located(path, 0, "has " + std::to_string(cloud.size()) +
                                          " valid points; registration needs at least 10"));
  return cloud;
}

// With --coarse auto and an --init guess, the global alignment runs only when the ICP from
// the guess does not converge or leaves less than this fraction of the source on the target
// surface. Correct
// alignments of the bunny's turntable neighbours (45 degrees apart) keep 0.36-0.83.
constexpr double kAcceptedInlierFraction = 0.3;

// Source points the ICP iterates on (the library's default is 4000): on the bunny pairs 2000
// give the same accuracy (median 0.075 deg from 5 deg starts, bench_registration) at two
// thirds of the ICP time; the final residuals still cover every point.
constexpr int kIterationPoints = 2000;

// ICP iterations a competing start gets before the best is chosen (the right one of the
// bunny pairs converges in 10-25).
constexpr int kScreeningIterations = 30;

// Keeps freed buffers in one heap for reuse (the source's k-d tree, freed after its noise
// estimate, becomes the ICP's normals and residuals) instead of unmapping them and having
// later ones faulted in page by page: a first touch costs ~15 us a page on our 2-core
// virtual machine, ~4 ms a megabyte. 260 fewer page faults and ~6 ms less CPU a bunny pair.
void keep_freed_memory_for_reuse() {
#ifdef __GLIBC__
  mallopt(M_ARENA_MAX, 1);  // both threads allocate from (and free to) the same heap
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

// What the command line asks for.
struct RegisterRequest {
  std::string source_path, target_path, init_path, coarse = "auto";
  bool json = false;
  registration::RegistrationOptions options;
};

// The command line -> a request; false when it only asked for --help.
bool parse_register_args(int argc, char** argv, RegisterRequest* request) {
  RegisterRequest& q = *request;
  std::string kernel = "cauchy", metric = "plane";
  q.options.max_iteration_points = kIterationPoints;
  // Only the pose, rmse and inlier_fraction are printed: the residuals of the iteration
  // points suffice (standard error of the fraction about 1%), and the full-resolution ones
  // would cost about 40% of the command's work (bunny pairs).
  q.options.residuals_of_all_points = false;
  cli::ArgParser args("register [options] SOURCE.ply TARGET.ply",
                      "Rigid alignment of two scans by robust (M-estimator) ICP, optionally "
                      "after a global feature-based alignment. The transform maps SOURCE "
                      "points into TARGET's frame.");
  args.positional("SOURCE.ply", "the scan to move", &q.source_path);
  args.positional("TARGET.ply", "the scan to align to", &q.target_path);
  args.option("--init", "FILE", "initial guess: 4x4 row-major matrix text (default identity)",
              &q.init_path);
  args.option("--coarse", "auto|on|off",
              "global FPFH+RANSAC alignment first: on, off, or auto (default) = also try it "
              "when there is no --init, or the ICP from --init does not converge or leaves "
              "under 30% of SOURCE on TARGET, and keep the result with most SOURCE points on "
              "TARGET",
              &q.coarse);
  args.option("--kernel", "NAME", "robust kernel: cauchy (default), huber, tukey, welsch",
              &kernel);
  args.option("--metric", "plane|point", "residual: point-to-plane (default) or point-to-point",
              &metric);
  args.option("--max-iterations", "N", "ICP iteration limit (default 100)",
              &q.options.max_iterations);
  args.option("--threads", "N", "threads (default 2)", &q.options.threads);
  args.flag("--json", "print one JSON object: transform, rmse, inlier_fraction, iterations, "
            "converged", &q.json);
  args.epilog(
      "rmse is the RMS distance of inlier source points to the target surface, in the units "
      "of the scans; inlier_fraction the share of source points within 3 sigma of it (both "
      "measured on the up to 2000 SOURCE points the ICP iterates on), sigma "
      "being the sensor noise estimated from both scans.");
  if (!args.parse(argc, argv)) return false;
  if (q.coarse != "auto" && q.coarse != "on" && q.coarse != "off")
    throw UsageError("--coarse: '" + q.coarse + "' is not auto, on or off");
  try {
    q.options.kernel = parse_robust_kernel(kernel);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--kernel: ") + e.what());
  }
  if (metric != "plane" && metric != "point")
    throw UsageError("--metric: '" + metric + "' is not plane or point");
  q.options.metric = metric == "plane" ? registration::ResidualMetric::point_to_plane
                                       : registration::ResidualMetric::point_to_point;
  if (q.options.max_iterations < 1) throw UsageError("--max-iterations must be at least 1");
  if (q.options.threads < 1) throw UsageError("--threads must be at least 1");
  return true;
}

// The two scans, read and prepared at once (with --threads > 1): the source and its noise
// (into request->options.source_noise_sigma) on one thread, the target and its k-d tree on
// the other. A source error is reported first.
struct Scans {
  PointCloud source;
  std::unique_ptr<registration::PreparedTarget> target;
};

Scans read_scans(RegisterRequest* request) {
  Scans scans;
  std::exception_ptr source_error, target_error;
  parallel_for(2, request->options.threads, [&](int side) {
    try {
      if (side == 0) {
        scans.source = read_scan(request->source_path);
        request->options.source_noise_sigma = registration::estimate_noise_sigma(scans.source.points, 12, 2000, 1);
      } else {
        registration::TargetOptions target_options;
        target_options.threads = 1;
        scans.target = std::make_unique<registration::PreparedTarget>(read_scan(request->target_path), target_options);
      }
    } catch (...) {
      (side == 0 ? source_error : target_error) = std::current_exception();
    }
  });
  if (source_error) std::rethrow_exception(source_error);
  if (target_error) std::rethrow_exception(target_error);
  return scans;
}

// The ICPs to choose from: from --init and/or from each distinct global pose. Starts that
// only compete (the global candidates, and the identity when there is no --init) are
// screened with a short ICP (screened[k]); only the winner then runs to convergence.
struct Candidates {
  std::vector<RegistrationResult> results;
  std::vector<bool> screened;
};

Candidates candidate_alignments(const RegisterRequest& q, const Eigen::Isometry3d& T_init, const Scans& scans,
                                const registration::RegistrationOptions& screening) {
  Candidates out;
  auto add = [&](const Eigen::Isometry3d& start, bool screen) {
    out.results.push_back(registration::register_robust(scans.source, *scans.target, start,
                                                        screen ? screening : q.options));
    out.screened.push_back(screen);
  };
  auto add_global = [&] {
    registration::GlobalAlignmentOptions global_options;
    global_options.threads = q.options.threads;
    PointCloud target_cloud;  // the prepared target took over the points read
    target_cloud.points = scans.target->points();
    const auto global = registration::align_globally(scans.source, target_cloud, global_options);
    if (!global.found)
      std::cerr << "jointscan register: warning: the global alignment found no pose\n";
    for (const Eigen::Isometry3d& start : global.candidates) add(start, true);
    return global.found;
  };
  if (q.coarse == "on") {
    if (!add_global()) add(T_init, false);
  } else if (q.coarse == "auto" && q.init_path.empty()) {
    add(T_init, true);
    add_global();
  } else {
    add(T_init, false);
    const RegistrationResult& from_init = out.results.front();
    if (q.coarse == "auto" &&
        (!from_init.converged || from_init.inlier_fraction < kAcceptedInlierFraction))
      add_global();
  }
  return out;
}

// The winner leaves most of SOURCE on TARGET, judged at one scale for all: the smallest
// final sigma among them (a wrong pose's ICP stops at a larger sigma, and its own inlier
// fraction, 3 of its sigmas wide, would flatter it). A screened winner then runs on to
// convergence.
RegistrationResult best_alignment(Candidates candidates, const RegisterRequest& q, const Scans& scans,
                                  const registration::RegistrationOptions& screening) {
  const std::vector<RegistrationResult>& results = candidates.results;
  double sigma = results.front().sigma;
  for (const auto& r : results) sigma = std::min(sigma, r.sigma);
  auto on_target = [&](const RegistrationResult& r) {
    return std::count_if(r.residuals.begin(), r.residuals.end(),
                         [&](double d) { return std::abs(d) < 3.0 * sigma; });
  };
  const std::size_t best = static_cast<std::size_t>(
      std::max_element(results.begin(), results.end(),
                       [&](const auto& a, const auto& b) { return on_target(a) < on_target(b); }) -
      results.begin());
  RegistrationResult result = std::move(candidates.results[best]);
  if (candidates.screened[best] && !result.converged && screening.max_iterations < q.options.max_iterations) {
    registration::RegistrationOptions rest = q.options;
    rest.max_iterations = q.options.max_iterations - result.iterations;
    const int done = result.iterations;
    result = registration::register_robust(scans.source, *scans.target, result.T_target_from_source, rest);
    result.iterations += done;
  }
  return result;
}

void print_alignment(const RegistrationResult& result, bool json) {
  const Eigen::Matrix4d M = result.T_target_from_source.matrix();
  if (json) {
    nlohmann::json out;
    out["transform"] = json_matrix(M);
    out["rmse"] = result.inlier_rmse;
    out["inlier_fraction"] = result.inlier_fraction;
    out["iterations"] = result.iterations;
    out["converged"] = result.converged;
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout.precision(9);
    std::cout << "transform (SOURCE -> TARGET, row-major):\n";
    for (int r = 0; r < 4; ++r)
      std::cout << M(r, 0) << " " << M(r, 1) << " " << M(r, 2) << " " << M(r, 3) << "\n";
    std::cout.precision(6);
    std::cout << "rmse " << result.inlier_rmse << "\ninlier_fraction " << result.inlier_fraction
              << "\niterations " << result.iterations << "\nconverged "
              << (result.converged ? "true" : "false") << "\n";
  }
}

}  // namespace

int run_register(int argc, char** argv) {
  keep_freed_memory_for_reuse();
  RegisterRequest request;
  if (!parse_register_args(argc, argv, &request)) return 0;
  const Eigen::Isometry3d T_init =
      request.init_path.empty() ? Eigen::Isometry3d::Identity() : read_transform(request.init_path);
  const Scans scans = read_scans(&request);
  registration::RegistrationOptions screening = request.options;
  screening.max_iterations = std::min(request.options.max_iterations, kScreeningIterations);
  Candidates candidates = candidate_alignments(request, T_init, scans, screening);
  print_alignment(best_alignment(std::move(candidates), request, scans, screening), request.json);
  return 0;
}

}  // namespace jointscan::apps
