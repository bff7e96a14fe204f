#pragma once
// Registration as the stages of `jointscan process` use it (process.hpp, stages 3 and 5): the
// robust ICP from several starts, each result scored by the fraction of source points it puts
// on the target, the best one's overlap maximised and the ICP run once more from there; the
// global pre-alignment where no start scores well; and the starts that a joint step suggests.
// Internal to the pipeline library.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/registration/prepared_target.hpp"

namespace jointscan::pipeline {

using registration::PreparedTarget;

// A scan whose best alignment puts fewer of its points on its neighbouring scan than this does
// not overlap it (a correct alignment of the dominant part alone typically scores 0.3 to 0.9).
constexpr double kMinOverlapFraction = 0.1;
// Registration works on an even subsample of each cloud: its result is a transform, and a few
// thousand points determine it as well as all of them (the labels come from segmentation).
constexpr std::size_t kRegistrationPoints = 4000;

// Targets that keep the scans' own (sensor-facing) normals, searched on `threads` threads.
registration::TargetOptions target_options(int threads);

// Per point of `source`: does T_target_from_source put it within `distance` of a target point?
std::vector<std::uint8_t> points_on(const PointCloud& source, const PreparedTarget& target,
                                    const Eigen::Isometry3d& T_target_from_source, double distance);

// How closely T_model_from_source puts `source` on `model` (prepared as `target`): over the
// source points within `distance` of a model point, the RMS point-to-plane distance (the
// nearest model point's normal) and its robust counterpart 1.4826 x the median absolute one
// (which points of another surface within the distance do not inflate), and the fraction of
// the source points within it (all 0 for none).
struct SurfaceFit {
  double rms = 0, robust_sigma = 0, overlap = 0;
};
SurfaceFit surface_fit(const PointCloud& source, const PointCloud& model, const PreparedTarget& target,
                       const Eigen::Isometry3d& T_model_from_source, double distance);

struct Fit {
  Eigen::Isometry3d T_target_from_source = Eigen::Isometry3d::Identity();
  double score = -1;  // fraction of the source points within the match distance of the target
};

// The robust ICP from each start; the result with the best score, its overlap then maximised
// and the ICP run once more from there (see maximise_overlap). `source_noise` is the sensor
// noise of the scan `source` comes from (Scan::noise), so that no call re-estimates it. The
// starts run on `threads` threads (the result does not depend on it: ties go to the first).
Fit best_registration(const PointCloud& source, double source_noise, const PreparedTarget& target,
                      const std::vector<Eigen::Isometry3d>& starts, double match_distance,
                      Fit best = {}, int threads = 1);

// The global pre-alignment of `coarse_source` onto `coarse_target`, refined by the robust ICP
// of `source` on `target`; replaces `fit` when it scores better. Skipped when `fit` already
// puts kConfidentOverlap of the source on the target (a symmetric or partial global match
// could otherwise outscore a right but partial overlap).
Fit better_with_global(const PointCloud& source, double source_noise, const PointCloud& coarse_source,
                       const PreparedTarget& target, const PointCloud& coarse_target,
                       double match_distance, Fit fit);

// Joint motions to start the first tracking step from, where no neighbour's joint motion is
// known yet: turns by +-15, +-30, +-45 deg about lines through the centroid of the contact
// between the parts in the reference scan (moving points within `contact_distance` of a base
// point), along each principal direction of that contact. A hinge touches its base along its
// axis (a line of contact), a door closed in its frame along its rim (whose longest principal
// direction is the hinge side); a turn about a parallel line is a few ICP steps from the truth.
std::vector<Eigen::Isometry3d> contact_turns(const PointCloud& base, const PointCloud& moving,
                                             double contact_distance);

// Starts for the motion of the part that a link between scans i and nb did not follow: the
// link's T_nb_from_i after turns of scan i about the contact between the points it puts on nb
// and those it leaves off (contact_turns: a joint step is a turn about such a line).
std::vector<Eigen::Isometry3d> turned_link_starts(const PointCloud& cloud_i, const PreparedTarget& target_nb,
                                                  const Eigen::Isometry3d& T_nb_from_i, double spacing,
                                                  double match_distance);

}  // namespace jointscan::pipeline
