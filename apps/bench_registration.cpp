// Registration benchmark on the real Stanford bunny scans (JOINTSCAN_SHARED_DATA_DIR/stanford-bunny):
// our robust ICP (library and the whole `jointscan register` command) against PCL's
// IterativeClosestPoint and IterativeClosestPointWithNormals, on the same pairs from the same
// starts; plus the global alignment from the identity, an articulated case, random outliers
// and the PLY reading speed. Prints one table per experiment (the registration's acceptance
// figures: docs/testing.md#benchmarks).
//
// usage: bench_registration [--data DIR] [--seeds N] [--pcl-seeds N] [--pcl-distance K]
//          [--skip-pcl] [--verbose]
//          [--kernel K] [--point-to-point] [--points N] [--pairs "bun270.ply>bun180.ply,..."]
//          [--only NAME,...]
//   NAME: ply, perturbed, outliers, identity, articulated
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jointscan/core/rotation.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/registration/robust_icp.hpp"

namespace {

using namespace jointscan;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double max_of(const std::vector<double>& v) {
  return v.empty() ? 0 : *std::max_element(v.begin(), v.end());
}

// bun.conf: p_common = R(q)^T p + t (data README), so T_common_from_scan = [R^T, t].
std::map<std::string, Eigen::Isometry3d> read_conf(const std::string& path) {
  std::map<std::string, Eigen::Isometry3d> poses;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string kind, file;
    double tx, ty, tz, qx, qy, qz, qw;
    if (!(words >> kind >> file >> tx >> ty >> tz >> qx >> qy >> qz >> qw) || kind != "bmesh")
      continue;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix().transpose();
    T.translation() = Eigen::Vector3d(tx, ty, tz);
    poses[file] = T;
  }
  return poses;
}

struct Pair {
  std::string source, target;  // file names, e.g. bun045.ply -> bun000.ply
};

// 270->180 (views 90 degrees apart, a grazing overlap) has one point-to-plane optimum,
// 0.36-0.45 deg from bun.conf for every seed, kernel, subset size, target normal k (6-48),
// noise floor (1-4x), cutoff, and with grazing or edge points left out. It fits the overlap
// to the noise: RMS residual 0.075 mm there (as on the other pairs), 0.227 mm at bun.conf.
// bun.conf is a compromise of all ten scans: a pose graph of our ICP on the other 21
// overlapping pairs puts 270->180 0.22 deg from bun.conf and 0.47 deg from this optimum, and
// a 0.1% depth scale error of the scans changes that by 0.05-0.12 deg. PCL's ICPWithNormals
// (6-spacing correspondences) lands 0.23 deg from bun.conf by fitting the overlap worse
// (0.146 mm RMS): a fit of this pair alone does not meet 0.3 deg against bun.conf.

const std::vector<Pair> kPairs = {{"bun045.ply", "bun000.ply"},
                                  {"bun000.ply", "bun315.ply"},
                                  {"bun090.ply", "bun045.ply"},
                                  {"bun315.ply", "bun270.ply"},
                                  {"bun270.ply", "bun180.ply"}};

struct Errors {
  double rotation_deg, translation;
};

Errors pose_error(const Eigen::Isometry3d& T, const Eigen::Isometry3d& T_ref) {
  return {rotation_angle(T.rotation() * T_ref.rotation().transpose()) * 180.0 / M_PI,
          (T.translation() - T_ref.translation()).norm()};
}

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  Eigen::Vector3d v;
  do v = Eigen::Vector3d(g(rng), g(rng), g(rng));
  while (v.norm() < 1e-9);
  return v.normalized();
}

Eigen::Vector3d centroid(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  return c / static_cast<double>(points.size());
}

// The reference pose perturbed by `angle_deg` about a random axis through the source's
// centroid (in the target frame) and by `shift` in a random direction.
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& T_ref, const Eigen::Vector3d& c_target,
                            double angle_deg, double shift, std::mt19937& rng) {
  const Eigen::Vector3d axis = random_unit(rng);
  const Eigen::Vector3d dir = random_unit(rng);
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = rotation_about(axis, angle_deg * M_PI / 180.0);
  D.translation() = c_target - D.linear() * c_target + shift * dir;
  return D * T_ref;
}

