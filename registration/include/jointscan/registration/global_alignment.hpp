#pragma once
// Global pre-alignment for when the initial guess may be far off: FPFH features on a
// voxel-downsampled copy of each scan, matched by RANSAC with pre-rejection of candidate
// poses whose edge lengths disagree (PCL SampleConsensusPrerejective), then checked by the
// fraction of source points that land on the target. Every radius and threshold is a
// multiple of the voxel size, itself derived from the measured point spacing and extent, so
// scans in metres and in millimetres work with the same defaults.
#include <Eigen/Geometry>

#include "jointscan/io/point_cloud.hpp"

namespace jointscan::registration {

struct GlobalAlignmentOptions {
  int ransac_iterations = 10000;
  unsigned seed = 1;  // deterministic
  int threads = 2;
};

struct GlobalAlignmentResult {
  Eigen::Isometry3d T_target_from_source = Eigen::Isometry3d::Identity();
  double inlier_fraction = 0;  // downsampled source points within 1.5 voxels of the target
  double voxel_size = 0;       // the working resolution
  bool found = false;          // false when RANSAC found no pose (T is then the identity)
};

GlobalAlignmentResult align_globally(const PointCloud& source, const PointCloud& target,
                                     const GlobalAlignmentOptions& options = {});

}  // namespace jointscan::registration
