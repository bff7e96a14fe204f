#include "articulated_placement.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "jointscan/registration/prepared_target.hpp"
#include "jointscan/core/parallel.hpp"
#include "jointscan/segmentation/view_depth_map.hpp"
#include "part_alignment.hpp"
#include "part_tracking.hpp"

namespace jointscan::pipeline {

namespace {

using segmentation::kBase;
using segmentation::kMoving;

// The grid: joint values within kJointSpanDeg of the current one in kJointStepDeg steps (a step
// moves a point 0.5 m from the axis by 9 mm, within a match distance), base shifts of 1 to
// kShiftSteps match distances either way along each direction.
constexpr double kJointSpanDeg = 10.0, kJointStepDeg = 1.0;
constexpr int kShiftSteps = 4;
// Points scored per scan and per model: the score is a fraction, a thousand points resolve it
// to about 3%.
constexpr std::size_t kScoredPoints = 1000;
// A placement replaces the current one only when it scores this much more: the grid's
// neighbours of the current placement score within noise of it, and a scan that followed them
// would carry the others along over the sweeps.
constexpr double kMinGain = 0.02;
// The weight of each model's seen-through fraction against the fraction of points explained.
constexpr double kSeenThroughWeight = 0.5;

// The joint value of M = T_ref_from_moving T_ref_from_base^-1: its whole turn, signed by the
// axis. (refine_with_joint starts from the rotation vector's component along the axis instead;
// the two differ for a turn off the axis, as an off-joint scan's is.)
double joint_value(const ScrewJoint& joint, const Eigen::Isometry3d& M) {
  const Eigen::AngleAxisd turn(M.linear());
  return turn.angle() * (turn.axis().dot(joint.axis) >= 0 ? 1.0 : -1.0);
}

// The eigenvectors of sum n n^T over the normals of `points` under T (reference frame).
Eigen::Matrix3d principal_normal_directions(const PointCloud& points, const Eigen::Isometry3d& T) {
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  for (const auto& n : points.normals) {
    const Eigen::Vector3d m = T.linear() * n;
    information += m * m.transpose();
  }
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(information).eigenvectors();
}

// The fraction of model points (reference frame) that T_scan_from_ref puts where the scan saw
// through them to something behind.
double seen_through(const std::vector<Eigen::Vector3d>& model, const Eigen::Isometry3d& T_scan_from_ref,
                    const segmentation::ViewDepthMap& view, double tolerance) {
  if (model.empty()) return 0.0;
  std::size_t through = 0;
  for (const auto& q : model)
    through += view.classify(T_scan_from_ref * q, tolerance) == segmentation::Visibility::free_space;
  return static_cast<double>(through) / model.size();
}

// What a scan is placed against: the other scans' points of each part, for nearest points and,
// subsampled, for the free-space test; the scan's own view for that test.
struct PlacementModels {
  const PreparedTarget& base;
  const PreparedTarget& moving;
  const std::vector<Eigen::Vector3d>& base_check;
  const std::vector<Eigen::Vector3d>& moving_check;
  const segmentation::ViewDepthMap& view;
};

struct Placement {
  Eigen::Isometry3d T_ref_from_base = Eigen::Isometry3d::Identity();
  double phi = 0;
  double score = -1;
};

// The joint values searched for a scan: within span_deg of phi (radians) in kJointStepDeg steps.
struct JointValueRange {
  double phi = 0;
  double span_deg = kJointSpanDeg;
  bool whole_range = false;  // the range of the other scans' joint values (a lost scan's)
};

// The best joint value within the range for base pose B, by the score of the header.
Placement best_joint_value(const PointCloud& points, const PlacementModels& models, const ScrewJoint& joint,
                           const Eigen::Isometry3d& B, const JointValueRange& range, double match_distance) {
  const std::vector<std::uint8_t> on_base = points_on(points, models.base, B, match_distance);
  const PointCloud rest = points_where(points, [&](std::size_t k) { return !on_base[k]; });  // left to the moving part
  const double base_count = static_cast<double>(points.size() - rest.size());
  const double base_through = seen_through(models.base_check, B.inverse(), models.view, match_distance);
  const int steps = static_cast<int>(std::lround(range.span_deg / kJointStepDeg));
  Placement best;
  for (int j = 0; j <= 2 * steps; ++j) {  // 0, +1, -1, +2, ... steps: ties go to the nearest
    const double phi_j = range.phi + (j + 1) / 2 * (j % 2 ? 1 : -1) * kJointStepDeg * M_PI / 180.0;
    const Eigen::Isometry3d M = screw_motion(joint, phi_j) * B;
    double count = base_count;
    count += count_set(points_on(rest, models.moving, M, match_distance));
    const double through = base_through + seen_through(models.moving_check, M.inverse(), models.view, match_distance);
    const double score = count / points.size() - kSeenThroughWeight * through;
    if (score > best.score) best = {B, phi_j, score};
  }
  return best;
}

// The joint value range of each scan's search: about its own joint value; for a lost scan (in
// the first sweep) over the range of the others' and kJointSpanDeg beyond, about its middle.
std::vector<JointValueRange> search_ranges(const ScrewJoint& joint, const std::vector<char>& lost,
                                           const std::vector<Eigen::Isometry3d>& base,
                                           const std::vector<Eigen::Isometry3d>& moving, bool first_sweep) {
  const std::size_t n = base.size();
  std::vector<JointValueRange> ranges(n);
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 0; i < n; ++i) {
    ranges[i].phi = joint_value(joint, moving[i] * base[i].inverse());
    if (!lost[i]) lo = std::min(lo, ranges[i].phi), hi = std::max(hi, ranges[i].phi);
  }
  if (!first_sweep || !(lo <= hi)) return ranges;
  for (std::size_t i = 0; i < n; ++i)
    if (lost[i]) ranges[i] = {0.5 * (lo + hi), 0.5 * (hi - lo) * 180.0 / M_PI + kJointSpanDeg, true};
  return ranges;
}

}  // namespace