// ------------------------------------------------------------------------------- PCL side

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3d>& points) {
  auto c = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : points) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return c;
}

pcl::PointCloud<pcl::PointNormal>::Ptr with_normals(const pcl::PointCloud<pcl::PointXYZ>::Ptr& c) {
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> est(2);
  est.setInputCloud(c);
  est.setKSearch(12);
  pcl::PointCloud<pcl::Normal> normals;
  est.compute(normals);
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (std::size_t i = 0; i < c->size(); ++i) {
    pcl::PointNormal p;
    p.x = (*c)[i].x, p.y = (*c)[i].y, p.z = (*c)[i].z;
    p.normal_x = normals[i].normal_x, p.normal_y = normals[i].normal_y,
    p.normal_z = normals[i].normal_z;
    if (std::isfinite(p.normal_x)) out->push_back(p);
  }
  return out;
}

// PCL's settings: all points of both scans (no subsampling), normals from
// NormalEstimationOMP with k = 12 on 2 threads (as ours), correspondences up to `max_distance`
// (30 point spacings by default, the largest initial displacement of a point; --pcl-distance
// K sets K spacings: 6 makes PCL's ICPWithNormals far more accurate on these partial scans,
// 0.14 instead of 0.9 deg median, at about the same time), at most 100 iterations, stop
// when a step moves less than 1e-10 squared (0.01 mm; PCL's default rotation criterion,
// cos > 0.99999, about 0.26 deg) or the mean squared error changes by less than PCL's
// relative default 1e-5 or 1e-12 absolute. PCL runs in this process (no start-up, files
// already read), ours as a whole command.
template <typename Icp, typename CloudPtr>
Eigen::Isometry3d run_pcl(Icp& icp, const CloudPtr& src, const CloudPtr& tgt,
                          const Eigen::Isometry3d& T0, double max_distance) {
  icp.setInputSource(src);
  icp.setInputTarget(tgt);
  icp.setMaxCorrespondenceDistance(max_distance);
  icp.setMaximumIterations(100);
  icp.setTransformationEpsilon(1e-10);
  icp.setEuclideanFitnessEpsilon(1e-12);
  typename std::remove_reference_t<decltype(*src)> aligned;
  icp.align(aligned, T0.matrix().cast<float>());
  Eigen::Isometry3d T;
  T.matrix() = icp.getFinalTransformation().template cast<double>();
  return T;
}

// ---------------------------------------------------------------------------- experiments

struct Method {
  explicit Method(std::string n) : name(std::move(n)) {}
  std::string name;
  std::vector<double> rot, trans, time;
  void add(const Errors& e, double t) {
    rot.push_back(e.rotation_deg);
    trans.push_back(e.translation);
    time.push_back(t);
  }
  void print(double length_unit_mm) const {
    std::printf("  %-34s rot median %.4f max %.4f deg | trans median %.4f max %.4f mm | time "
                "median %.3f s (n=%zu)\n",
                name.c_str(), median(rot), max_of(rot), median(trans) * length_unit_mm,
                max_of(trans) * length_unit_mm, median(time), rot.size());
  }
};

struct Data {
  std::string dir;
  std::map<std::string, PointCloud> scans;
  std::map<std::string, Eigen::Isometry3d> T_common_from;
  Eigen::Isometry3d T_target_from_source(const Pair& p) const {
    return T_common_from.at(p.target).inverse() * T_common_from.at(p.source);
  }
};

std::string write_init(const Eigen::Isometry3d& T, const std::string& path) {
  std::ofstream out(path);
  out.precision(17);
  for (int r = 0; r < 4; ++r)
    out << T.matrix()(r, 0) << " " << T.matrix()(r, 1) << " " << T.matrix()(r, 2) << " "
        << T.matrix()(r, 3) << "\n";
  return path;
}

// Runs the jointscan executable; returns the JSON transform and the wall time.
bool run_cli(const std::string& args, Eigen::Isometry3d* T, double* wall) {
  const std::string out = (std::filesystem::temp_directory_path() / "bench_reg_out.json").string();
  const std::string cmd = std::string("\"") + JOINTSCAN_EXE + "\" register " + args + " --json >" +
                          out + " 2>/dev/null";
  const auto t0 = Clock::now();
  const int status = std::system(cmd.c_str());
  *wall = seconds_since(t0);
  if (status != 0) return false;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T->matrix()(r, c) = j["transform"][r][c].get<double>();
  return true;
}

