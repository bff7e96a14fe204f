#include "jointscan/pipeline/process.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>

#include "jointscan/core/errors.hpp"
#include "jointscan/pipeline/joint_estimate.hpp"
#include "jointscan/pipeline/joint_refinement.hpp"
#include "jointscan/pipeline/mesh.hpp"
#include "jointscan/pipeline/output_folder.hpp"
#include "jointscan/pipeline/progress.hpp"
#include "jointscan/pipeline/scan_folder.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/segmentation/motion_segmentation.hpp"
#include "jointscan/core/parallel.hpp"
#include "articulated_placement.hpp"
#include "background.hpp"
#include "base_chain.hpp"
#include "part_alignment.hpp"
#include "part_tracking.hpp"
#include "scan_points.hpp"
#include "working_sample.hpp"

namespace jointscan::pipeline {

namespace {

using segmentation::kBase;
using segmentation::kMoving;
using segmentation::ScanLabels;

// Fewer moving points than this fraction of all points: no second part.
constexpr double kMinMovingFraction = 0.01;
// Joint motion below this rotation range (or within 5 rotation-noise sigmas) is no motion.
constexpr double kMinJointRangeDeg = 1.0;
// Below this range the axis is weakly determined (the paper's hard case is ~30 deg).
constexpr double kSmallJointRangeDeg = 15.0;
// A joint whose poses move the moving part (RMS over the scans it explains) by more than this
// many match distances from its tracked poses does not explain them: the tracking put the part
// on its surfaces, the joint would put it off them (good tracking: a tenth of one).
constexpr double kMaxJointResidualMatches = 1.0;
// An axis whose point the part poses fix only to this fraction of the object's size (1 sigma,
// of the bounding-box diagonal of the reference scan's points of both parts) is no result: a
// helical or cylindrical joint fits the poses of a failed tracking with an axis anywhere, and
// flat parts that slide along their planes as they are registered (a laptop seen by a depth
// camera) give an axis whose point the slides move. Results that meet the acceptance figures
// had at most 0.95%, answers beyond twice the figures 0.5-15% (docs/pipeline.md#joint-decisions).
constexpr double kMaxAxisPointSigmaFraction = 0.015;
// A scan whose part lies farther from the other scans' points of it (RMS, part_fit) than this
// many sensor-noise sigmas, or this many times the chain's agreement where that is more
// (max_fit_rms), has its part poses wrong: no joint from them.
constexpr double kMaxFitRmsNoise = 2.0, kMaxFitRmsLinks = 1.0;
// The free refinement of the part poses drifted from the joint-constrained fit (see
// prefer_constrained_joint) when it moves some scan's part by more than this many sensor-noise
// sigmas (RMS) and the axis by more than this many of the estimate's own 1-sigma.
constexpr double kMinDriftMoveNoise = 3.0, kMinDriftAxisSigma = 5.0;
// Sweeps of the articulated placement over the scans (place_under_joint): a scan moved in one
// changes the others' models for the next; two scans wrong together need two.
constexpr int kPlacementSweeps = 3;
// Chain roots tried after the reference when the part tracking fails (other_chain_roots).
constexpr std::size_t kMaxOtherChainRoots = 3;
// The joint refinement's points per part and scan (joint_refinement.hpp): it solves for all
// scans' poses at once, and half the registration's points per part fix them as well.
constexpr std::size_t kRefinementPoints = kRegistrationPoints / 2;

// f(), its wall seconds added to *total (StageSeconds).
template <class F>
auto timed(double* total, F&& f) {
  struct Clock {
    double* total;
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    ~Clock() { *total += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }
  } clock{total};
  return f();
}

const Rgb kBaseColor{70, 130, 180}, kMovingColor{230, 120, 40}, kUnassignedColor{160, 160, 160},
    kAxisColor{220, 30, 30};

// Scan points of each part for the joint refinement (an even subsample of each).
PartSamples part_samples(const PointCloud& cloud, const std::vector<std::int32_t>& labels) {
  return {subsample(part_points(cloud, labels, kBase), kRefinementPoints),
          subsample(part_points(cloud, labels, kMoving), kRefinementPoints)};
}

// The RMS distance between the positions of `points` under two poses.
double rms_displacement(const PointCloud& points, const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b) {
  double sum2 = 0;
  for (const auto& p : points.points) sum2 += (T_a * p - T_b * p).squaredNorm();
  return points.size() ? std::sqrt(sum2 / points.size()) : 0.0;
}

// Whether the estimate leaves pose k out as one it does not explain.
bool is_outlier(const JointEstimate& joint, std::size_t k) {
  return std::count(joint.outlier_poses.begin(), joint.outlier_poses.end(), static_cast<int>(k)) > 0;
}

// The screw family a selected joint type constrains the part poses by, if any.
std::optional<ScrewFamily> screw_family(const std::string& type) {
  if (type == "revolute") return ScrewFamily::revolute;
  if (type == "helical") return ScrewFamily::helical;
  if (type == "cylindrical") return ScrewFamily::cylindrical;
  if (type == "prismatic") return ScrewFamily::prismatic;
  return std::nullopt;
}
// Stage 7's meshes at full resolution: each part's mesh from every scan's points of it
// (`labels` over full[i]->cloud; organized meshing on the range grid with edges up to 5 of the
// whole scans' spacing `full_spacing`, else greedy projection of the working points, whose
// normals it needs) under its pose, in report order; the axis arrow spanning them; every scan's
// points coloured by label, in the order of the folder.
ProcessOutputs part_outputs(const std::vector<Scan>& scans, const std::vector<const FullScan*>& full,
                            const ScanLabels& labels, const ScanLabels& working_labels, const std::vector<int>& order,
                            const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                            const std::vector<Eigen::Isometry3d>& T_ref_from_moving, const JointReport& jr,
                            double spacing, double full_spacing) {
  const int n = static_cast<int>(scans.size());
  ProcessOutputs out;
  Eigen::AlignedBox3d box;
  for (int i : order) {
    const FullScan& f = *full[i];
    for (std::int32_t part : {kBase, kMoving}) {
      const auto& T = part == kBase ? T_ref_from_base[i] : T_ref_from_moving[i];
      PointCloud mesh;
      if (f.cloud.has_grid()) {
        std::vector<std::uint8_t> keep(f.cloud.size());
        for (std::size_t k = 0; k < keep.size(); ++k) keep[k] = labels[i][k] == part && !f.background[k];
        mesh = organized_mesh(f.cloud, keep, 5.0 * full_spacing);
      } else {
        PointCloud pts = part_points(scans[i].cloud, working_labels[i], part);
        if (pts.size() >= 3) mesh = greedy_projection_mesh(pts, 4.0 * spacing);
        mesh.normals.clear();
      }
      mesh = transformed(mesh, T);
      paint(mesh, part == kBase ? kBaseColor : kMovingColor);
      for (const auto& p : mesh.points) box.extend(p);
      append_mesh(part == kBase ? out.base_mesh : out.moving_mesh, mesh);
    }
  }
  if (jr.has_axis) {
    // The arrow spans the object along the axis, 10% of the bounding-box diagonal beyond it.
    const double diagonal = box.isEmpty() ? 1.0 : box.diagonal().norm();
    double t_min = 0, t_max = 0;
    bool first = true;
    for (const PointCloud* m : {&out.base_mesh, &out.moving_mesh})
      for (const auto& p : m->points) {
        const double t = (p - jr.point).dot(jr.axis);
        t_min = first ? t : std::min(t_min, t);
        t_max = first ? t : std::max(t_max, t);
        first = false;
      }
    out.axis_mesh = axis_arrow_mesh(jr.point + (t_min - 0.1 * diagonal) * jr.axis,
                                    jr.point + (t_max + 0.1 * diagonal) * jr.axis,
                                    0.004 * diagonal, kAxisColor);
  }
  // labels/<scan>.ply: every scan, in the order of the folder.
  for (int i = 0; i < n; ++i) {
    PointCloud labelled;
    labelled.points = full[i]->cloud.points;
    labelled.labels = labels[i];
    labelled.colors.resize(labelled.size());
    for (std::size_t k = 0; k < labelled.size(); ++k)
      labelled.colors[k] = labels[i][k] == kBase     ? kBaseColor
                           : labels[i][k] == kMoving ? kMovingColor
                                                     : kUnassignedColor;
    out.labelled_scans.emplace_back(scans[i].file, std::move(labelled));
  }
  return out;
}

// The estimate from the freely refined part poses (`joint`, poses in `order`) against the
// joint-constrained fit of scans `explained` (both with the reference first). Where the free
// refinement moved some part by kMinDriftMoveNoise sensor-noise sigmas (`free_move`, RMS) and
// that turned the axis by kMinDriftAxisSigma of the estimate's own 1-sigma, it moved the parts
// along a motion their surfaces do not fix: two groups of scans that share little surface, such
// as a door seen from its outside in some scans and from its inside in the others, turn against
// each other at little cost, and the estimate's error bars do not cover that. The joint holds
// the groups together, so its fit then gives the axis, its point and the explained scans' joint
// values (the error bars stay the estimate's).
void prefer_constrained_joint(const JointRefinement& constrained, const std::vector<int>& explained,
                              const std::vector<int>& order, const Eigen::Vector3d& reference_point,
                              double free_move, double noise, JointEstimate* joint,
                              std::vector<std::string>* warnings) {
  if (!(free_move > kMinDriftMoveNoise * noise)) return;
  Eigen::Vector3d axis = constrained.joint.axis.normalized();
  const double sign = axis.dot(joint->axis_base) < 0 ? -1.0 : 1.0;
  axis *= sign;
  const double drift_deg = std::acos(std::clamp(axis.dot(joint->axis_base), -1.0, 1.0)) * 180.0 / M_PI;
  if (!(drift_deg > kMinDriftAxisSigma * joint->uncertainty_axis_deg)) return;
  const Eigen::Vector3d& c = constrained.joint.point;
  const Eigen::Vector3d point = c + (reference_point - c).dot(axis) * axis;
  joint->axis_base = joint->axis_moving = axis;
  joint->center_base = joint->center_moving = point;
  // The fit's joint values turn the moving part's pose about the axis, the estimate's turn the
  // base-from-moving pose: opposite senses about the same axis.
  for (std::size_t e = 0; e < explained.size(); ++e) {
    const std::size_t k = std::find(order.begin(), order.end(), explained[e]) - order.begin();
    if (k == order.size()) continue;  // left out of the result after the joint-constrained fit
    joint->angles_deg[k] = 0.0 - sign * constrained.angles_rad[e] * 180.0 / M_PI;  // 0 - : the reference's +0
  }
  const auto [lo, hi] = std::minmax_element(joint->angles_deg.begin(), joint->angles_deg.end());
  joint->angle_range_deg = *hi - *lo;
  warnings->push_back("the part poses refined free of the joint move a part by " + fmt(free_move / noise, 1) +
                      " sensor-noise sigmas and turn the axis by " + fmt(drift_deg) + " deg (" +
                      fmt(drift_deg / joint->uncertainty_axis_deg, 1) + " times its 1-sigma) from the joint-constrained "
                      "fit: the parts' surfaces leave that motion free (e.g. a part seen from one side in some scans "
                      "and from the other side in the rest); the axis and joint values are the joint-constrained fit's");
}

// Why the estimated joint is no result: no joint motion (a rigid motion explains the part poses
// as well as any joint, or the range is within the pose noise); the part lost in too many scans
// or moved off its tracked poses by the joint (the tracking failed); an axis whose point the
// poses do not fix (not a failed tracking that another chain root may avoid: in 20 sets of
// docs/testing.md#evaluation-matrix where it fired, the other roots gave no result but one wrong
// answer). The outliers of a joint it keeps are named in a warning. The estimate's
// poses are those of scans `order`; `moving_part` is the spread of the reference's moving points.
struct Rejection {
  std::string reason;            // "" when the joint stands
  bool tracking_failed = false;  // the reason is a failed part tracking (another chain root may do)
};
Rejection joint_rejection(const JointEstimate& joint, const Spread& moving_part, const std::vector<Scan>& scans,
                          const std::vector<std::int32_t>& reference_labels, int r, const std::vector<int>& order, double match_distance,
                          std::vector<std::string>* warnings) {
  // A prismatic joint's motion is a translation: its selection over rigid is the evidence.
  const bool translates = joint.type == "prismatic";
  const double no_motion_deg = std::max(kMinJointRangeDeg, 5.0 * joint.rotation_noise_deg);
  if (!joint.determined)
    return {"no joint motion: a rigid motion explains the part poses as well as any joint "
            "(the moving part turns by " + fmt(joint.angle_range_deg) +
            " deg over the scans, pose noise " + fmt(joint.rotation_noise_deg) + " deg)"};
  // One relative motion is always some screw: a pitch that tests significant from two scans
  // is as often a failed part tracking as a screw joint (the dishwasher at 0 and -60 deg gave
  // a wrong helical joint in 3 of 10 seeds), and nothing else checks it.
  if (order.size() == 2 && joint.type == "helical")
    return {"two scans give a helical joint: one relative motion is always some screw, and a part tracking "
            "that failed gives one as readily as a screw joint; three or more scans tell them apart", true};
  if (!translates && joint.angle_range_deg < no_motion_deg)
    return {"no joint motion: the moving part turns by " + fmt(joint.angle_range_deg) +
            " deg over the scans (at least " + fmt(no_motion_deg) + " deg needed)"};
  // How far the joint's pose of each scan moves the moving part from where the tracking
  // put it: the residual translation of its centroid and its rotation at the part's RMS
  // radius.
  std::vector<double> off(joint.translation_residual.size());
  for (std::size_t k = 0; k < off.size(); ++k)
    off[k] = std::hypot(joint.translation_residual[k], moving_part.rms_radius * joint.rotation_residual_deg[k] * M_PI / 180.0);
  // Poses the fit leaves out as outliers but within the match distance are apart from the
  // others by the statistics of the poses (whose spread can be far below what the surfaces
  // resolve), not lost; beyond it the tracking lost the part in that scan. A joint that
  // leaves kMaxOutlierPoseFraction of the scans lost fits the few it keeps (a helical or
  // cylindrical joint fits almost any 3 or 4 poses), not the object.
  std::string outliers, lost;
  std::size_t lost_count = 0, inliers = 0;
  double sum2 = 0;
  for (std::size_t k = 0; k < off.size(); ++k) {
    if (!is_outlier(joint, k)) {
      sum2 += off[k] * off[k], ++inliers;
      continue;
    }
    outliers += (outliers.empty() ? "" : ", ") + scans[order[k]].file;
    if (off[k] > match_distance) lost += (lost.empty() ? "" : ", ") + scans[order[k]].file, ++lost_count;
  }
  const double residual = inliers ? std::sqrt(sum2 / inliers) : 0.0;
  if (lost_count >= kMaxOutlierPoseFraction * order.size())
    return {"no joint explains the part poses: the best fit (" + joint.type + ") puts the moving part of " +
            std::to_string(lost_count) + " of " + std::to_string(order.size()) + " scans (" + lost +
            ") farther than " + fmt(match_distance, 6) + " from where its tracking put it, the part tracking failed", true};
  if (residual > kMaxJointResidualMatches * match_distance)
    return {"no joint explains the part poses: the best fit (" + joint.type + ") moves the moving part by " +
            fmt(residual, 6) + " (RMS over the scans) from where its tracking put it, more than the " +
            fmt(match_distance, 6) + " within which points count as on one surface; the part tracking failed", true};
  if (!outliers.empty())
    warnings->push_back("the joint does not explain the part poses of " + outliers +
                        " (outliers, left out of the estimate)");
  if (joint.has_axis) {
    // The object's size: the reference scan's points of the two parts (not a table or floor in
    // view, nor stray returns).
    Eigen::AlignedBox3d box;
    for (std::size_t k = 0; k < scans[r].cloud.points.size(); ++k)
      if (reference_labels[k] == kBase || reference_labels[k] == kMoving) box.extend(scans[r].cloud.points[k]);
    const double size = box.diagonal().norm();
    if (!(joint.uncertainty_center <= kMaxAxisPointSigmaFraction * size))
      return {"the part poses do not determine the joint: the " + joint.type +
              " axis's position is uncertain by " + fmt(joint.uncertainty_center, 6) + " (1 sigma, " +
              fmt(100 * joint.uncertainty_center / size, 1) + "% of the object's size " +
              fmt(size, 6) + ")"};
  }
  return {};
}

// The fit check's limit on a scan's part fit (part_fit: its points against the other scans'
// points of the part, RMS): kMaxFitRmsNoise sensor-noise sigmas, where the scans agree to
// their noise (a right fit is 0.5 to 2 sigma: the residuals run along the normal, the noise
// along the ray), or else how closely two neighbouring scans agree on the part the chain
// follows (the median over the chain's links of link_sigma), where real scans disagree by
// more (a real scanner's calibration and depth-scale errors; the Stanford bunny's scans
// disagree by twice their noise). A part fit against the merged model of all the other scans
// is closer than a fit to one neighbour when the poses are right; one beyond it has poses
// worse than what two scans alone fix. The links are measured before any part pose is judged,
// so that poses gone wrong after the chain cannot loosen the check on themselves.
double chain_agreement(const BaseChain& chain) {
  std::vector<double> sigma;
  for (std::size_t i = 0; i < chain.link_sigma.size(); ++i)
    if (chain.placed[i] && chain.link_sigma[i] > 0) sigma.push_back(chain.link_sigma[i]);
  if (sigma.empty()) return 0.0;
  std::nth_element(sigma.begin(), sigma.begin() + sigma.size() / 2, sigma.end());
  return sigma[sigma.size() / 2];
}
double max_fit_rms(double chain_agreement, double noise) {
  return std::max(kMaxFitRmsNoise * noise, kMaxFitRmsLinks * chain_agreement);
}

// Stages 3 to 6 (process.hpp) with the chain rooted at all[root], the results in the frame of
// the reference scan all[reference].
struct Analysis {
  std::vector<Scan> scans;  // those the chain placed
  int r = 0;                // the reference among them
  ScanLabels labels;
  std::vector<Eigen::Isometry3d> T_ref_from_base, T_ref_from_moving;
  std::vector<char> moving_lost;  // per scan: the tracking did not find the moving part
  std::vector<int> order;   // the scans in the estimate's (and the report's) order, the reference first
  JointEstimate joint;
  std::vector<double> angle_deg;  // per scan
  std::vector<double> displacement;  // per scan, along the axis
  PartFit fit_base, fit_moving;  // per scan, each part's fit (part_fit) when the joint stands
  double chain_agreement = 0;    // chain_agreement of the chain
  std::string no_joint;     // why there is no joint, or ""
  bool chain_failed = false;      // no_joint is a failed tracking, which a chain from another root may avoid
  std::vector<std::string> warnings;  // for the report and stderr, if this chain is the one chosen
};
// What every stage of one chain's analysis reads (analyse_from_root).
struct ChainContext {
  const std::vector<Scan>& all;
  int reference;
  double spacing, noise, match_distance;
  int threads;
  const Progress& progress;
  StageSeconds* seconds;
};

// Stage 3: every scan's dominant part aligned onto all[root] (base_chain.hpp); the scans it
// places go to a->scans, with their base poses (the root's frame until stage 5 moves it).
// Returns the root's index among them, or -1 when the chain does not place the reference.
int chain_from_root(const ChainContext& c, int root, Analysis* a) {
  const BaseChain chain = timed(&c.seconds->align, [&] {
    return align_base_chain(c.all, root, c.spacing, c.match_distance, c.threads, c.progress, &a->warnings);
  });
  a->chain_agreement = chain_agreement(chain);
  if (!chain.placed[c.reference]) {
    a->no_joint = "the chain from " + c.all[root].file + " does not place the reference scan " + c.all[c.reference].file;
    a->chain_failed = true;
    return -1;
  }
  int placed_root = 0;
  for (std::size_t i = 0; i < c.all.size(); ++i) {
    if (!chain.placed[i]) continue;
    if (static_cast<int>(i) == c.reference) a->r = static_cast<int>(a->scans.size());
    if (static_cast<int>(i) == root) placed_root = static_cast<int>(a->scans.size());
    a->scans.push_back(c.all[i]);
    a->T_ref_from_base.push_back(chain.T_root_from_base[i]);
  }
  return placed_root;
}

// Stage 4's segmenter, and its labels from the part poses (after stage 4, from both parts').
class Relabeller {
 public:
  Relabeller(const ChainContext& c, const segmentation::SegmentationScale& scale, Analysis* a)
      : seconds_(c.seconds), a_(a) {
    const int n = static_cast<int>(a->scans.size());
    std::vector<segmentation::ScanGeometry> geometry(n);
    for (int i = 0; i < n; ++i) geometry[i] = {a->scans[i].cloud.points, a->scans[i].cloud.normals};
    timed(&seconds_->segment, [&] {
      segmenter_ = std::make_unique<segmentation::MotionSegmenter>(std::move(geometry), scale, c.threads);
      a->labels = segmenter_->label_from_base_alignment(a->T_ref_from_base);
    });
  }
  void operator()() const {
    a_->labels = timed(&seconds_->segment, [&] {
      return segmenter_->label_from_part_poses(a_->T_ref_from_base, a_->T_ref_from_moving);
    });
  }

