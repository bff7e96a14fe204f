#pragma once
// Stage 3 of `jointscan process` (process.hpp): every scan's dominant part aligned onto the
// reference along a chain of neighbouring scans. Internal to the pipeline library.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "jointscan/pipeline/progress.hpp"
#include "scan_points.hpp"

namespace jointscan::pipeline {

// Each scan is registered to its neighbour towards the reference, where both the repositioning
// and the joint step are smallest (robust ICP from the identity and from the global
// pre-alignment, the larger fraction of points on the neighbour wins), then once more to the
// points of the neighbour that its own link put on the chained part, so that every link
// follows the same part; the poses compose along the chain. The chained part (the one that
// dominates the reference's first link) is the base.
//
// Returns T_ref_from_base of every scan, ref the frame of scans[*reference]; `match_distance`
// is the distance within which two scans' points count as one surface. A scan that overlaps
// no scan nearer the reference is removed from `*scans` (and `*reference` moved with it) and
// named in a warning; NoResultError when fewer than 2 scans remain.
std::vector<Eigen::Isometry3d> align_base_chain(std::vector<Scan>* scans, int* reference, double spacing,
                                                double match_distance, int threads, const Progress& progress,
                                                std::vector<std::string>* warnings);

}  // namespace jointscan::pipeline