bool verbose = false;
int pcl_seeds = 1 << 30;  // --pcl-seeds N: PCL on the first N seeds of each pair only
double pcl_distance_spacings = 30;  // --pcl-distance K: PCL's max correspondence distance
std::string pair_filter;  // --pairs "bun270.ply>bun180.ply,..." (default all)
registration::RegistrationOptions our_options;  // --kernel, --metric, --points

void bench_perturbed(const Data& d, int seeds, bool pcl, double outlier_ratio) {
  std::printf("\n== %s: from the reference pose perturbed by 5 deg and 5 mm, %d seeds per pair%s\n",
              outlier_ratio > 0 ? "outliers" : "perturbed", seeds,
              outlier_ratio > 0 ? ", 30% uniform random outliers added to the source" : "");
  Method ours{"ours (library: prepare + register)"}, cli{"ours (jointscan register, wall)"},
      icp{"PCL IterativeClosestPoint"}, icpn_total{"PCL ICPWithNormals (+ normals)"},
      icpn{"PCL ICPWithNormals (ICP alone)"};
  std::vector<double> cli_with_pcl;  // CLI wall times of the runs PCL also did
  const double mm = 1000.0;  // the bunny is in metres
  const std::string tmp = std::filesystem::temp_directory_path().string();
  for (const Pair& pair : kPairs) {
    if (pair_filter.find(pair.source + ">" + pair.target) == std::string::npos && !pair_filter.empty()) continue;
    PointCloud source = d.scans.at(pair.source);
    const PointCloud& target = d.scans.at(pair.target);
    const Eigen::Isometry3d T_ref = d.T_target_from_source(pair);
    const double spacing = registration::estimate_point_spacing(target.points);
    std::string source_path = d.dir + "/" + pair.source;
    if (outlier_ratio > 0) {
      Eigen::Vector3d lo = source.points[0], hi = lo;
      for (const auto& p : source.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      std::mt19937 rng(7);
      std::uniform_real_distribution<double> u(0, 1);
      const std::size_t n = static_cast<std::size_t>(outlier_ratio * source.size());
      for (std::size_t i = 0; i < n; ++i)
        source.points.emplace_back(lo.x() + u(rng) * (hi.x() - lo.x()),
                                   lo.y() + u(rng) * (hi.y() - lo.y()),
                                   lo.z() + u(rng) * (hi.z() - lo.z()));
      source_path = tmp + "/bench_reg_outliers.ply";
      write_ply(source_path, source);
    }
    const auto src_pcl = to_pcl(source.points), tgt_pcl = to_pcl(target.points);
    const Eigen::Vector3d c = T_ref * centroid(source.points);
    for (int s = 0; s < seeds; ++s) {
      std::mt19937 rng(1000 * s + 17);
      const Eigen::Isometry3d T0 = perturbed(T_ref, c, 5.0, 0.005, rng);
      auto t0 = Clock::now();
      const auto r = registration::register_robust(source, target, T0, our_options);
      ours.add(pose_error(r.T_target_from_source, T_ref), seconds_since(t0));
      if (verbose && s == 0) {  // the same measures at the reference pose itself
        registration::RegistrationOptions evaluate = our_options;
        evaluate.max_iterations = 0;
        const auto at_ref = registration::register_robust(source, target, T_ref, evaluate);
        std::printf("   at the reference pose: inliers %.3f, rmse %.4f mm\n",
                    at_ref.inlier_fraction, at_ref.inlier_rmse * mm);
      }
      if (verbose)
        std::printf("   seed %d: ours rot %.4f deg trans %.4f mm, %d iterations%s, sigma %.4f mm, "
                    "inliers %.3f, rmse %.4f mm, %.3f s\n",
                    s, ours.rot.back(), ours.trans.back() * mm, r.iterations,
                    r.converged ? "" : " (not converged)", r.sigma * mm, r.inlier_fraction,
                    r.inlier_rmse * mm, ours.time.back());
      Eigen::Isometry3d T_cli;
      double wall;
      const std::string init = write_init(T0, tmp + "/bench_reg_init.txt");
      if (run_cli("\"" + source_path + "\" \"" + d.dir + "/" + pair.target + "\" --init " + init,
                  &T_cli, &wall))
        cli.add(pose_error(T_cli, T_ref), wall);
      if (!pcl || s >= pcl_seeds) continue;
      cli_with_pcl.push_back(cli.time.back());
      // Correspondences up to the largest initial displacement of a point (~5 mm + 5 deg:
      // 30 spacings = 15 mm on the bunny) unless --pcl-distance says otherwise.
      const double max_distance = pcl_distance_spacings * spacing;
      t0 = Clock::now();
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> a;
      const Eigen::Isometry3d Ta = run_pcl(a, src_pcl, tgt_pcl, T0, max_distance);
      icp.add(pose_error(Ta, T_ref), seconds_since(t0));
      t0 = Clock::now();
      const auto src_n = with_normals(src_pcl), tgt_n = with_normals(tgt_pcl);
      const double t_normals = seconds_since(t0);
      t0 = Clock::now();
      pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> b;
      const Eigen::Isometry3d Tb = run_pcl(b, src_n, tgt_n, T0, max_distance);
      const double t_icp = seconds_since(t0);
      icpn.add(pose_error(Tb, T_ref), t_icp);
      icpn_total.add(pose_error(Tb, T_ref), t_icp + t_normals);
    }
    std::printf(" %s -> %s done\n", pair.source.c_str(), pair.target.c_str());
    std::fflush(stdout);
  }
  for (const Method* m : {&ours, &cli, &icp, &icpn, &icpn_total})
    if (!m->rot.empty()) m->print(mm);
  if (!icpn.time.empty())
    std::printf("  speed (runs with PCL only): jointscan register wall / PCL ICPWithNormals: %.3f "
                "(ICP alone), %.3f (with its normals)\n",
                median(cli_with_pcl) / median(icpn.time),
                median(cli_with_pcl) / median(icpn_total.time));
}

void bench_identity(const Data& d) {
  std::printf("\n== identity: jointscan register --coarse auto from the identity\n");
  for (const Pair& pair : kPairs) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    double wall = 0;
    const bool ok = run_cli("\"" + d.dir + "/" + pair.source + "\" \"" + d.dir + "/" + pair.target +
                                "\" --coarse auto",
                            &T, &wall);
    const Errors e = pose_error(T, d.T_target_from_source(pair));
    const Errors e0 = pose_error(Eigen::Isometry3d::Identity(), d.T_target_from_source(pair));
    std::printf("  %s -> %s: start %.1f deg off; %s rot error %.4f deg, trans %.4f mm, %.2f s\n",
                pair.source.c_str(), pair.target.c_str(), e0.rotation_deg, ok ? "" : "FAILED",
                e.rotation_deg, e.translation * 1000, wall);
  }
}

