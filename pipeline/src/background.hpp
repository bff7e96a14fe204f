#pragma once
// Background planes in `jointscan process` (docs/pipeline.md#background): a floor, the
// table the object stands on, a wall. They are found in each scan before the alignment
// (segmentation/background_planes.hpp) and left out of every stage, so that neither the chain
// nor the segmentation takes them for a part; at the end each scan's background is labelled
// base where it stays with the base (a floor or wall seen by a hand-held camera) and
// unassigned where it does not (the table an object was moved on). Internal to the pipeline
// library.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "scan_points.hpp"

namespace jointscan::pipeline {

// A background point of one scan lies on the other scans' background, as the base poses put
// them, when within the match distance; the background stays with the base when at least this
// fraction of its points do (a floor seen from two places overlaps in most of the view).
constexpr double kMinStaticBackgroundFraction = 0.5;

// The mask of a scan's points on its background planes (all zero when there is none), from its
// sensor noise and point spacing.
std::vector<std::uint8_t> background_mask(const std::vector<Eigen::Vector3d>& points, double noise, double spacing);

// Per scan: whether its background (`background[i]`, points in scan i's frame) lies on the
// other scans' background under the base poses T_ref_from_base (scans without background, or
// with no other scan's to compare with, get false).
std::vector<char> background_stays_with_base(const std::vector<PointCloud>& background,
                                             const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                             double match_distance);

}  // namespace jointscan::pipeline
