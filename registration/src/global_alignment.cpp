// The only translation unit of registration that instantiates PCL templates.
#include "jointscan/registration/global_alignment.hpp"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include <algorithm>
#include <cstdlib>

#include "jointscan/registration/local_geometry.hpp"

namespace jointscan::registration {

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

double bbox_diagonal(const PointCloud& c) {
  Eigen::Vector3d lo = c.points.front(), hi = c.points.front();
  for (const auto& p : c.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

// Voxel-downsampled copy with normals (radius 2 voxels) facing the origin.
Cloud::Ptr downsample_with_normals(const PointCloud& c, double voxel, int threads) {
  auto raw = pcl::make_shared<Cloud>();
  raw->reserve(c.size());
  for (const auto& p : c.points) {
    pcl::PointNormal q;
    q.x = static_cast<float>(p.x()), q.y = static_cast<float>(p.y()), q.z = static_cast<float>(p.z());
    raw->push_back(q);
  }
  auto down = pcl::make_shared<Cloud>();
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setLeafSize(voxel, voxel, voxel);
  grid.setInputCloud(raw);
  grid.filter(*down);
  pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals(threads);
  normals.setRadiusSearch(2.0 * voxel);
  normals.setInputCloud(down);
  normals.setSearchSurface(raw);
  normals.compute(*down);
  // Points without enough neighbours get NaN normals; FPFH cannot use them.
  auto finite = pcl::make_shared<Cloud>();
  for (const auto& p : *down)
    if (std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z))
      finite->push_back(p);
  return finite;
}

Features::Ptr fpfh(const Cloud::Ptr& cloud, double radius, int threads) {
  auto features = pcl::make_shared<Features>();
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> est(threads);
  est.setRadiusSearch(radius);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.compute(*features);
  return features;
}

}  // namespace

GlobalAlignmentResult align_globally(const PointCloud& source, const PointCloud& target,
                                     const GlobalAlignmentOptions& options) {
  GlobalAlignmentResult result;
  if (source.size() < 10 || target.size() < 10) return result;
  // Working resolution: a few point spacings, and coarse enough that the object spans about
  // 50 voxels (features then see the same shape at any sampling density, and RANSAC checks
  // its candidate poses on a few thousand points at most).
  const double spacing =
      std::max(estimate_point_spacing(source.points), estimate_point_spacing(target.points));
  const double extent = std::max(bbox_diagonal(source), bbox_diagonal(target));
  const double voxel = std::max(3.0 * spacing, extent / 50.0);
  result.voxel_size = voxel;

  const int threads = std::max(1, options.threads);
  const Cloud::Ptr src = downsample_with_normals(source, voxel, threads);
  const Cloud::Ptr tgt = downsample_with_normals(target, voxel, threads);
  if (src->size() < 10 || tgt->size() < 10) return result;
  const Features::Ptr src_features = fpfh(src, 5.0 * voxel, threads);
  const Features::Ptr tgt_features = fpfh(tgt, 5.0 * voxel, threads);

  pcl::SampleConsensusPrerejective<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> ransac;
  ransac.setInputSource(src);
  ransac.setSourceFeatures(src_features);
  ransac.setInputTarget(tgt);
  ransac.setTargetFeatures(tgt_features);
  ransac.setMaximumIterations(options.ransac_iterations);
  ransac.setNumberOfSamples(3);
  ransac.setCorrespondenceRandomness(5);
  ransac.setSimilarityThreshold(0.9f);  // edge-length ratio of the pre-rejection
  ransac.setMaxCorrespondenceDistance(1.5 * voxel);
  ransac.setInlierFraction(0.2f);
  std::srand(options.seed);  // PCL's sampling uses rand()
  Cloud aligned;
  ransac.align(aligned);
  if (!ransac.hasConverged()) return result;
  result.T_target_from_source.matrix() = ransac.getFinalTransformation().cast<double>();
  result.inlier_fraction = static_cast<double>(ransac.getInliers().size()) / src->size();
  result.found = true;
  return result;
}

}  // namespace jointscan::registration