// Turns the points of `cloud` beyond a plane across its longest extent, at the 1/3 or 2/3
// quantile (`high_end`: the third at the high end), by `angle_deg` about a hinge line in that
// plane. Returns which points moved.
std::vector<bool> turn_a_third(PointCloud* cloud, double angle_deg, bool high_end) {
  const Eigen::Vector3d c = centroid(cloud->points);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud->points) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d cut_normal = (high_end ? 1.0 : -1.0) * eig.eigenvectors().col(2);
  const Eigen::Vector3d hinge_dir = eig.eigenvectors().col(1);
  std::vector<double> along;
  for (const auto& p : cloud->points) along.push_back((p - c).dot(cut_normal));
  std::vector<double> sorted = along;
  const std::size_t k = 2 * sorted.size() / 3;
  std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
  const double cut = sorted[k];
  const Eigen::Vector3d hinge_point = c + cut * cut_normal;
  const Eigen::Matrix3d R = rotation_about(hinge_dir, angle_deg * M_PI / 180.0);
  std::vector<bool> moved(cloud->size(), false);
  for (std::size_t i = 0; i < cloud->size(); ++i)
    if (along[i] > cut) {
      cloud->points[i] = hinge_point + R * (cloud->points[i] - hinge_point);
      moved[i] = true;
    }
  return moved;
}

