#pragma once
// The working resolution of `jointscan process` (docs/pipeline.md#working-resolution): scans
// are read whole, then a density-adaptive sample of each carries the background planes, the
// alignment, segmentation, tracking and joint fits; the final labels and the part meshes go
// back to every input point. Internal to the pipeline library.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "scan_points.hpp"

namespace jointscan::pipeline {

// Indices, ascending, of a density-adaptive sample of `points` (spacing: their measured point
// spacing): in each cube of a grid, the point nearest the cube's centre (PCL's UniformSampling,
// actual points rather than VoxelGrid's centroids, which would average the sensor noise away
// that every threshold is measured in). The cube's side is spacing x sqrt(n / max_points) (the
// points of a surface fall with the square of the side), grown until at most 1.2 max_points
// remain. All indices when there are at most max_points points.
std::vector<std::int32_t> working_sample(const std::vector<Eigen::Vector3d>& points, double spacing,
                                         std::size_t max_points);

// Per point of `queries`, the index of its nearest point in `points` (at least one point).
std::vector<std::int32_t> nearest_points(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector3d>& queries, int threads);

// A scan as read, and how its working points (Scan::cloud) come from it.
struct FullScan {
  PointCloud cloud;                      // every valid point as read, with its range grid
  double spacing = 0;                    // its point spacing
  std::vector<std::uint8_t> background;  // per point: on a background plane
  PointCloud background_sample;          // an even subsample of the background points
  std::vector<std::int32_t> working;     // per working point, its index in `cloud`
};

// The background planes of full->cloud (background_mask, with the scan's sensor `noise`; they
// are searched on a subsample and then every point within a plane's outline marked): sets
// full->background and full->background_sample.
void find_background(double noise, FullScan* full);

// The working scan of `scan` (its file and noise): the working sample (at most about
// `max_points`, ProcessOptions::working_points) of full's points off the background (recorded in
// full->working), with the normals of the whole scan (as are those of full->background_sample),
// and its spacing (the whole scan's where the sample is all of it).
Scan working_scan(const Scan& scan, FullScan* full, std::size_t max_points);

// Per point of full.cloud, the label of its nearest working point (`labels`, over scan.cloud),
// `background_label` on the background.
std::vector<std::int32_t> full_labels(const FullScan& full, const Scan& scan, const std::vector<std::int32_t>& labels,
                                      std::int32_t background_label, int threads);

}  // namespace jointscan::pipeline
