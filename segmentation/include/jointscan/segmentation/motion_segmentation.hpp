#pragma once
// Two-part segmentation of a set of range scans by differencing (docs/pipeline.md#stage-4-segment),
// with evidence combined over every pair of scans.
//
// Evidence of point p of scan i against scan j under a hypothesis h (p moves with the base,
// or with the moving part), with q = T_j_from_i^h p:
//   support_h += 1  when q lies on scan j's surface: nearest neighbour x within
//                   `surface_tolerance` along x's normal (and within that plus 2 point
//                   spacings in all), i.e. j saw p where h puts it;
//   contra_h  += 1  when q lies in scan j's free space: j's ray through q saw something
//                   behind q (ViewDepthMap), i.e. j would have seen p there and did not.
// A point that j could not have seen (occluded, outside j's view) adds nothing.
// Spatial regularisation within each scan: the labelling that minimises the votes it goes
// against plus a cost per neighbour pair it separates (a Potts model over a
// k-nearest-neighbour graph whose edges are at most 3 point spacings, an edge along smooth
// surface costing four times one across a crease or step), exact by a minimum graph cut; then
// every connected component smaller than `min_component_fraction` of the scan is unassigned
// (stray returns, slivers at the joint), as is a component without any evidence.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

namespace jointscan::segmentation {

enum PartLabel : std::int32_t { kBase = 0, kMoving = 1, kUnassigned = 2 };

using ScanLabels = std::vector<std::vector<std::int32_t>>;  // [scan][point] -> PartLabel

struct SegmentationScale {
  double point_spacing = 0;      // typical neighbour distance within a scan
  double surface_tolerance = 0;  // a point this close to a surface lies on it (~3 sigma noise)
  double min_component_fraction = 0.005;
};

struct ScanGeometry {
  std::vector<Eigen::Vector3d> points;   // the scan's own (sensor) frame
  std::vector<Eigen::Vector3d> normals;  // unit normals, one per point
};

class MotionSegmenter {
 public:
  MotionSegmenter(std::vector<ScanGeometry> scans, const SegmentationScale& scale, int threads);
  ~MotionSegmenter();
  MotionSegmenter(const MotionSegmenter&) = delete;
  MotionSegmenter& operator=(const MotionSegmenter&) = delete;

  int num_scans() const;
  const ScanGeometry& scan(int i) const;

  // First labelling, from the base alignment alone (T_ref_from_scan[i] aligns scan i's base
  // onto the reference): the evidence for the base is support_base - contra_base (moving
  // where it is negative), regularised.
  ScanLabels label_from_base_alignment(const std::vector<Eigen::Isometry3d>& T_ref_from_scan) const;

  // Relabelling once both parts are tracked (T_ref_from_scan_{base,moving}[i] maps scan i's
  // base / moving part onto the reference): each hypothesis is tested against every point of
  // the other scans (not only those of that part so far, so that an early mislabelling, e.g.
  // of a plate turning within its own plane, does not confirm itself). Per other scan, the
  // contra of one hypothesis is a vote for the other, and its support is one only where the
  // other hypothesis puts the point off the supported tangent plane (a plate turning in its
  // own plane is found on the surface under both). Evidence within a margin (1 vote for up
  // to 4 scans, one more per 4 scans more) is noise; the rest is regularised.
  ScanLabels label_from_part_poses(const std::vector<Eigen::Isometry3d>& T_ref_from_scan_base,
                                   const std::vector<Eigen::Isometry3d>& T_ref_from_scan_moving) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace jointscan::segmentation
