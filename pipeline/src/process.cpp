#include "jointscan/pipeline/process.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "jointscan/errors.hpp"
#include "jointscan/pipeline/joint_estimate.hpp"
#include "jointscan/pipeline/joint_refinement.hpp"
#include "jointscan/pipeline/mesh.hpp"
#include "jointscan/pipeline/output_folder.hpp"
#include "jointscan/pipeline/progress.hpp"
#include "jointscan/pipeline/scan_folder.hpp"
#include "jointscan/registration/global_alignment.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/registration/prepared_target.hpp"
#include "jointscan/registration/robust_icp.hpp"
#include "jointscan/segmentation/motion_segmentation.hpp"
#include "jointscan/segmentation/parallel_for.hpp"

namespace jointscan::pipeline {

namespace {

using registration::PreparedTarget;
using registration::RegistrationResult;
using segmentation::kBase;
using segmentation::kMoving;
using segmentation::kUnassigned;
using segmentation::ScanLabels;

constexpr std::size_t kMinScanPoints = 100;
// A scan whose best alignment puts fewer of its points on its neighbouring scan than this does
// not overlap it (a correct alignment of the dominant part alone typically scores 0.3 to 0.9).
constexpr double kMinOverlapFraction = 0.1;
// Fewer moving points than this fraction of all points: no second part.
constexpr double kMinMovingFraction = 0.01;
// Joint motion below this rotation range (or within 5 rotation-noise sigmas) is no motion.
constexpr double kMinJointRangeDeg = 1.0;
// Below this range the axis is weakly determined (the paper's hard case is ~30 deg).
constexpr double kSmallJointRangeDeg = 15.0;
// At least this fraction of the scans whose moving part the joint puts off its tracked pose (by
// more than the match distance): no joint.
constexpr double kMaxOutlierPoseFraction = 0.25;
// A joint whose poses move the moving part (RMS over the scans it explains) by more than this
// many match distances from its tracked poses does not explain them: the tracking put the part
// on its surfaces, the joint would put it off them (good tracking: a tenth of one).
constexpr double kMaxJointResidualMatches = 1.0;
// An axis whose point the part poses fix only to this fraction of the object's size (1 sigma,
// of the reference scan's bounding-box diagonal) is no result: a helical or cylindrical joint
// fits the poses of a failed tracking with an axis anywhere (good tracking: under 1%).
constexpr double kMaxAxisPointSigmaFraction = 0.05;
// Registration works on an even subsample of each cloud: its result is a transform, and a few
// thousand points determine it as well as all of them (the labels come from segmentation).
constexpr std::size_t kRegistrationPoints = 4000;
// The joint refinement's points per part and scan (joint_refinement.hpp): it solves for all
// scans' poses at once, and half the registration's points per part fix them as well.
constexpr std::size_t kRefinementPoints = kRegistrationPoints / 2;
// An ICP that stops unconverged is continued from where it stopped at most this often.
constexpr int kMaxRegistrationRestarts = 2;
// The global pre-alignment is tried only when the ICP leaves more than 40% of the source off
// the target.
constexpr double kConfidentOverlap = 0.6;
// maximise_overlap: points it scores, its smallest step (in match distances), its budget.
constexpr std::size_t kOverlapPoints = 1000;
constexpr double kOverlapFinalStep = 0.1;
constexpr int kMaxOverlapEvaluations = 150;

const Rgb kBaseColor{70, 130, 180}, kMovingColor{230, 120, 40}, kUnassignedColor{160, 160, 160},
    kAxisColor{220, 30, 30};

struct Scan {
  std::string file;
  PointCloud cloud;  // own frame, with unit normals facing the sensor origin
  double spacing = 0, noise = 0;
};

// The points (with normals) of `cloud` whose index passes `keep`, in its own frame.
template <class Keep>
PointCloud points_where(const PointCloud& cloud, Keep keep) {
  PointCloud out;
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    if (!keep(k)) continue;
    out.points.push_back(cloud.points[k]);
    out.normals.push_back(cloud.normals[k]);
  }
  return out;
}

// Scan i's points of one part.
PointCloud part_points(const PointCloud& cloud, const std::vector<std::int32_t>& labels,
                       std::int32_t part) {
  return points_where(cloud, [&](std::size_t k) { return labels[k] == part; });
}

// Every k-th point (with its normal), k chosen so that at most `max_points` remain.
PointCloud subsample(const PointCloud& cloud, std::size_t max_points) {
  const std::size_t stride = (cloud.size() + max_points - 1) / std::max<std::size_t>(1, max_points);
  if (stride <= 1) return cloud;
  return points_where(cloud, [&](std::size_t k) { return k % stride == 0; });
}

// The points where `mask` is set (points_on's masks).
PointCloud part_points(const PointCloud& cloud, const std::vector<std::uint8_t>& mask) {
  return points_where(cloud, [&](std::size_t k) { return mask[k] == 1; });
}

void append_points(PointCloud& model, const PointCloud& part, const Eigen::Isometry3d& T) {
  for (std::size_t k = 0; k < part.size(); ++k) {
    model.points.push_back(T * part.points[k]);
    model.normals.push_back(T.linear() * part.normals[k]);
  }
}

// Scans in order of distance from the reference (r+1, r-1, r+2, ...), reference excluded,
// and the neighbour of each towards the reference.
std::vector<int> outward_order(int n, int r) {
  std::vector<int> order;
  for (int d = 1; d < n; ++d) {
    if (r + d < n) order.push_back(r + d);
    if (r - d >= 0) order.push_back(r - d);
  }
  return order;
}
int towards_reference(int i, int r) { return i > r ? i - 1 : i + 1; }
// The nearest scan towards the reference from i that is `kept` (the reference always is).
int kept_towards_reference(int i, int r, const std::vector<char>& kept) {
  int nb = towards_reference(i, r);
  while (!kept[nb]) nb = towards_reference(nb, r);
  return nb;
}

registration::TargetOptions target_options(int threads) {
  registration::TargetOptions o;
  o.use_file_normals = true;
  o.threads = threads;
  return o;
}

// Per point of `source` mapped by T_target_from_source: the squared distance to its nearest
// target point, infinity where the target has none within `max_distance` (every caller only
// asks whether a point is near: the bounded search skips the far ones' long descents).
std::vector<double> nearest_squared_distances(const PointCloud& source, const PreparedTarget& target,
                                              const Eigen::Isometry3d& T_target_from_source,
                                              double max_distance) {
  std::vector<Eigen::Vector3d> queries(source.size());
  for (std::size_t k = 0; k < source.size(); ++k) queries[k] = T_target_from_source * source.points[k];
  std::vector<int> index;
  std::vector<double> d2;
  target.nearest_within(queries, max_distance, &index, &d2, 1);
  return d2;
}

// Per point of `source`: does T_target_from_source put it within `distance` of a target point?
std::vector<std::uint8_t> points_on(const PointCloud& source, const PreparedTarget& target,
                                    const Eigen::Isometry3d& T_target_from_source, double distance) {
  const std::vector<double> d2 = nearest_squared_distances(source, target, T_target_from_source, distance);
  std::vector<std::uint8_t> on(source.size());
  for (std::size_t k = 0; k < source.size(); ++k) on[k] = d2[k] <= distance * distance;
  return on;
}

std::size_t count_set(const std::vector<std::uint8_t>& mask) {
  return static_cast<std::size_t>(std::count(mask.begin(), mask.end(), std::uint8_t{1}));
}

// Fraction of `source` points that T_target_from_source puts within `distance` of a target
// point: the score of an alignment, independent of the ICP's own (annealed) inlier scale.
double matched_fraction(const PointCloud& source, const PreparedTarget& target,
                        const Eigen::Isometry3d& T_target_from_source, double distance) {
  if (source.size() == 0) return 0.0;
  return static_cast<double>(count_set(points_on(source, target, T_target_from_source, distance))) /
         source.size();
}

struct Fit {
  Eigen::Isometry3d T_target_from_source = Eigen::Isometry3d::Identity();
  double score = -1;  // matched_fraction
};

// Soft overlap of `source` with the target at pose T: sum over source points of
// max(0, 1 - d^2 / D^2), d the distance to the nearest target point, D = `distance`.
double soft_overlap(const PointCloud& source, const PreparedTarget& target,
                    const Eigen::Isometry3d& T_target_from_source, double distance) {
  double score = 0;
  for (double d2 : nearest_squared_distances(source, target, T_target_from_source, distance))
    score += std::max(0.0, 1.0 - d2 / (distance * distance));
  return score;
}

// The centroid of a set of points and their RMS distance from it (zero for no points).
struct Spread {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms_radius = 0;
};
Spread spread_of(const std::vector<Eigen::Vector3d>& points) {
  Spread s;
  if (points.empty()) return s;
  for (const auto& p : points) s.centroid += p;
  s.centroid /= static_cast<double>(points.size());
  double radius2 = 0;
  for (const auto& p : points) radius2 += (p - s.centroid).squaredNorm();
  s.rms_radius = std::sqrt(radius2 / points.size());
  return s;
}

// Pattern search (Hooke-Jeeves style: +-step along each of 3 translations and 3 rotations
// about the source centroid, step halved when no move helps) for the pose of greatest
// soft_overlap near T. The robust ICP drops pairs on the target's edge, so sliding along a
// plane (a flat door) costs it nothing and it stops wherever its start left it; the overlap
// does see a part hanging over an edge, and brings it back.
Eigen::Isometry3d maximise_overlap(const PointCloud& source, const PreparedTarget& target,
                                   Eigen::Isometry3d T, double distance) {
  const PointCloud sample = subsample(source, kOverlapPoints);
  if (sample.size() == 0) return T;
  const Spread spread = spread_of(sample.points);
  const Eigen::Vector3d& centroid = spread.centroid;
  const double radius = std::max(distance, spread.rms_radius);
  double best = soft_overlap(sample, target, T, distance);
  double step = distance;  // translation; rotations by step / radius
  for (int evaluations = 0; step > kOverlapFinalStep * distance && evaluations < kMaxOverlapEvaluations;) {
    bool moved = false;
    for (int axis = 0; axis < 6; ++axis)
      for (double sign : {1.0, -1.0}) {
        Eigen::Isometry3d move = Eigen::Isometry3d::Identity();
        const Eigen::Vector3d c = T * centroid, e = Eigen::Vector3d::Unit(axis % 3);
        if (axis < 3) {
          move.translation() = sign * step * e;
        } else {
          move.linear() = Eigen::AngleAxisd(sign * step / radius, e).toRotationMatrix();
          move.translation() = c - move.linear() * c;
        }
        const Eigen::Isometry3d candidate = move * T;
        const double score = soft_overlap(sample, target, candidate, distance);
        ++evaluations;
        if (score > best) {
          best = score;
          T = candidate;
          moved = true;
        }
      }
    if (!moved) step *= 0.5;
  }
  return T;
}

// The robust ICP from each start; the result with the best score, its overlap then maximised
// and the ICP run once more from there (see maximise_overlap). `source_noise` is the sensor
// noise of the scan `source` comes from (Scan::noise), so that no call re-estimates it. The
// starts run on `threads` threads (the result does not depend on it: ties go to the first).
Fit best_registration(const PointCloud& source, double source_noise, const PreparedTarget& target,
                      const std::vector<Eigen::Isometry3d>& starts, double match_distance,
                      Fit best = {}, int threads = 1) {
  registration::RegistrationOptions options;
  options.threads = 1;
  options.source_noise_sigma = source_noise;
  auto run = [&](const Eigen::Isometry3d& start) {
    RegistrationResult r = registration::register_robust(source, target, start, options);
    // From a far start the annealing can use up the iterations while the pose still moves:
    // continue from where it stopped.
    for (int more = 0; more < kMaxRegistrationRestarts && !r.converged; ++more)
      r = registration::register_robust(source, target, r.T_target_from_source, options);
    return Fit{r.T_target_from_source,
               matched_fraction(source, target, r.T_target_from_source, match_distance)};
  };
  const double incoming = best.score;
  std::vector<Fit> fits(starts.size());
  segmentation::parallel_for(static_cast<int>(starts.size()), threads, [&](int k) { fits[k] = run(starts[k]); });
  for (const Fit& fit : fits)
    if (fit.score > best.score) best = fit;
  if (best.score > incoming) {
    const Fit polished = run(maximise_overlap(source, target, best.T_target_from_source, match_distance));
    if (polished.score >= best.score) best = polished;
  }
  return best;
}

// The global pre-alignment of `coarse_source` onto `coarse_target`, refined by the robust ICP
// of `source` on `target`; replaces `fit` when it scores better. Skipped when `fit` already
// puts kConfidentOverlap of the source on the target (a symmetric or partial global match
// could otherwise outscore a right but partial overlap).
Fit better_with_global(const PointCloud& source, double source_noise, const PointCloud& coarse_source,
                       const PreparedTarget& target, const PointCloud& coarse_target,
                       double match_distance, Fit fit) {
  registration::GlobalAlignmentOptions global;
  global.threads = 1;
  if (fit.score >= kConfidentOverlap) return fit;  // the ICP from the given starts found it
  const auto coarse = registration::align_globally(coarse_source, coarse_target, global);
  if (!coarse.found) return fit;
  return best_registration(source, source_noise, target, {coarse.T_target_from_source}, match_distance, fit);
}

std::size_t count_label(const std::vector<std::int32_t>& labels, std::int32_t part) {
  return static_cast<std::size_t>(std::count(labels.begin(), labels.end(), part));
}

std::string fmt(double v, int precision = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

// Every scan's points of one part, an even subsample of each (scan frames).
std::vector<PointCloud> part_subsamples(const std::vector<Scan>& scans, const ScanLabels& labels, std::int32_t part) {
  std::vector<PointCloud> parts;
  for (std::size_t i = 0; i < scans.size(); ++i)
    parts.push_back(subsample(part_points(scans[i].cloud, labels[i], part), kRegistrationPoints));
  return parts;
}

// The other scans' points of a part under their poses, merged (the reference frame): scan i's
// model of the part, leave-one-out so that a scan's own points do not hold it where it is.
PointCloud leave_one_out_model(const std::vector<PointCloud>& parts,
                               const std::vector<Eigen::Isometry3d>& T_ref_from_scan, int i) {
  PointCloud model;
  for (std::size_t j = 0; j < parts.size(); ++j)
    if (static_cast<int>(j) != i) append_points(model, parts[j], T_ref_from_scan[j]);
  return model;
}

// Stage 5, the refinement: scan i's points of one part registered to its leave-one-out model
// of the part. The gauge is fixed afterwards so that the reference's pose is the identity: the
// part model frame is the reference scan's frame.
void refine_part_poses(const std::vector<Scan>& scans, const ScanLabels& labels, std::int32_t part,
                       int r, int threads, double match_distance,
                       std::vector<Eigen::Isometry3d>* T_ref_from_scan) {
  const int n = static_cast<int>(scans.size());
  const std::vector<PointCloud> parts = part_subsamples(scans, labels, part);
  std::vector<Eigen::Isometry3d> refined = *T_ref_from_scan;
  segmentation::parallel_for(n, threads, [&](int i) {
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

// Per scan, how well its final pose puts its points of a part on the other scans' points of
// it: the RMS point-to-plane distance (the nearest model point's normal) over the points within
// the match distance of the leave-one-out model; 0 for a scan without such points.
std::vector<double> part_fit_rms(const std::vector<Scan>& scans, const ScanLabels& labels, std::int32_t part,
                                 const std::vector<Eigen::Isometry3d>& T_ref_from_scan, double match_distance,
                                 int threads) {
  const int n = static_cast<int>(scans.size());
  const std::vector<PointCloud> parts = part_subsamples(scans, labels, part);
  std::vector<double> rms(n, 0.0);
  segmentation::parallel_for(n, threads, [&](int i) {
    const PointCloud model = leave_one_out_model(parts, T_ref_from_scan, i);
    if (parts[i].size() == 0 || model.size() < kMinScanPoints) return;
    const PreparedTarget target(model, target_options(1));
    std::vector<Eigen::Vector3d> queries;
    for (const auto& p : parts[i].points) queries.push_back(T_ref_from_scan[i] * p);
    std::vector<int> index;
    std::vector<double> d2;
    target.nearest_within(queries, match_distance, &index, &d2, 1);
    double sum2 = 0;
    std::size_t count = 0;
    for (std::size_t k = 0; k < queries.size(); ++k)
      if (index[k] >= 0) sum2 += std::pow(model.normals[index[k]].dot(queries[k] - model.points[index[k]]), 2), ++count;
    if (count > 0) rms[i] = std::sqrt(sum2 / count);
  });
  return rms;
}

// Joint motions to start the first tracking step from, where no neighbour's joint motion is
// known yet: turns by +-15, +-30, +-45 deg about lines through the centroid of the contact
// between the parts in the reference scan (moving points within `contact_distance` of a base
// point), along each principal direction of that contact. A hinge touches its base along its
// axis (a line of contact), a door closed in its frame along its rim (whose longest principal
// direction is the hinge side); a turn about a parallel line is a few ICP steps from the truth.
std::vector<Eigen::Isometry3d> contact_turns(const PointCloud& base, const PointCloud& moving,
                                             double contact_distance) {
  if (base.size() < kMinScanPoints || moving.size() < kMinScanPoints) return {};
  const PreparedTarget target(base, target_options(1));
  const std::vector<double> d2 =
      nearest_squared_distances(moving, target, Eigen::Isometry3d::Identity(), contact_distance);
  std::vector<Eigen::Vector3d> contact;
  for (std::size_t k = 0; k < moving.size(); ++k)
    if (std::isfinite(d2[k])) contact.push_back(moving.points[k]);
  if (contact.size() < 3) contact = moving.points;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : contact) c += p;
  c /= static_cast<double>(contact.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : contact) covariance += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  std::vector<Eigen::Isometry3d> turns;
  for (int axis = 0; axis < 3; ++axis)
    for (double deg : {15.0, -15.0, 30.0, -30.0, 45.0, -45.0}) {
      Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
      G.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, eigen.eigenvectors().col(axis)).toRotationMatrix();
      G.translation() = c - G.linear() * c;
      turns.push_back(G);
    }
  return turns;
}

// Starts for the motion of the part that a link between scans i and nb did not follow: the
// link's T_nb_from_i after turns of scan i about the contact between the points it puts on nb
// and those it leaves off (contact_turns: a joint step is a turn about such a line).
std::vector<Eigen::Isometry3d> turned_link_starts(const PointCloud& cloud_i, const PreparedTarget& target_nb,
                                                  const Eigen::Isometry3d& T_nb_from_i, double spacing,
                                                  double match_distance) {
  const std::vector<std::uint8_t> on = points_on(cloud_i, target_nb, T_nb_from_i, match_distance);
  const PointCloud off = points_where(cloud_i, [&](std::size_t k) { return on[k] == 0; });
  std::vector<Eigen::Isometry3d> starts;
  for (const auto& G : contact_turns(subsample(part_points(cloud_i, on), 4 * kRegistrationPoints),
                                     subsample(off, kRegistrationPoints), 3.0 * spacing))
    starts.push_back(T_nb_from_i * G);
  return starts;
}

// Scan points of each part for the joint refinement (an even subsample of each).
PartSamples part_samples(const PointCloud& cloud, const std::vector<std::int32_t>& labels) {
  return {subsample(part_points(cloud, labels, kBase), kRefinementPoints),
          subsample(part_points(cloud, labels, kMoving), kRefinementPoints)};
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

}  // namespace

ProcessOutcome process_scan_folder(const ProcessOptions& opt) {
  const Progress progress(opt.quiet);
  const int threads = std::max(1, opt.threads);
  StagedFolder staged(opt.out_dir);  // fails early for an output folder that cannot be written

  // 1. read
  ScanFolder folder = read_scan_folder(opt.scan_dir, opt.reference, kMinScanPoints, progress);
  Report report;
  report.version = opt.version;
  report.folder = opt.scan_dir;
  report.warnings = folder.warnings;
  std::vector<Scan> scans(folder.files.size());
  for (std::size_t i = 0; i < scans.size(); ++i) {
    scans[i].file = folder.files[i];
    scans[i].cloud = std::move(folder.clouds[i]);
  }
  int r = folder.reference;

  // 2. geometry: spacing, normals (facing the sensor at the scan's origin), noise.
  progress.report("geometry", "normals and point spacing of " + std::to_string(scans.size()) + " scans");
  segmentation::parallel_for(static_cast<int>(scans.size()), threads, [&](int i) {
    Scan& s = scans[i];
    s.spacing = registration::estimate_point_spacing(s.cloud.points);
    const auto geometry = registration::estimate_local_geometry(s.cloud.points, 12,
                                                                Eigen::Vector3d::Zero(), 1);
    s.cloud.normals = geometry.normals;
    s.noise = geometry.noise_sigma;
  });
  std::vector<double> spacings, noises;
  for (const auto& s : scans) {
    spacings.push_back(s.spacing);
    noises.push_back(s.noise);
  }
  std::nth_element(spacings.begin(), spacings.begin() + spacings.size() / 2, spacings.end());
  std::nth_element(noises.begin(), noises.begin() + noises.size() / 2, noises.end());
  const double spacing = spacings[spacings.size() / 2];
  const double noise = noises[noises.size() / 2];

  // 3. align every scan's dominant part onto the reference along a chain: each scan is
  // registered to its neighbour towards the reference, where both the repositioning and the
  // joint step are smallest (robust ICP from the identity and from the global pre-alignment,
  // the larger fraction of points on the neighbour wins), then once more to the points of the
  // neighbour that its own link put on the chained part, so that every link follows the same
  // part; the poses compose along the chain. The chained part (the one that dominates the
  // reference's first link) is the base.
  int n = static_cast<int>(scans.size());
  const double match_distance = 2.0 * spacing + 4.0 * noise;  // same surface, point to point
  std::vector<Eigen::Isometry3d> T_ref_from_base(n, Eigen::Isometry3d::Identity());
  {
    std::vector<PreparedTarget> targets;
    targets.reserve(n);
    for (int i = 0; i < n; ++i) targets.emplace_back(scans[i].cloud, target_options(threads));
    const std::vector<int> order = outward_order(n, r);
    auto link = [&](int i, int nb) {
      const PointCloud source = subsample(scans[i].cloud, kRegistrationPoints);
      const Fit fit =
          best_registration(source, scans[i].noise, targets[nb], {Eigen::Isometry3d::Identity()}, match_distance);
      return better_with_global(source, scans[i].noise, subsample(scans[i].cloud, 4 * kRegistrationPoints), targets[nb],
                                subsample(scans[nb].cloud, 4 * kRegistrationPoints), match_distance, fit);
    };
    // Also each scan straight onto the reference from the identity: the object may have been
    // put back near its place each time, so that neighbours lie further apart than either
    // lies from the reference.
    std::vector<Fit> links(n), direct(n);
    segmentation::parallel_for(static_cast<int>(order.size()), threads, [&](int o) {
      const int i = order[o];
      progress.scan("align", i, n, scans[i].file);
      links[i] = link(i, towards_reference(i, r));
      direct[i] = best_registration(subsample(scans[i].cloud, kRegistrationPoints), scans[i].noise, targets[r],
                                    {Eigen::Isometry3d::Identity()}, match_distance);
    });
    std::vector<std::vector<std::uint8_t>> on_chain(n);  // each scan's points on the chained part
    std::vector<char> placed(n, 0);
    placed[r] = 1;
    std::vector<std::string> apart;
    for (int i : order) {
      const int nb = kept_towards_reference(i, r, placed);  // skip scans left out
      if (nb != towards_reference(i, r)) links[i] = link(i, nb);
      if (links[i].score < kMinOverlapFraction) {
        apart.push_back(scans[i].file + " (" + fmt(100 * std::max(0.0, links[i].score), 0) +
                        "% of its points on " + scans[nb].file + ")");
        continue;
      }
      placed[i] = 1;
      Eigen::Isometry3d T_nb_from_i = links[i].T_target_from_source;
      // The link's motion explains these of nb's points.
      const std::vector<std::uint8_t> explained_nb =
          points_on(scans[nb].cloud, targets[i], T_nb_from_i.inverse(), match_distance);
      if (on_chain[nb].empty()) on_chain[nb] = explained_nb;  // the reference: its first link names the parts
      const PointCloud chained = part_points(scans[nb].cloud, on_chain[nb]);
      if (chained.size() >= kMinScanPoints) {
        const PreparedTarget part(chained, target_options(1));
        const PointCloud source = subsample(scans[i].cloud, kRegistrationPoints);
        // From the link and from the direct alignment, each refined on the chained part.
        Fit fit = best_registration(source, scans[i].noise, part, {T_nb_from_i}, match_distance);
        if (nb != r) {
          const Fit via_reference = best_registration(
              source, scans[i].noise, part, {T_ref_from_base[nb].inverse() * direct[i].T_target_from_source}, match_distance);
          if (via_reference.score > fit.score) fit = via_reference;
        }
        // A link that leaves most of nb's chained points unexplained followed the other part:
        // the chained part's motion is a joint step away.
        std::size_t chained_explained = 0;
        for (std::size_t k = 0; k < explained_nb.size(); ++k) chained_explained += explained_nb[k] & on_chain[nb][k];
        if (2 * chained_explained < chained.size())
          fit = best_registration(source, scans[i].noise, part,
                                turned_link_starts(scans[i].cloud, targets[nb], links[i].T_target_from_source,
                                                   spacing, match_distance),
                                match_distance, fit, threads);
        T_nb_from_i = fit.T_target_from_source;
        on_chain[i] = points_on(scans[i].cloud, part, T_nb_from_i, match_distance);
      } else {
        on_chain[i] = points_on(scans[i].cloud, targets[nb], T_nb_from_i, match_distance);
      }
      T_ref_from_base[i] = T_ref_from_base[nb] * T_nb_from_i;
    }
    if (!apart.empty()) {
      std::string list;
      for (const auto& a : apart) list += (list.empty() ? "" : ", ") + a;
      if (n - static_cast<int>(apart.size()) < 2)
        throw NoResultError("the scans do not overlap each other: " + list);
      const std::string w = "skipped scans that do not overlap their neighbouring scan: " + list;
      progress.warn(w);
      report.warnings.push_back(w);
      std::vector<Scan> kept;
      std::vector<Eigen::Isometry3d> kept_base;
      for (int i = 0; i < n; ++i) {
        if (!placed[i]) continue;
        if (i == r) r = static_cast<int>(kept.size());
        kept.push_back(std::move(scans[i]));
        kept_base.push_back(T_ref_from_base[i]);
      }
      scans = std::move(kept);
      T_ref_from_base = std::move(kept_base);
      n = static_cast<int>(scans.size());
    }
  }

  // 4. segment by differencing against every other scan.
  progress.report("segment", "motion evidence over " + std::to_string(n * (n - 1)) + " scan pairs");
  segmentation::SegmentationScale scale;
  scale.point_spacing = spacing;
  scale.surface_tolerance = std::max(4.0 * noise, 0.5 * spacing);
  std::vector<segmentation::ScanGeometry> geometry(n);
  for (int i = 0; i < n; ++i) geometry[i] = {scans[i].cloud.points, scans[i].cloud.normals};
  const segmentation::MotionSegmenter segmenter(std::move(geometry), scale, threads);
  ScanLabels labels = segmenter.label_from_base_alignment(T_ref_from_base);

  std::size_t total_points = 0, moving_points = 0;
  for (int i = 0; i < n; ++i) {
    total_points += labels[i].size();
    moving_points += count_label(labels[i], kMoving);
  }
  std::string no_joint;
  if (moving_points < kMinMovingFraction * total_points || 
      count_label(labels[r], kMoving) < kMinScanPoints)
    no_joint = "no second part found: " + fmt(100.0 * moving_points / total_points, 1) +
               "% of the points move relative to the base";

  // 5. track the moving part across scans, then alternate labels and part poses.
  std::vector<Eigen::Isometry3d> T_ref_from_moving = T_ref_from_base;
  if (no_joint.empty()) {
    PointCloud model = subsample(part_points(scans[r].cloud, labels[r], kMoving), kRegistrationPoints);
    T_ref_from_moving[r] = Eigen::Isometry3d::Identity();
    const std::vector<Eigen::Isometry3d> first_turns =
        contact_turns(subsample(part_points(scans[r].cloud, labels[r], kBase), 4 * kRegistrationPoints),
                      model, 3.0 * spacing);
    // A scan whose moving points the best start puts less than kMinOverlapFraction on the
    // model shows a surface of the part the others do not (a door seen from its inside once it
    // opened past the sensor's line of sight): not found, kept out of the model and of later
    // scans' starts.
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
    if (not_found_count >= kMaxOutlierPoseFraction * n) {
      no_joint = "the moving part was not found in " + std::to_string(not_found_count) + " of " + std::to_string(n) +
                 " scans, " + not_found + " of their moving points on the other scans' moving part: they show a "
                 "side of it that the others do not (e.g. a door seen from its inside once opened past the sensor's "
                 "line of sight), or the segmentation failed there";
    } else if (!not_found.empty()) {
      const std::string w = "the moving part was not found in " + not_found +
                            " of their moving points on the other scans' moving part; left to the joint estimate";
      progress.warn(w);
      report.warnings.push_back(w);
    }
  }
  if (no_joint.empty()) {
    // Each part's poses refined on the other scans' points of that part, labels from them.
    progress.report("refine", "part poses and labels");
    refine_part_poses(scans, labels, kBase, r, threads, match_distance, &T_ref_from_base);
    refine_part_poses(scans, labels, kMoving, r, threads, match_distance, &T_ref_from_moving);
    labels = segmenter.label_from_part_poses(T_ref_from_base, T_ref_from_moving);
  }

  // 6. the joint from the relative poses, the reference first.
  report.reference = scans[r].file;
  std::vector<int> order{r};
  for (int i = 0; i < n; ++i)
    if (i != r) order.push_back(i);
  for (int i : order) report.scans.push_back(scans[i].file);
  // The reference scan's moving points under the current labels: their centroid (reference
  // frame; the estimate's reference point, SPEC's axis point nearest it) and RMS radius about it.
  auto moving_spread = [&] { return spread_of(part_points(scans[r].cloud, labels[r], kMoving).points); };
  Spread moving_part = moving_spread();
  JointEstimate joint;
  std::vector<double> angle_deg(n, 0.0);
  if (no_joint.empty()) {
    auto estimate = [&] {
      std::vector<RigidPose> poses;
      for (int i : order) {
        const Eigen::Isometry3d T_base_from_moving = T_ref_from_base[i] * T_ref_from_moving[i].inverse();
        poses.push_back({T_base_from_moving.linear(), T_base_from_moving.translation()});
      }
      progress.report("estimate", "joint from " + std::to_string(poses.size()) + " relative poses");
      return estimate_joint(poses, moving_part.centroid);
    };
    joint = estimate();
    // The part poses refined under the joint (joint_refinement.hpp), on the scans whose poses
    // it explains (a scan whose part the tracking lost would be laundered into a wrong joint
    // value), and labels from them; then both parts' poses refined free of the joint on every
    // scan, for the estimate: its error bars need poses that scatter as the scans do.
    std::vector<int> explained;  // scans, the reference first
    for (std::size_t k = 0; k < order.size(); ++k)
      if (!is_outlier(joint, k)) explained.push_back(order[k]);
    const std::optional<ScrewFamily> family = screw_family(joint.type);
    JointRefinementOptions together;
    together.match_distance = match_distance;
    together.residual_scale = scale.surface_tolerance;
    together.threads = threads;
    if (family && explained.size() >= 3 && explained[0] == r) {
      progress.report("constrain", "part poses of " + std::to_string(explained.size()) + " scans under the " +
                                       joint.type + " joint");
      std::vector<PartSamples> samples;
      std::vector<Eigen::Isometry3d> base, moving;
      for (int i : explained) {
        samples.push_back(part_samples(scans[i].cloud, labels[i]));
        base.push_back(T_ref_from_base[i]);
        moving.push_back(T_ref_from_moving[i]);
      }
      const JointRefinement refined = refine_with_joint(
          samples, 0, base, moving, {*family, joint.axis_base, joint.center_base, 0.0}, together);
      for (std::size_t k = 0; k < explained.size(); ++k) {
        T_ref_from_base[explained[k]] = refined.T_ref_from_base[k];
        T_ref_from_moving[explained[k]] = refined.T_ref_from_moving[k];
      }
      labels = segmenter.label_from_part_poses(T_ref_from_base, T_ref_from_moving);
    }
    progress.report("refine", "part poses of " + std::to_string(n) + " scans together");
    {
      std::vector<PartSamples> samples;
      for (int i = 0; i < n; ++i) samples.push_back(part_samples(scans[i].cloud, labels[i]));
      refine_parts_together(samples, r, together, &T_ref_from_base, &T_ref_from_moving);
    }
    moving_part = moving_spread();
    joint = estimate();
    // A prismatic joint's motion is a translation: its selection over rigid is the evidence.
    const bool translates = joint.type == "prismatic";
    const double no_motion_deg = std::max(kMinJointRangeDeg, 5.0 * joint.rotation_noise_deg);
    if (!joint.determined)
      no_joint = "no joint motion: a rigid motion explains the part poses as well as any joint "
                 "(the moving part turns by " + fmt(joint.angle_range_deg) +
                 " deg over the scans, pose noise " + fmt(joint.rotation_noise_deg) + " deg)";
    else if (!translates && joint.angle_range_deg < no_motion_deg)
      no_joint = "no joint motion: the moving part turns by " + fmt(joint.angle_range_deg) +
                 " deg over the scans (at least " + fmt(no_motion_deg) + " deg needed)";
    for (std::size_t k = 0; k < order.size(); ++k) angle_deg[order[k]] = joint.angles_deg[k];
    if (no_joint.empty()) {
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
      if (lost_count >= kMaxOutlierPoseFraction * order.size()) {
        no_joint = "no joint explains the part poses: the best fit (" + joint.type + ") puts the moving part of " +
                   std::to_string(lost_count) + " of " + std::to_string(order.size()) + " scans (" + lost +
                   ") farther than " + fmt(match_distance, 6) + " from where its tracking put it, the part tracking failed";
      } else if (residual > kMaxJointResidualMatches * match_distance) {
        no_joint = "no joint explains the part poses: the best fit (" + joint.type + ") moves the moving part by " +
                   fmt(residual, 6) + " (RMS over the scans) from where its tracking put it, more than the " +
                   fmt(match_distance, 6) + " within which points count as on one surface; the part tracking failed";
      } else if (!outliers.empty()) {
        const std::string w = "the joint does not explain the part poses of " + outliers +
                              " (outliers, left out of the estimate)";
        progress.warn(w);
        report.warnings.push_back(w);
      }
    }
    if (no_joint.empty() && joint.has_axis) {
      Eigen::AlignedBox3d box;
      for (const auto& p : scans[r].cloud.points) box.extend(p);
      const double size = box.diagonal().norm();
      if (!(joint.uncertainty_center <= kMaxAxisPointSigmaFraction * size))
        no_joint = "the part poses do not determine the joint: the " + joint.type +
                   " axis's position is uncertain by " + fmt(joint.uncertainty_center, 6) + " (1 sigma, " +
                   fmt(100 * joint.uncertainty_center / size, 1) + "% of the object's size " +
                   fmt(size, 6) + "), the part tracking failed";
    }
  }
  JointReport& jr = report.joint;
  if (no_joint.empty()) {
    jr.type = joint.type;
    jr.has_axis = joint.has_axis;
    jr.axis_base = jr.axis = joint.axis_base;
    jr.center_base = jr.point = joint.center_base;
    jr.axis_moving = joint.axis_moving;
    jr.center_moving = joint.center_moving;
    jr.angle_range_deg = joint.angle_range_deg;
    jr.uncertainty_axis_deg = joint.uncertainty_axis_deg;
    jr.uncertainty_point = joint.uncertainty_center;
    for (const auto& w : joint.warnings) report.warnings.push_back("estimate: " + w);
    if (joint.type != "prismatic" && joint.angle_range_deg < kSmallJointRangeDeg) {
      const std::string w = "joint range only " + fmt(joint.angle_range_deg, 1) +
                            " deg: the axis is uncertain by " + fmt(joint.uncertainty_axis_deg) +
                            " deg (1 sigma), its point by " + fmt(joint.uncertainty_center, 6);
      progress.warn(w);
      report.warnings.push_back(w);
    }
  } else {
    progress.warn(no_joint);
    report.warnings.push_back(no_joint);
    for (auto& l : labels)
      for (auto& v : l)
        if (v == kMoving) v = kBase;
    T_ref_from_moving = T_ref_from_base;
  }
  const std::vector<double> rms_base = part_fit_rms(scans, labels, kBase, T_ref_from_base, match_distance, threads);
  const std::vector<double> rms_moving =  // 0 without a joint: no point is the moving part's then
      part_fit_rms(scans, labels, kMoving, T_ref_from_moving, match_distance, threads);

  // Per-scan records, in report order.
  std::size_t base_model = 0, moving_model = 0;
  for (int i : order) {
    ScanReport s;
    s.file = scans[i].file;
    s.joint_angle_deg = angle_deg[i];
    s.pose_base = T_ref_from_base[i].inverse();
    s.pose_moving = T_ref_from_moving[i].inverse();
    s.points = labels[i].size();
    s.points_base = count_label(labels[i], kBase);
    s.points_moving = count_label(labels[i], kMoving);
    s.rms_base = rms_base[i];
    s.rms_moving = rms_moving[i];
    base_model += s.points_base;
    moving_model += s.points_moving;
    report.scan_reports.push_back(s);
  }
  report.base_model_points = base_model;
  report.moving_model_points = moving_model;

  // 7. meshes and files.
  progress.report("mesh", "part meshes and axis overlay");
  ProcessOutputs out;
  const double max_edge = 5.0 * spacing;
  Eigen::AlignedBox3d box;
  for (int i : order) {
    const Scan& s = scans[i];
    for (std::int32_t part : {kBase, kMoving}) {
      const auto& T = part == kBase ? T_ref_from_base[i] : T_ref_from_moving[i];
      std::vector<std::uint8_t> keep(s.cloud.size());
      for (std::size_t k = 0; k < keep.size(); ++k) keep[k] = labels[i][k] == part;
      PointCloud mesh;
      if (s.cloud.has_grid()) {
        mesh = organized_mesh(s.cloud, keep, max_edge);
      } else {
        PointCloud pts = part_points(s.cloud, labels[i], part);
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
    labelled.points = scans[i].cloud.points;
    labelled.labels = labels[i];
    labelled.colors.resize(labelled.size());
    for (std::size_t k = 0; k < labelled.size(); ++k)
      labelled.colors[k] = labels[i][k] == kBase     ? kBaseColor
                           : labels[i][k] == kMoving ? kMovingColor
                                                     : kUnassignedColor;
    out.labelled_scans.emplace_back(scans[i].file, std::move(labelled));
  }
  out.report = report;
  progress.report("write", opt.out_dir);
  write_process_outputs(staged, out);
  staged.commit();
  progress.report("done", jr.has_axis ? jr.type + " joint, range " + fmt(jr.angle_range_deg, 1) + " deg"
                                       : "no joint");
  return {report, no_joint};
}

}  // namespace jointscan::pipeline