// Source points within 3 target point spacings of the target at T: the overlap.
std::vector<bool> overlapping(const PointCloud& source, const registration::PreparedTarget& target,
                              const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3d> moved;
  for (const auto& p : source.points) moved.push_back(T * p);
  std::vector<int> index;
  std::vector<double> d2;
  target.nearest(moved, &index, &d2, 2);
  const double limit = 3 * target.point_spacing();
  std::vector<bool> on(source.size());
  for (std::size_t i = 0; i < source.size(); ++i) on[i] = d2[i] <= limit * limit;
  return on;
}

// Articulated cases with a truth independent of the registration:
//  - same view: the even-indexed points of a scan, a third of them turned, onto the scan's
//    odd-indexed points (disjoint samples of one surface): the truth is exactly the identity;
//  - neighbouring views that overlap well (045->000, 000->315, 315->270; the pairwise ICP
//    agrees with bun.conf to < 0.1 deg there): the truth is bun.conf. The turned third is
//    the end of the source holding less of the overlap (else the pair alone cannot tell
//    which part is the base).
// From 5 deg / 5 mm perturbed starts: the base part's pose error and the share of the turned
// points weighted below 0.5.
void bench_articulated(const Data& d, int seeds) {
  std::printf("\n== articulated: a third of the source turned about a hinge, from 5 deg / 5 mm "
              "perturbed starts, %d seeds per case\n", seeds);
  struct Case {
    std::string source, target;
    bool same_view;
  };
  const std::vector<Case> cases = {{"bun000.ply", "bun000.ply", true},
                                   {"bun045.ply", "bun045.ply", true},
                                   {"bun315.ply", "bun315.ply", true},
                                   {"bun045.ply", "bun000.ply", false},
                                   {"bun000.ply", "bun315.ply", false},
                                   {"bun315.ply", "bun270.ply", false}};
  for (const double angle : {10.0, 20.0, 30.0, 40.0}) {
    std::vector<double> rot, trans, low_weight;
    for (const Case& k : cases) {
      PointCloud source, target;
      Eigen::Isometry3d T_ref = Eigen::Isometry3d::Identity();
      if (k.same_view) {
        const PointCloud& scan = d.scans.at(k.source);
        for (std::size_t i = 0; i < scan.size(); ++i)
          (i % 2 ? target : source).points.push_back(scan.points[i]);
      } else {
        source = d.scans.at(k.source);
        target = d.scans.at(k.target);
        T_ref = d.T_target_from_source({k.source, k.target});
      }
      const registration::PreparedTarget prepared(target);
      bool high_end = true;
      if (!k.same_view) {  // turn the end with less of the overlap
        const std::vector<bool> on = overlapping(source, prepared, T_ref);
        PointCloud a = source, b = source;
        const std::vector<bool> high = turn_a_third(&a, angle, true);
        const std::vector<bool> low = turn_a_third(&b, angle, false);
        std::size_t on_high = 0, on_low = 0;
        for (std::size_t i = 0; i < on.size(); ++i) on_high += on[i] && high[i], on_low += on[i] && low[i];
        high_end = on_high <= on_low;
      }
      const std::vector<bool> moved = turn_a_third(&source, angle, high_end);
      const Eigen::Vector3d c_target = T_ref * centroid(source.points);
      for (int s = 0; s < seeds; ++s) {
        std::mt19937 rng(1000 * s + 17);
        const auto r = registration::register_robust(
            source, prepared, perturbed(T_ref, c_target, 5.0, 0.005, rng), our_options);
        const Errors e = pose_error(r.T_target_from_source, T_ref);
        rot.push_back(e.rotation_deg);
        trans.push_back(e.translation);
        std::size_t n_moved = 0, n_low = 0;
        for (std::size_t i = 0; i < source.size(); ++i)
          if (moved[i]) ++n_moved, n_low += r.weights[i] < 0.5;
        low_weight.push_back(static_cast<double>(n_low) / n_moved);
        if (verbose)
          std::printf("   %s -> %s%s seed %d: base rot %.4f deg, trans %.4f mm, turned points "
                      "weighted < 0.5: %.1f%%\n",
                      k.source.c_str(), k.target.c_str(), k.same_view ? " (same view)" : "", s,
                      e.rotation_deg, e.translation * 1000, 100 * low_weight.back());
      }
    }
    std::printf("  hinge %4.0f deg: base rot median %.4f max %.4f deg, trans median %.4f max "
                "%.4f mm; turned points weighted < 0.5: median %.1f%%, min %.1f%%\n",
                angle, median(rot), max_of(rot), median(trans) * 1000, max_of(trans) * 1000,
                100 * median(low_weight),
                100 * *std::min_element(low_weight.begin(), low_weight.end()));
  }
}

