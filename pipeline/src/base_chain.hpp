#pragma once
// Stage 3 of `jointscan process` (process.hpp): every scan's dominant part aligned onto the
// reference along a chain of neighbouring scans. Internal to the pipeline library.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "jointscan/pipeline/progress.hpp"
#include "scan_points.hpp"

namespace jointscan::pipeline {

// Each scan is registered to its neighbour towards the root (a scan of the caller's choosing:
// the reference, or another when the chain from the reference fails; see process.cpp), where both the repositioning
// and the joint step are smallest (robust ICP from the identity and from the global
// pre-alignment, the larger fraction of points on the neighbour wins), then once more to the
// points of the neighbour that its own link put on the chained part, so that every link
// follows the same part; the poses compose along the chain. The chained part (the one that
// dominates the reference's first link) is the base.
//
// `match_distance` is the distance within which two scans' points count as one surface. A scan
// that overlaps no scan nearer the root is not placed, and named in a warning; NoResultError
// when fewer than 2 scans are placed.
//
// `link_sigma` is each placed scan's fit to its neighbour under its link (the robust sigma of
// surface_fit, an even subsample of its points on the chained part): how closely two scans of
// one rigid part agree, measured on the part every link follows. The fit check scales by it.
struct BaseChain {
  std::vector<Eigen::Isometry3d> T_root_from_base;  // per scan, root the frame of scans[root]
  std::vector<char> placed;                          // per scan (the root's is set)
  std::vector<double> link_sigma;                    // per scan (0 for the root and scans not placed)
};
BaseChain align_base_chain(const std::vector<Scan>& scans, int root, double spacing, double match_distance,
                           int threads, const Progress& progress, std::vector<std::string>* warnings);

}  // namespace jointscan::pipeline
