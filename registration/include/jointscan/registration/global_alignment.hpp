#pragma once
// Global pre-alignment for when the initial guess may be far off (Rusu, Blodow & Beetz 2009;
// Buch et al. 2013): FPFH features on a voxel-downsampled copy of each scan, matched by
// RANSAC over 3-point samples with pre-rejection of samples whose edge lengths disagree, each
// surviving pose scored by the fraction of downsampled source points that land on the target.
// The best few distinct poses are polished by a trimmed point-to-point ICP on the
// downsampled points and returned best first, so that a caller can refine each with the
// robust ICP and keep the one that fits best. Every radius and threshold is a multiple of the
// voxel size, itself derived from the measured point spacing and extent, so scans in metres
// and in millimetres work with the same defaults.
#include <Eigen/Geometry>
#include <vector>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan::registration {

struct GlobalAlignmentOptions {
  int ransac_iterations = 10000;
  unsigned seed = 1;  // deterministic
  int threads = 2;
  int max_candidates = 5;  // distinct poses returned in GlobalAlignmentResult::candidates
};

struct GlobalAlignmentResult {
  Eigen::Isometry3d T_target_from_source = Eigen::Isometry3d::Identity();  // candidates[0]
  double inlier_fraction = 0;  // downsampled source points within 1.5 voxels of the target
  double voxel_size = 0;       // the working resolution
  bool found = false;          // false when RANSAC found no pose (T is then the identity)
  // Distinct poses (differing by > 10 degrees or > 3 voxels), best inlier fraction first.
  std::vector<Eigen::Isometry3d> candidates;
  std::vector<double> candidate_inlier_fractions;
};

GlobalAlignmentResult align_globally(const PointCloud& source, const PointCloud& target,
                                     const GlobalAlignmentOptions& options = {});

}  // namespace jointscan::registration
