#pragma once
// What a range scan saw along each ray from its viewpoint: the free-space test that keeps
// "the other scan could not have seen this point" apart from "this point moved".
// The viewpoint is the origin of the scan's own frame (range scans are stored in sensor
// coordinates). A scan whose points do not all lie in front of its origin has no usable
// viewpoint: valid() is false and every query answers `unknown`.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace jointscan::segmentation {

enum class Visibility : std::uint8_t {
  unknown,     // outside the scan's view: nothing can be said
  occluded,    // the scan saw a surface in front of the point: it could not see it
  on_surface,  // the scan saw a surface at the point's depth
  free_space,  // the scan saw through the point's position to something behind it
};

class ViewDepthMap {
 public:
  // `points` in the scan's own frame; `point_spacing` its typical neighbour distance.
  ViewDepthMap(const std::vector<Eigen::Vector3d>& points, double point_spacing);

  bool valid() const { return valid_; }

  // Where `p_scan` (in this scan's frame) lies along its ray relative to what the scan saw,
  // with `tolerance` of depth on either side counting as on the surface. Free space needs
  // every cell of the 3x3 neighbourhood to have seen deeper or nothing at all (no return
  // within the scan's view: nothing up to the maximum range); outside the view, unknown.
  Visibility classify(const Eigen::Vector3d& p_scan, double tolerance) const;

 private:
  bool cell_of(const Eigen::Vector3d& p_scan, int* row, int* col, double* range) const;

  bool valid_ = false;
  Eigen::Matrix3d R_view_from_scan_ = Eigen::Matrix3d::Identity();  // optical axis -> z
  double pixel_ = 1.0;                  // cell size in tangent-plane units (x/z, y/z)
  double u0_ = 0.0, v0_ = 0.0;          // tangent-plane coordinates of cell (0, 0)
  int rows_ = 0, cols_ = 0;
  std::vector<float> nearest_range_;    // per cell, the nearest range seen; +inf = none
};

}  // namespace jointscan::segmentation
