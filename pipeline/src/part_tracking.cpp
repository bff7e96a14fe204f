#include "part_tracking.hpp"

#include <algorithm>
#include <cmath>

#include "jointscan/core/parallel.hpp"
#include "part_alignment.hpp"

namespace jointscan::pipeline {

using segmentation::kBase;
using segmentation::kMoving;
using segmentation::ScanLabels;

std::vector<PointCloud> part_subsamples(const std::vector<Scan>& scans, const ScanLabels& labels, std::int32_t part) {
  std::vector<PointCloud> parts;
  for (std::size_t i = 0; i < scans.size(); ++i)
    parts.push_back(subsample(part_points(scans[i].cloud, labels[i], part), kRegistrationPoints));
  return parts;
}

PointCloud leave_one_out_model(const std::vector<PointCloud>& parts,
                               const std::vector<Eigen::Isometry3d>& T_ref_from_scan, int i) {
  PointCloud model;
  for (std::size_t j = 0; j < parts.size(); ++j)
    if (static_cast<int>(j) != i) append_points(model, parts[j], T_ref_from_scan[j]);
  return model;
}

TrackedPart track_moving_part(const std::vector<Scan>& scans, const ScanLabels& labels, int r,
                            const std::vector<Eigen::Isometry3d>& T_ref_from_base, double spacing,
                            double match_distance, int threads, const Progress& progress,
                            std::vector<Eigen::Isometry3d>* T_ref_from_moving_out,
                            std::vector<std::string>* warnings) {
  std::vector<Eigen::Isometry3d>& T_ref_from_moving = *T_ref_from_moving_out;
  const int n = static_cast<int>(scans.size());
  PointCloud model = subsample(part_points(scans[r].cloud, labels[r], kMoving), kRegistrationPoints);
  T_ref_from_moving[r] = Eigen::Isometry3d::Identity();
  const std::vector<Eigen::Isometry3d> first_turns =
      contact_turns(subsample(part_points(scans[r].cloud, labels[r], kBase), 4 * kRegistrationPoints),
                    model, 3.0 * spacing);
  std::vector<char> found(n, 0);
  found[r] = 1;
  std::string not_found;
  int not_found_count = 0;
  for (int i : outward_order(n, r)) {
    progress.scan("track", i, n, scans[i].file);
    const PointCloud moving =
        subsample(part_points(scans[i].cloud, labels[i], kMoving), kRegistrationPoints);
    // Starts: no joint motion, the neighbour's joint motion, and the neighbour's extrapolated
    // by its own step (even angle steps). D = T_ref_from_moving * T_ref_from_base^-1.
    const int nb = kept_towards_reference(i, r, found);
    const Eigen::Isometry3d D_nb = T_ref_from_moving[nb] * T_ref_from_base[nb].inverse();
    std::vector<Eigen::Isometry3d> starts{T_ref_from_base[i], D_nb * T_ref_from_base[i]};
    if (nb != r) {
      const int nb2 = kept_towards_reference(nb, r, found);
      const Eigen::Isometry3d D_nb2 = T_ref_from_moving[nb2] * T_ref_from_base[nb2].inverse();
      starts.push_back(D_nb * D_nb2.inverse() * D_nb * T_ref_from_base[i]);
    } else {
      for (const auto& G : first_turns) starts.push_back(G * T_ref_from_base[i]);
    }
    Fit fit;
    if (moving.size() >= kMinScanPoints) {
      const PreparedTarget target(model, target_options(1));
      fit = best_registration(moving, scans[i].noise, target, starts, match_distance, {}, threads);
    }
    if (fit.score < kMinOverlapFraction) {
      not_found += (not_found.empty() ? "" : ", ") + scans[i].file + " (" +
                   fmt(100 * std::max(0.0, fit.score), 0) + "% of " + std::to_string(moving.size()) + ")";
      ++not_found_count;
      continue;
    }
    found[i] = 1;
    T_ref_from_moving[i] = fit.T_target_from_source;
    append_points(model, moving, T_ref_from_moving[i]);
  }
  if (not_found_count >= kMaxOutlierPoseFraction * n)
    return {found, "the moving part was not found in " + std::to_string(not_found_count) + " of " + std::to_string(n) +
           " scans, " + not_found + " of their moving points on the other scans' moving part: they show a "
           "side of it that the others do not (e.g. a door seen from its inside once opened past the sensor's "
           "line of sight), or the segmentation failed there"};
  if (!not_found.empty())
    warnings->push_back("the moving part was not found in " + not_found +
                        " of their moving points on the other scans' moving part; left to the joint estimate");
  return {found, ""};
}

void refine_part_poses(const std::vector<Scan>& scans, const ScanLabels& labels, std::int32_t part,
                       int r, int threads, double match_distance,
                       std::vector<Eigen::Isometry3d>* T_ref_from_scan) {
  const int n = static_cast<int>(scans.size());
  const std::vector<PointCloud> parts = part_subsamples(scans, labels, part);
  std::vector<Eigen::Isometry3d> refined = *T_ref_from_scan;
  parallel_for(n, threads, [&](int i) {
    if (parts[i].size() < kMinScanPoints) return;
    const PointCloud model = leave_one_out_model(parts, *T_ref_from_scan, i);
    if (model.size() < kMinScanPoints) return;
    const PreparedTarget target(model, target_options(1));
    refined[i] = best_registration(parts[i], scans[i].noise, target, {(*T_ref_from_scan)[i]}, match_distance)
                     .T_target_from_source;
  });
  const Eigen::Isometry3d gauge = refined[r].inverse();
  for (int i = 0; i < n; ++i) (*T_ref_from_scan)[i] = gauge * refined[i];
}

PartFit part_fit(const std::vector<Scan>& scans, const ScanLabels& labels, std::int32_t part,
                 const std::vector<Eigen::Isometry3d>& T_ref_from_scan, double match_distance, int threads) {
  const int n = static_cast<int>(scans.size());
  const std::vector<PointCloud> parts = part_subsamples(scans, labels, part);
  PartFit fit{std::vector<double>(n, 0.0), std::vector<double>(n, 0.0)};
  parallel_for(n, threads, [&](int i) {
    const PointCloud model = leave_one_out_model(parts, T_ref_from_scan, i);
    if (parts[i].size() == 0 || model.size() < kMinScanPoints) return;
    const PreparedTarget target(model, target_options(1));
    const SurfaceFit on_model = surface_fit(parts[i], model, target, T_ref_from_scan[i], match_distance);
    fit.rms[i] = on_model.rms;
    fit.overlap[i] = on_model.overlap;
  });
  return fit;
}

FitCheck fit_check(const PartFit& base, const PartFit& moving, const std::vector<std::size_t>& base_points,
                   const std::vector<std::size_t>& moving_points, const std::vector<int>& order, double max_rms,
                   double min_overlap) {
  FitCheck check;
  for (const PartFit* fit : {&base, &moving})
    for (int i : order)
      if (fit->rms[i] > max_rms && fit->rms[i] > check.worst_rms) check = {i, fit == &base, fit->rms[i], false};
  if (check.worst_scan >= 0) return check;
  for (int i : order)
    for (const auto& [fit, points] : {std::pair{&base, &base_points}, std::pair{&moving, &moving_points}})
      if ((*points)[i] >= kMinScanPoints && fit->overlap[i] < min_overlap) return {i, fit == &base, fit->rms[i], true};
  return check;
}

}  // namespace jointscan::pipeline