 private:
  StageSeconds* seconds_;
  Analysis* a_;
  std::unique_ptr<segmentation::MotionSegmenter> segmenter_;
};

// Stage 4's test: too few points move against the base (or none in the root) for a second part.
void check_second_part(int root, Analysis* a) {
  std::size_t total_points = 0, moving_points = 0;
  for (const auto& l : a->labels) {
    total_points += l.size();
    moving_points += count_label(l, kMoving);
  }
  if (moving_points < kMinMovingFraction * total_points || count_label(a->labels[root], kMoving) < kMinScanPoints)
    a->no_joint = "no second part found: " + fmt(100.0 * moving_points / total_points, 1) +
                  "% of the points move relative to the base";
}

// Stage 5: the moving part tracked across scans from the root (part_tracking.hpp); then each
// part's poses refined on the other scans' points of that part, which also moves the gauge from
// the root to the reference (its poses become the identity), and labels from the poses.
void track_and_refine(const ChainContext& c, int root, const Relabeller& relabel, Analysis* a) {
  a->T_ref_from_moving = a->T_ref_from_base;
  if (!a->no_joint.empty()) return;
  const TrackedPart tracked = timed(&c.seconds->track, [&] {
    return track_moving_part(a->scans, a->labels, root, a->T_ref_from_base, c.spacing, c.match_distance, c.threads,
                             c.progress, &a->T_ref_from_moving, &a->warnings);
  });
  a->no_joint = tracked.no_joint;
  a->moving_lost.resize(tracked.found.size());
  for (std::size_t i = 0; i < tracked.found.size(); ++i) a->moving_lost[i] = !tracked.found[i];
  if (a->no_joint.empty() && !tracked.found[a->r])
    a->no_joint = "the moving part tracked from " + a->scans[root].file + " was not found in the reference scan";
  a->chain_failed = !a->no_joint.empty();
  if (!a->no_joint.empty()) return;
  c.progress.report("refine", "part poses and labels");
  timed(&c.seconds->refine, [&] {
    refine_part_poses(a->scans, a->labels, kBase, a->r, c.threads, c.match_distance, &a->T_ref_from_base);
    refine_part_poses(a->scans, a->labels, kMoving, a->r, c.threads, c.match_distance, &a->T_ref_from_moving);
  });
  relabel();
}

// Every scan's part samples under the current labels.
std::vector<PartSamples> all_part_samples(const Analysis& a) {
  std::vector<PartSamples> samples;
  for (std::size_t i = 0; i < a.scans.size(); ++i) samples.push_back(part_samples(a.scans[i].cloud, a.labels[i]));
  return samples;
}

// The joint from the relative poses of a.order (the reference first), its axis point nearest
// the reference's moving part. Two scans: the one relative motion's covariance, from both parts'
// registrations at the current poses (joint_refinement.hpp).
JointEstimate estimate_from_poses(const ChainContext& c, const Analysis& a, const JointRefinementOptions& together,
                                  const Spread& moving_part) {
  return timed(&c.seconds->estimate, [&] {
    std::vector<RigidPose> poses;
    for (int i : a.order) {
      const Eigen::Isometry3d T_base_from_moving = a.T_ref_from_base[i] * a.T_ref_from_moving[i].inverse();
      poses.push_back({T_base_from_moving.linear(), T_base_from_moving.translation()});
    }
    c.progress.report("estimate", "joint from " + std::to_string(poses.size()) + " relative poses");
    PoseCovariance covariance = PoseCovariance::Zero();
    if (a.order.size() == 2) {
      const int s = a.order[1];
      const PartPoseUncertainty u =
          part_pose_uncertainties(all_part_samples(a), a.r, together, a.T_ref_from_base, a.T_ref_from_moving)[s];
      covariance = relative_pose_covariance(a.T_ref_from_base[s], a.T_ref_from_moving[s], u.base.covariance,
                                            u.moving.covariance);
    }
    return estimate_joint(poses, moving_part.centroid, covariance, moving_part.rms_radius);
  });
}

// Every scan placed as one articulated object under a revolute joint (articulated_placement.hpp):
// the scans the joint does not explain have their moving part put where it takes it, those
// whose moving part the tracking lost searched over the joint's range, and a scan whose parts
// lie on the wrong faces is moved where both parts fit at once. Returns whether a scan moved.
bool place_under_revolute_joint(const ChainContext& c, Analysis* a) {
  c.progress.report("place", "every scan as one articulated object under the revolute joint");
  const int n = static_cast<int>(a->scans.size());
  std::vector<char> off_joint(n, 0);
  for (std::size_t k = 0; k < a->order.size(); ++k) off_joint[a->order[k]] = is_outlier(a->joint, k);
  const int changed = timed(&c.seconds->refine, [&] {
    return place_under_joint(a->scans, a->labels, a->r,
                             {ScrewFamily::revolute, a->joint.axis_base, a->joint.center_base, 0.0}, off_joint,
                             a->moving_lost, c.match_distance, c.threads, kPlacementSweeps, &a->T_ref_from_base,
                             &a->T_ref_from_moving);
  });
  return changed > 0;
}

// Scans of a->order (not the reference) whose joint value is not measured, `unmeasured(k)` for
// the scan at a->order[k], leave it, and with it the estimate and the report, with a warning
// naming them and `why`; with fewer than two scans left there is no joint (a->no_joint, the
// tracking failed). Returns whether any scan left.
template <class Unmeasured>
bool leave_out_scans(Unmeasured unmeasured, const std::string& why, Analysis* a) {
  std::string left;
  std::vector<int> kept;
  for (std::size_t k = 0; k < a->order.size(); ++k) {
    const int i = a->order[k];
    if (i == a->r || !unmeasured(k)) {
      kept.push_back(i);
      continue;
    }
    left += (left.empty() ? "" : ", ") + a->scans[i].file;
  }
  if (left.empty()) return false;
  if (kept.size() < 2) {
    a->no_joint = "no joint value measured but the reference's: " + left + " (" + why + "), the part tracking failed";
    a->chain_failed = true;
    return true;
  }
  a->order = kept;
  a->warnings.push_back("left out of the result: " + left + " (" + why + ")");
  return true;
}

// After the placement: scans whose labels under their poses hold fewer moving points than
// kMinOverlapFraction of the scans' median count, or than kMinScanPoints (the moving part lost,
// or out of view: what is left are stray points of the base where the moving pose puts the part).
bool leave_out_scans_without_moving_part(Analysis* a) {
  std::vector<std::size_t> counts;
  for (int i : a->order) counts.push_back(count_label(a->labels[i], kMoving));
  std::vector<std::size_t> sorted = counts;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double least = std::max<double>(kMinScanPoints, kMinOverlapFraction * sorted[sorted.size() / 2]);
  return leave_out_scans([&](std::size_t k) { return counts[k] < least; },
                         "fewer than " + std::to_string(static_cast<long>(std::ceil(least))) +
                             " of their points on the moving part under the part poses found (a tenth of the "
                             "scans' median, at least " + std::to_string(kMinScanPoints) +
                             "): their joint value is not measured",
                         a);
}

// After the final estimate: scans whose moving part the tracking lost and that the joint leaves
// out as outliers: the placement found no joint value that fits them.
bool leave_out_lost_outliers(Analysis* a) {
  return leave_out_scans([&](std::size_t k) { return a->moving_lost[a->order[k]] && is_outlier(a->joint, k); },
                         "their moving part, which the tracking lost, is not where the joint takes it: their joint "
                         "value is not measured",
                         a);
}

// The part poses refined under the joint (joint_refinement.hpp), on the scans whose poses it
// explains (`explained`, the reference first: a scan whose part the tracking lost would be
// laundered into a wrong joint value); the fit, where one ran.
std::optional<JointRefinement> refine_under_joint(const ChainContext& c, const std::vector<int>& explained,
                                                  const JointRefinementOptions& together, Analysis* a) {
  const std::optional<ScrewFamily> family = screw_family(a->joint.type);
  if (!family || explained.size() < 3 || explained[0] != a->r) return std::nullopt;
  c.progress.report("constrain", "part poses of " + std::to_string(explained.size()) + " scans under the " +
                                     a->joint.type + " joint");
  std::vector<PartSamples> samples;
  std::vector<Eigen::Isometry3d> base, moving;
  for (int i : explained) {
    samples.push_back(part_samples(a->scans[i].cloud, a->labels[i]));
    base.push_back(a->T_ref_from_base[i]);
    moving.push_back(a->T_ref_from_moving[i]);
  }
  JointRefinement refined = timed(&c.seconds->refine, [&] {
    return refine_with_joint(samples, 0, base, moving, {*family, a->joint.axis_base, a->joint.center_base, 0.0},
                             together);
  });
  for (std::size_t k = 0; k < explained.size(); ++k) {
    a->T_ref_from_base[explained[k]] = refined.T_ref_from_base[k];
    a->T_ref_from_moving[explained[k]] = refined.T_ref_from_moving[k];
  }
  return refined;
}

// Both parts' poses refined free of the joint on every scan, for the estimate: its error bars
// need poses that scatter as the scans do. Returns how far that moves a part (RMS over its
// points, the worst scan).
double refine_free_of_joint(const ChainContext& c, const JointRefinementOptions& together, Analysis* a) {
  c.progress.report("refine", "part poses of " + std::to_string(a->scans.size()) + " scans together");
  return timed(&c.seconds->refine, [&] {
    const std::vector<PartSamples> samples = all_part_samples(*a);
    const std::vector<Eigen::Isometry3d> held_base = a->T_ref_from_base, held_moving = a->T_ref_from_moving;
    refine_parts_together(samples, a->r, together, &a->T_ref_from_base, &a->T_ref_from_moving);
    double free_move = 0;
    for (std::size_t i = 0; i < samples.size(); ++i)
      free_move = std::max({free_move, rms_displacement(samples[i].base, held_base[i], a->T_ref_from_base[i]),
                            rms_displacement(samples[i].moving, held_moving[i], a->T_ref_from_moving[i])});
    return free_move;
  });
}

// Stage 6: the joint from the relative poses, the reference first; the scans placed under it,
// the poses refined under it and then free of it, the joint again from those, and its
// rejection tests (joint_rejection).
void estimate_refined_joint(const ChainContext& c, const segmentation::SegmentationScale& scale,
                            const Relabeller& relabel, Analysis* a) {
  const int n = static_cast<int>(a->scans.size());
  a->order = {a->r};
  for (int i = 0; i < n; ++i)
    if (i != a->r) a->order.push_back(i);
  a->angle_deg.assign(n, 0.0);
  a->displacement.assign(n, 0.0);
  if (!a->no_joint.empty()) return;
  // The reference scan's moving points under the current labels: their centroid (reference
  // frame; the estimate's reference point, report.json's axis point nearest it) and RMS radius about it.
  auto moving_spread = [&] { return spread_of(part_points(a->scans[a->r].cloud, a->labels[a->r], kMoving).points); };
  Spread moving_part = moving_spread();
  JointRefinementOptions together;
  together.match_distance = c.match_distance;
  together.residual_scale = scale.surface_tolerance;
  together.threads = c.threads;
  a->joint = estimate_from_poses(c, *a, together, moving_part);
  const bool placed = a->joint.type == "revolute" && place_under_revolute_joint(c, a);
  if (placed) relabel();
  const bool unseen = leave_out_scans_without_moving_part(a);
  if (!a->no_joint.empty()) return;
  if (placed || unseen) a->joint = estimate_from_poses(c, *a, together, moving_part);
  std::vector<int> explained;  // scans, the reference first
  for (std::size_t k = 0; k < a->order.size(); ++k)
    if (!is_outlier(a->joint, k)) explained.push_back(a->order[k]);
  const std::optional<JointRefinement> constrained = refine_under_joint(c, explained, together, a);
  if (constrained) relabel();
  const double free_move = refine_free_of_joint(c, together, a);
  moving_part = moving_spread();
  const std::string constrained_type = a->joint.type;
  a->joint = estimate_from_poses(c, *a, together, moving_part);
  if (leave_out_lost_outliers(a)) {
    if (!a->no_joint.empty()) return;
    a->joint = estimate_from_poses(c, *a, together, moving_part);
  }
  if (constrained && a->joint.type == constrained_type && a->joint.has_axis)
    prefer_constrained_joint(*constrained, explained, a->order, moving_part.centroid, free_move, c.noise, &a->joint,
                             &a->warnings);
  for (std::size_t k = 0; k < a->order.size(); ++k) {
    a->angle_deg[a->order[k]] = a->joint.angles_deg[k];
    a->displacement[a->order[k]] = a->joint.displacements[k];
  }
  const Rejection rejection = timed(&c.seconds->estimate, [&] {
    return joint_rejection(a->joint, moving_part, a->scans, a->labels[a->r], a->r, a->order, c.match_distance,
                           &a->warnings);
  });
  a->no_joint = rejection.reason;
  a->chain_failed = rejection.tracking_failed;
}

// The fit check (fit_check) on the joint that stands.
void check_part_fits(const ChainContext& c, Analysis* a) {
  timed(&c.seconds->estimate, [&] {
    a->fit_base = part_fit(a->scans, a->labels, kBase, a->T_ref_from_base, c.match_distance, c.threads);
    a->fit_moving = part_fit(a->scans, a->labels, kMoving, a->T_ref_from_moving, c.match_distance, c.threads);
  });
  const double limit = max_fit_rms(a->chain_agreement, c.noise);
  std::vector<std::size_t> base_points, moving_points;
  for (const auto& l : a->labels) {
    base_points.push_back(count_label(l, kBase));
    moving_points.push_back(count_label(l, kMoving));
  }
  const FitCheck check =
      fit_check(a->fit_base, a->fit_moving, base_points, moving_points, a->order, limit, kMinOverlapFraction);
  if (check.worst_scan < 0) return;
  const int i = check.worst_scan;
  const PartFit& fit = check.worst_is_base ? a->fit_base : a->fit_moving;
  const std::string how =
      check.off_the_others
          ? " has " + fmt(100.0 * fit.overlap[i], 1) + "% of its points on the other scans' points of it (at least " +
                fmt(100.0 * kMinOverlapFraction, 0) + "%)"
          : " lies " + fmt(check.worst_rms / c.noise, 1) + " sensor-noise sigmas from the other scans' (RMS; at most " +
                fmt(limit / c.noise, 1) + " where the poses are right: " + fmt(kMaxFitRmsNoise, 1) +
                ", or the neighbouring scans' agreement, " + fmt(a->chain_agreement / c.noise, 1) + ")";
  a->no_joint = "the part poses do not put the parts on each other's scans: " + a->scans[i].file + "'s " +
                (check.worst_is_base ? "base" : "moving part") + how + ", the part tracking failed";
  a->chain_failed = true;
}

// Stages 3 to 6 of the chain rooted at all[root] (Analysis), in their order.
Analysis analyse_from_root(const std::vector<Scan>& all, int reference, int root, double spacing, double noise,
                           double match_distance, int threads, const Progress& progress, StageSeconds* seconds) {
  const ChainContext c{all, reference, spacing, noise, match_distance, threads, progress, seconds};
  Analysis a;
  ++seconds->chains;
  const int placed_root = chain_from_root(c, root, &a);
  if (placed_root < 0) return a;
  // 4. segment by differencing against every other scan.
  const int n = static_cast<int>(a.scans.size());
  progress.report("segment", "motion evidence over " + std::to_string(n * (n - 1)) + " scan pairs");
  segmentation::SegmentationScale scale;
  scale.point_spacing = spacing;
  scale.surface_tolerance = std::max(4.0 * noise, 0.5 * spacing);
  const Relabeller relabel(c, scale, &a);
  check_second_part(placed_root, &a);
  track_and_refine(c, placed_root, relabel, &a);
  estimate_refined_joint(c, scale, relabel, &a);
  if (a.no_joint.empty()) check_part_fits(c, &a);
  return a;
}

// The chain roots to try after the reference (analyse_from_root): the other scans, those
// nearest the middle of the sequence first, at most kMaxOtherChainRoots. A chain rooted
// mid-sequence has half the links to its ends, along which its slides add up, and does not
// start from an end of the sweep, where a door closes flush with its frame and slides across
// it at no cost (docs/testing.md#bench_process_accuracy: how often the pipeline meets the
// acceptance figures).
std::vector<int> other_chain_roots(int n, int reference) {
  std::vector<int> roots;
  for (int i = 0; i < n; ++i)
    if (i != reference) roots.push_back(i);
  std::stable_sort(roots.begin(), roots.end(),
                   [&](int a, int b) { return std::abs(2 * a - (n - 1)) < std::abs(2 * b - (n - 1)); });
  if (roots.size() > kMaxOtherChainRoots) roots.resize(kMaxOtherChainRoots);
  return roots;
}

// Scans that hold fewer than kMinScanPoints points off their background planes (a view of the
// floor or a wall alone) are left out with a warning, as unreadable ones are; InputError when
// fewer than 2 remain or the reference is one of them.
void drop_background_only_scans(std::vector<Scan>* scans, std::vector<FullScan>* full, int* reference,
                                Report* report, const Progress& progress) {
  std::string dropped;
  const std::string reference_file = (*scans)[*reference].file;
  for (std::size_t i = scans->size(); i-- > 0;) {
    if ((*scans)[i].cloud.size() >= kMinScanPoints) continue;
    if (static_cast<int>(i) == *reference)
      throw InputError(located(reference_file, 0, "the reference scan holds only " +
                                                      std::to_string((*scans)[i].cloud.size()) +
                                                      " points off the background planes (floor, table, wall)"));
    dropped = (*scans)[i].file + (dropped.empty() ? "" : ", ") + dropped;
    scans->erase(scans->begin() + i);
    full->erase(full->begin() + i);
    if (static_cast<int>(i) < *reference) --*reference;
  }
  if (dropped.empty()) return;
  if (scans->size() < 2)
    throw InputError(located(report->folder, 0, "need at least 2 scans with points off the background planes "
                                                "(floor, table, wall); only background in " + dropped));
  const std::string w = "skipped scans with only background planes (floor, table, wall) in view: " + dropped;
  progress.warn(w);
  report->warnings.push_back(w);
}

// The label of each placed scan's background points (background.hpp): base where they stay with
// the base, unassigned elsewhere; each scan's count and the moved ones in the report.
std::vector<std::int32_t> background_labels(const std::vector<Scan>& scans, const std::vector<const FullScan*>& full,
                                            const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                            double match_distance, Report* report) {
  std::vector<PointCloud> own(scans.size());
  for (std::size_t i = 0; i < scans.size(); ++i) own[i] = full[i]->background_sample;
  const std::vector<char> stays = background_stays_with_base(own, T_ref_from_base, match_distance);
  std::vector<std::int32_t> label(scans.size());
  std::string listed, with_base, moved;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    label[i] = stays[i] ? kBase : segmentation::kUnassigned;
    const std::size_t count = count_set(full[i]->background);
    if (count == 0) continue;
    std::string& group = stays[i] ? with_base : moved;
    group += (group.empty() ? "" : ", ") + scans[i].file;
    listed += (listed.empty() ? "" : ", ") + scans[i].file + " " + std::to_string(count);
  }
  if (!listed.empty())
    report->warnings.push_back("points on background planes (floor, table, wall) left out of the parts: " + listed +
                               (with_base.empty() ? "" : "; labelled base where they stay with it: " + with_base) +
                               (moved.empty() ? "" : "; labelled unassigned where they do not (the object was moved "
                                                     "on them) or no other scan shows them: " + moved));
  return label;
}

// Stages 1 and 2 (process.hpp): the scans read, their spacing and noise, their background
// planes and working samples; the scans with only background in view left out.
struct PreparedScans {
  std::vector<Scan> scans;    // working samples
  std::vector<FullScan> full;  // as read, per scan
  int reference = 0;
  double spacing = 0, noise = 0;  // medians over the scans
};
PreparedScans read_and_prepare(const ProcessOptions& opt, int threads, const Progress& progress,
                               StageSeconds* seconds, Report* report) {
  // 1. read
  ScanFolder folder =
      timed(&seconds->read, [&] { return read_scan_folder(opt.scan_dir, opt.reference, kMinScanPoints, progress); });
  report->warnings = folder.warnings;
  PreparedScans p;
  p.scans.resize(folder.files.size());
  p.full.resize(folder.files.size());
  for (std::size_t i = 0; i < p.scans.size(); ++i) {
    p.scans[i].file = folder.files[i];
    p.full[i].cloud = std::move(folder.clouds[i]);
  }
  p.reference = folder.reference;
  const int n_read = static_cast<int>(p.scans.size());

  // 2. geometry of each whole scan: spacing and noise.
  progress.report("geometry", "point spacing and noise of " + std::to_string(n_read) + " scans");
  timed(&seconds->geometry, [&] {
    parallel_for(n_read, threads, [&](int i) {
      p.full[i].spacing = registration::estimate_point_spacing(p.full[i].cloud.points);
      p.scans[i].noise = registration::estimate_noise_sigma(p.full[i].cloud.points, 12, 4000, 1);
    });
  });

  // 2b. background planes (background.hpp) of each whole scan: left out of every stage,
  // labelled at the end.
  progress.report("background", "floor, table and wall planes of " + std::to_string(n_read) + " scans");
  timed(&seconds->background, [&] {
    parallel_for(n_read, threads, [&](int i) { find_background(p.scans[i].noise, &p.full[i]); });
  });

  // 2c. the object's working sample (working_sample.hpp), with the normals of the whole scan
  // (facing the sensor at the scan's origin).
  progress.report("geometry", "working sample and normals of " + std::to_string(n_read) + " scans");
  timed(&seconds->geometry, [&] {
    parallel_for(n_read, threads, [&](int i) { p.scans[i] = working_scan(p.scans[i], &p.full[i], opt.working_points); });
  });
  std::vector<double> spacings, noises;
  for (const auto& s : p.scans) {
    spacings.push_back(s.spacing);
    noises.push_back(s.noise);
  }
  std::nth_element(spacings.begin(), spacings.begin() + spacings.size() / 2, spacings.end());
  std::nth_element(noises.begin(), noises.begin() + noises.size() / 2, noises.end());
  p.spacing = spacings[spacings.size() / 2];
  p.noise = noises[noises.size() / 2];
  drop_background_only_scans(&p.scans, &p.full, &p.reference, report, progress);
  return p;
}

// Stages 3 to 6 from the chain rooted at the reference; where the part tracking fails, from
// other roots (other_chain_roots) until one does not. The chosen chain's warnings go to stderr
// and the report (a dropped chain's are moot).
Analysis analyse_with_other_roots(const PreparedScans& p, double match_distance, int threads,
                                  const Progress& progress, StageSeconds* seconds, Report* report) {
  const std::vector<Scan>& all_scans = p.scans;
  const int reference = p.reference;
  Analysis chosen = analyse_from_root(all_scans, reference, reference, p.spacing, p.noise, match_distance, threads,
                                      progress, seconds);
  if (chosen.chain_failed) {
    const std::string from_reference = chosen.no_joint;
    std::string last_root = all_scans[reference].file, last_reason = from_reference, also_failed;
    for (int root : other_chain_roots(static_cast<int>(all_scans.size()), reference)) {
      progress.warn("no result from the chain rooted at " + last_root + " (" + last_reason + "); rooting it at " +
                    all_scans[root].file);
      Analysis retry;
      try {
        retry = analyse_from_root(all_scans, reference, root, p.spacing, p.noise, match_distance, threads, progress,
                                  seconds);
      } catch (const NoResultError& e) {  // its chain places too few scans: as failed as any
        retry.no_joint = e.what();
        retry.chain_failed = true;
      }
      if (!retry.chain_failed) {
        retry.warnings.insert(retry.warnings.begin(), "scans aligned along a chain rooted at " + all_scans[root].file +
                                                          ": from the reference scan, " + from_reference);
        chosen = std::move(retry);
        also_failed.clear();
        break;
      }
      last_root = all_scans[root].file;
      last_reason = retry.no_joint;
      also_failed += (also_failed.empty() ? "" : ", ") + last_root;
    }
    if (!also_failed.empty()) chosen.no_joint += " (chains rooted at " + also_failed + " failed too)";
  }
  for (const auto& w : chosen.warnings) {
    progress.warn(w);
    report->warnings.push_back(w);
  }
  return chosen;
}

// The joint of report.json from the chosen chain's; without one, every point the base's (the
// moving part's poses the base's), and why in the warnings.
void report_joint(const Progress& progress, Analysis* chosen, Report* report) {
  const JointEstimate& joint = chosen->joint;
  report->reference = chosen->scans[chosen->r].file;
  for (int i : chosen->order) report->scans.push_back(chosen->scans[i].file);
  JointReport& jr = report->joint;
  if (!chosen->no_joint.empty()) {
    progress.warn(chosen->no_joint);
    report->warnings.push_back(chosen->no_joint);
    for (auto& l : chosen->labels)
      for (auto& v : l)
        if (v == kMoving) v = kBase;
    chosen->T_ref_from_moving = chosen->T_ref_from_base;
    return;
  }
  jr.type = joint.type;
  jr.has_axis = joint.has_axis;
  jr.axis_base = jr.axis = joint.axis_base;
  jr.center_base = jr.point = joint.center_base;
  jr.axis_moving = joint.axis_moving;
  jr.center_moving = joint.center_moving;
  jr.angle_range_deg = joint.angle_range_deg;
  jr.uncertainty_axis_deg = joint.uncertainty_axis_deg;
  jr.uncertainty_point = joint.uncertainty_center;
  for (const auto& w : joint.warnings) report->warnings.push_back("estimate: " + w);
  if (joint.type != "prismatic" && joint.angle_range_deg < kSmallJointRangeDeg) {
    const std::string w = "joint range only " + fmt(joint.angle_range_deg, 1) + " deg: the axis is uncertain by " +
                          fmt(joint.uncertainty_axis_deg) + " deg (1 sigma), its point by " +
                          fmt(joint.uncertainty_center, 6);
    progress.warn(w);
    report->warnings.push_back(w);
  }
}

// Stage 7's labels of every input point of each placed scan (working_sample.hpp): each point's
// nearest working point's, the background's from background_labels.
ScanLabels label_every_point(const Analysis& chosen, const std::vector<const FullScan*>& full_of,
                             double match_distance, int threads, Report* report) {
  const int n = static_cast<int>(chosen.scans.size());
  const std::vector<std::int32_t> background_label =
      background_labels(chosen.scans, full_of, chosen.T_ref_from_base, match_distance, report);
  ScanLabels labels_full(n);
  for (int i = 0; i < n; ++i)
    labels_full[i] = full_labels(*full_of[i], chosen.scans[i], chosen.labels[i], background_label[i], threads);
  return labels_full;
}

// report.json's per-scan records, in report order: the poses, joint values, point counts of the
// object's points (off the background) and the part fits.
void report_scans(const Analysis& chosen, const std::vector<const FullScan*>& full_of, const ScanLabels& labels_full,
                  const PartFit& fit_base, const PartFit& fit_moving, Report* report) {
  auto object_points = [&](int i, std::int32_t part) {
    std::size_t count = 0;
    for (std::size_t k = 0; k < labels_full[i].size(); ++k)
      count += !full_of[i]->background[k] && (part < 0 || labels_full[i][k] == part);
    return count;
  };
  std::size_t base_model = 0, moving_model = 0;
  for (int i : chosen.order) {
    ScanReport s;
    s.file = chosen.scans[i].file;
    s.joint_angle_deg = chosen.angle_deg[i];
    s.joint_displacement = chosen.displacement[i];
    s.noise_sigma = chosen.scans[i].noise;
    s.pose_base = chosen.T_ref_from_base[i].inverse();
    s.pose_moving = chosen.T_ref_from_moving[i].inverse();
    s.points = object_points(i, -1);
    s.points_base = object_points(i, kBase);
    s.points_moving = object_points(i, kMoving);
    s.rms_base = fit_base.rms[i];
    s.rms_moving = fit_moving.rms[i];
    s.overlap_base = fit_base.overlap[i];
    s.overlap_moving = fit_moving.overlap[i];
    base_model += s.points_base;
    moving_model += s.points_moving;
    report->scan_reports.push_back(s);
  }
  report->base_model_points = base_model;
  report->moving_model_points = moving_model;
}

}  // namespace