int place_under_joint(const std::vector<Scan>& scans, const segmentation::ScanLabels& labels, int reference,
                      const ScrewJoint& joint, const std::vector<char>& off_joint, const std::vector<char>& lost,
                      double match_distance,
                      int threads, int sweeps, std::vector<Eigen::Isometry3d>* T_ref_from_base,
                      std::vector<Eigen::Isometry3d>* T_ref_from_moving) {
  if (joint.family != ScrewFamily::revolute) return 0;
  const int n = static_cast<int>(scans.size());
  std::vector<Eigen::Isometry3d>& base = *T_ref_from_base;
  std::vector<Eigen::Isometry3d>& moving = *T_ref_from_moving;
  int changed = 0;
  for (int i = 0; i < n; ++i)
    if (off_joint[i]) {
      moving[i] = screw_motion(joint, joint_value(joint, moving[i] * base[i].inverse())) * base[i];
      ++changed;
    }
  const std::vector<PointCloud> base_parts = part_subsamples(scans, labels, kBase);
  const std::vector<PointCloud> moving_parts = part_subsamples(scans, labels, kMoving);
  std::vector<PointCloud> scored(n);  // each scan's points scored, and what it saw (pose-free: once)
  std::vector<segmentation::ViewDepthMap> views;
  for (int i = 0; i < n; ++i) {
    scored[i] = subsample(scans[i].cloud, kScoredPoints);
    views.emplace_back(scans[i].cloud.points, scans[i].spacing);
  }
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    int moved = 0;
    const std::vector<JointValueRange> ranges = search_ranges(joint, lost, base, moving, sweep == 0);
    for (int i = 0; i < n; ++i) {  // each scan against the others' latest placements
      const PointCloud base_model = leave_one_out_model(base_parts, base, i);
      const PointCloud moving_model = leave_one_out_model(moving_parts, moving, i);
      if (base_model.size() < kMinScanPoints || moving_model.size() < kMinScanPoints) continue;
      const PreparedTarget base_target(base_model, target_options(1)), moving_target(moving_model, target_options(1));
      const std::vector<Eigen::Vector3d> base_check = subsample(base_model, kScoredPoints).points;
      const std::vector<Eigen::Vector3d> moving_check = subsample(moving_model, kScoredPoints).points;
      const PlacementModels models{base_target, moving_target, base_check, moving_check, views[i]};
      std::vector<Eigen::Isometry3d> hypotheses{base[i]};
      const Eigen::Matrix3d directions = principal_normal_directions(scored[i], base[i]);
      for (int d = 0; d < 3; ++d)
        for (int k = 1; k <= kShiftSteps; ++k)
          for (int sign : {1, -1})
            hypotheses.push_back(Eigen::Translation3d(sign * k * match_distance * directions.col(d)) * base[i]);
      std::vector<Placement> placements(hypotheses.size());
      parallel_for(static_cast<int>(hypotheses.size()), threads, [&](int h) {
        placements[h] = best_joint_value(scored[i], models, joint, hypotheses[h], ranges[i], match_distance);
      });
      // The placement to beat: the best about the current joint value with the current base
      // pose, or for a scan searched over the whole range its current placement itself (the
      // refinement may have put its part right where the tracking did not find it).
      const Placement current =
          ranges[i].whole_range
              ? best_joint_value(scored[i], models, joint, base[i], {ranges[i].phi, 0.0}, match_distance)
              : placements[0];
      Placement best = current;
      for (const auto& p : placements)
        if (p.score > best.score) best = p;
      if (best.score < current.score + kMinGain) continue;
      base[i] = best.T_ref_from_base;
      moving[i] = screw_motion(joint, best.phi) * best.T_ref_from_base;
      ++moved;
    }
    changed += moved;
    if (moved == 0) break;
  }
  // Back into the reference's frame, each part's gauge its pose in the reference scan.
  const Eigen::Isometry3d base_gauge = base[reference].inverse(), moving_gauge = moving[reference].inverse();
  for (int i = 0; i < n; ++i) {
    base[i] = base_gauge * base[i];
    moving[i] = moving_gauge * moving[i];
  }
  return changed;
}

}  // namespace jointscan::pipeline
