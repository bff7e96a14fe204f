#pragma once
// Stage 5 of `jointscan process` (process.hpp): the moving part tracked across the scans, and
// each part's poses refined against the other scans' points of it. Internal to the pipeline
// library.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "jointscan/pipeline/progress.hpp"
#include "jointscan/segmentation/motion_segmentation.hpp"
#include "scan_points.hpp"

namespace jointscan::pipeline {

// Every scan's points of one part, an even subsample of each (scan frames).
std::vector<PointCloud> part_subsamples(const std::vector<Scan>& scans, const segmentation::ScanLabels& labels,
                                        std::int32_t part);

// The other scans' points of a part under their poses, merged (the reference frame): scan i's
// model of the part, leave-one-out so that a scan's own points do not hold it where it is.
PointCloud leave_one_out_model(const std::vector<PointCloud>& parts,
                               const std::vector<Eigen::Isometry3d>& T_ref_from_scan, int i);

// At least this fraction of the scans with their moving part lost (not found by the tracking,
// or put off its tracked pose by the joint by more than the match distance): no joint.
constexpr double kMaxOutlierPoseFraction = 0.25;

// The moving part's pose in every scan (*T_ref_from_moving_out, set where the part is found,
// the reference's to the identity): robust ICP of each scan's moving points (outward from the
// reference) against the model merged from the scans before it, started from no joint
// motion, from the neighbour's joint motion and from that extrapolated by its own step, and
// for the reference's neighbours from turns about the parts' line of contact (contact_turns).
// A scan whose moving points the best start puts less than kMinOverlapFraction on the model
// shows a surface of the part the others do not (a door seen from its inside once it opened
// past the sensor's line of sight): not found, kept out of the model and of later scans'
// starts, and named in a warning.
struct TrackedPart {
  std::vector<char> found;  // per scan (the reference's is set)
  std::string no_joint;     // why there is no joint (not found in kMaxOutlierPoseFraction of the scans), or ""
};
TrackedPart track_moving_part(const std::vector<Scan>& scans, const segmentation::ScanLabels& labels, int r,
                            const std::vector<Eigen::Isometry3d>& T_ref_from_base, double spacing,
                            double match_distance, int threads, const Progress& progress,
                            std::vector<Eigen::Isometry3d>* T_ref_from_moving_out,
                            std::vector<std::string>* warnings);

// The refinement after the tracking: scan i's points of one part registered to its leave-one-out model
// of the part. The gauge is fixed afterwards so that the reference's pose is the identity: the
// part model frame is the reference scan's frame.
void refine_part_poses(const std::vector<Scan>& scans, const segmentation::ScanLabels& labels, std::int32_t part,
                       int r, int threads, double match_distance,
                       std::vector<Eigen::Isometry3d>* T_ref_from_scan);

// Per scan, how well its final pose puts its points of a part on the other scans' points of
// it: the RMS point-to-plane distance (the nearest model point's normal) over the points within
// the match distance of the leave-one-out model, and the fraction of its points that are
// (its overlap); both 0 for a scan without such points.
struct PartFit {
  std::vector<double> rms, overlap;  // per scan
};
PartFit part_fit(const std::vector<Scan>& scans, const segmentation::ScanLabels& labels, std::int32_t part,
                 const std::vector<Eigen::Isometry3d>& T_ref_from_scan, double match_distance, int threads);

// The fit check on the result's scans (`order`): the worst part of any of them whose fit is
// beyond `max_rms` (a part slid along a surface it shares with the other part, a door flush
// with its frame, leaves more), or, where none is, the first part with at least kMinScanPoints
// points (`points[scan]`, base and moving) of which fewer than `min_overlap` lie on the other
// scans' points of it (an RMS over the few that do says nothing). worst_scan -1 when every fit
// holds (report.json's quality.scans[].fit_held).
struct FitCheck {
  int worst_scan = -1;
  bool worst_is_base = false;
  double worst_rms = 0;
  bool off_the_others = false;  // the failing part's overlap, not its RMS
};
FitCheck fit_check(const PartFit& base, const PartFit& moving, const std::vector<std::size_t>& base_points,
                   const std::vector<std::size_t>& moving_points, const std::vector<int>& order, double max_rms,
                   double min_overlap);

}  // namespace jointscan::pipeline