ProcessOutcome process_scan_folder(const ProcessOptions& opt) {
  const Progress progress(opt.quiet);
  const int threads = std::max(1, opt.threads);
  StageSeconds own_seconds;
  StageSeconds& seconds = opt.running_seconds ? *opt.running_seconds : own_seconds;
  seconds = StageSeconds();
  StagedFolder staged(opt.out_dir, opt.scan_dir);  // fails early for an output folder that may not or cannot be written

  Report report;
  report.version = opt.version;
  report.folder = opt.scan_dir;
  report.units = opt.units;
  const PreparedScans prepared = read_and_prepare(opt, threads, progress, &seconds, &report);
  const double spacing = prepared.spacing, noise = prepared.noise;
  const double match_distance = 2.0 * spacing + 4.0 * noise;  // same surface, point to point
  Analysis chosen = analyse_with_other_roots(prepared, match_distance, threads, progress, &seconds, &report);
  report_joint(progress, &chosen, &report);
  const std::string& no_joint = chosen.no_joint;
  const std::vector<Scan>& scans = chosen.scans;
  // Without a joint every point is the base's, and the moving part's fit 0.
  const PartFit fit_base = no_joint.empty() ? chosen.fit_base : timed(&seconds.estimate, [&] {
    return part_fit(scans, chosen.labels, kBase, chosen.T_ref_from_base, match_distance, threads);
  });
  const PartFit fit_moving = no_joint.empty() ? chosen.fit_moving
                                              : PartFit{std::vector<double>(scans.size(), 0.0),
                                                        std::vector<double>(scans.size(), 0.0)};
  report.quality.noise_sigma = noise;
  report.quality.chain_agreement = chosen.chain_agreement;
  report.quality.max_fit_rms = max_fit_rms(chosen.chain_agreement, noise);
  report.quality.min_overlap = kMinOverlapFraction;

  // 7. the labels of every input point, part meshes and files.
  progress.report("mesh", "labels of every point, part meshes and axis overlay");
  const int n = static_cast<int>(scans.size());
  std::vector<const FullScan*> full_of(n);  // each placed scan as read
  std::vector<double> full_spacings;
  for (int i = 0; i < n; ++i) {
    const auto k = std::find_if(prepared.scans.begin(), prepared.scans.end(),
                                [&](const Scan& s) { return s.file == scans[i].file; });
    full_of[i] = &prepared.full[k - prepared.scans.begin()];
    full_spacings.push_back(full_of[i]->spacing);
  }
  std::nth_element(full_spacings.begin(), full_spacings.begin() + n / 2, full_spacings.end());
  const ScanLabels labels_full = timed(&seconds.mesh, [&] {
    return label_every_point(chosen, full_of, match_distance, threads, &report);
  });
  report_scans(chosen, full_of, labels_full, fit_base, fit_moving, &report);
  ProcessOutputs out = timed(&seconds.mesh, [&] {
    return part_outputs(scans, full_of, labels_full, chosen.labels, chosen.order, chosen.T_ref_from_base,
                        chosen.T_ref_from_moving, report.joint, spacing, full_spacings[n / 2]);
  });
  out.report = report;
  progress.report("write", opt.out_dir);
  timed(&seconds.write, [&] {
    write_process_outputs(staged, out);
    staged.commit();
  });
  progress.report("done", report.joint.has_axis ? report.joint.type + " joint, range " +
                                                      fmt(report.joint.angle_range_deg, 1) + " deg"
                                                : "no joint");
  return {report, no_joint, seconds};
}

}  // namespace jointscan::pipeline
