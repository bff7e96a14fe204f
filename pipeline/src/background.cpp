#include "background.hpp"

#include <algorithm>

#include "jointscan/segmentation/background_planes.hpp"
#include "part_alignment.hpp"

namespace jointscan::pipeline {

std::vector<std::uint8_t> background_mask(const std::vector<Eigen::Vector3d>& points, double noise, double spacing) {
  // On a plane: within the scan's surface tolerance (the segmentation's, process.cpp).
  const double inlier_distance = std::max(4.0 * noise, 0.5 * spacing);
  return segmentation::find_background_planes(points, inlier_distance).mask;
}

std::vector<char> background_stays_with_base(const std::vector<PointCloud>& background,
                                             const std::vector<Eigen::Isometry3d>& T_ref_from_base,
                                             double match_distance) {
  const int n = static_cast<int>(background.size());
  std::vector<char> stays(n, 0);
  for (int i = 0; i < n; ++i) {
    if (background[i].size() < kMinScanPoints) continue;
    PointCloud others;
    for (int j = 0; j < n; ++j)
      if (j != i && background[j].size() >= kMinScanPoints)
        append_points(others, subsample(background[j], kRegistrationPoints), T_ref_from_base[j]);
    if (others.size() < kMinScanPoints) continue;
    const PreparedTarget target(others, target_options(1));
    const PointCloud own = subsample(background[i], kRegistrationPoints);
    const std::size_t on = count_set(points_on(own, target, T_ref_from_base[i], match_distance));
    stays[i] = on >= kMinStaticBackgroundFraction * own.size();
  }
  return stays;
}

}  // namespace jointscan::pipeline