void bench_ply() {
  std::printf("\n== ply: read speed\n");
  PointCloud c;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 2000000; ++i) {
    c.points.emplace_back(u(rng), u(rng), u(rng));
    c.normals.push_back(c.points.back().normalized());
  }
  const std::string tmp = std::filesystem::temp_directory_path().string();
  for (const auto& [enc, name] : {std::pair{PlyEncoding::binary_little_endian, "binary LE"},
                                  std::pair{PlyEncoding::binary_big_endian, "binary BE"},
                                  std::pair{PlyEncoding::ascii, "ascii"}}) {
    const std::string path = tmp + "/bench_reg_speed.ply";
    write_ply(path, c, enc);
    std::vector<double> times;  // 3 reads: the first also pays the heap's first growth
    std::size_t n = 0;
    for (int k = 0; k < 3; ++k) {
      const auto t0 = Clock::now();
      n = read_ply(path).size();
      times.push_back(seconds_since(t0));
    }
    const double t = median(times);
    std::printf("  %-10s %zu vertices (xyz double, normals float): median of 3 reads %.3f s = "
                "%.1f M vertices/s (slowest %.1f M/s)\n",
                name, n, t, n / t / 1e6, n / max_of(times) / 1e6);
    std::filesystem::remove(path);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = std::string(JOINTSCAN_SHARED_DATA_DIR) + "/stanford-bunny";
  int seeds = 10;
  bool pcl = true;
  std::string only = "ply,perturbed,outliers,identity,articulated";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc) dir = argv[++i];
    else if (a == "--seeds" && i + 1 < argc) seeds = std::atoi(argv[++i]);
    else if (a == "--skip-pcl") pcl = false;
    else if (a == "--verbose") verbose = true;
    else if (a == "--pcl-seeds" && i + 1 < argc) pcl_seeds = std::atoi(argv[++i]);
    else if (a == "--pcl-distance" && i + 1 < argc) pcl_distance_spacings = std::atof(argv[++i]);
    else if (a == "--kernel" && i + 1 < argc) our_options.kernel = parse_robust_kernel(argv[++i]);
    else if (a == "--point-to-point") our_options.metric = registration::ResidualMetric::point_to_point;
    else if (a == "--points" && i + 1 < argc) our_options.max_iteration_points = std::atoi(argv[++i]);
    else if (a == "--pairs" && i + 1 < argc) pair_filter = argv[++i];
    else if (a == "--only" && i + 1 < argc) only = argv[++i];
    else {
      std::cerr << "usage: bench_registration [--data DIR] [--seeds N] [--skip-pcl] [--verbose] "
                   "[--only ply,perturbed,outliers,identity,articulated]\n";
      return 2;
    }
  }
  auto wanted = [&](const std::string& name) { return ("," + only + ",").find("," + name + ",") != std::string::npos; };
  if (wanted("ply")) bench_ply();
  Data d;
  d.dir = dir;
  if (!std::filesystem::exists(dir + "/bun.conf")) {
    std::cerr << "bench_registration: no " << dir << "/bun.conf; skipping the bunny experiments\n";
    return 0;
  }
  d.T_common_from = read_conf(dir + "/bun.conf");
  for (const Pair& p : kPairs)
    for (const std::string& f : {p.source, p.target})
      if (!d.scans.count(f)) d.scans[f] = read_ply(dir + "/" + f);
  if (wanted("perturbed")) bench_perturbed(d, seeds, pcl, 0.0);
  if (wanted("outliers")) bench_perturbed(d, std::max(1, seeds / 2), false, 0.3);
  if (wanted("identity")) bench_identity(d);
  if (wanted("articulated")) bench_articulated(d, std::max(1, seeds / 2));
  return 0;
}
