#include "jointscan/simulation/range_sensor.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

namespace jointscan::sim {

double PinholeCamera::focal_px() const {
  return 0.5 * width / std::tan(0.5 * horizontal_fov_deg * M_PI / 180.0);
}

Eigen::Vector3d PinholeCamera::ray(int col, int row) const {
  const double f = focal_px();
  return Eigen::Vector3d((col + 0.5 - 0.5 * width) / f, (row + 0.5 - 0.5 * height) / f, 1.0).normalized();
}

namespace {

struct PixelHit {
  double range = 0.0;  // 0 = no surface within the range limits
  double cos_incidence = 0.0;
  int label = -1;
};

// Noise-free first hits for every pixel, rows split over threads.
std::vector<PixelHit> cast_all(const RayCaster& scene, const RigidPose& T_world_from_sensor,
                               const RangeSensor& sensor) {
  const PinholeCamera& cam = sensor.camera;
  std::vector<PixelHit> hits(static_cast<std::size_t>(cam.width) * cam.height);
  auto cast_rows = [&](int row_begin, int row_end) {
    for (int row = row_begin; row < row_end; ++row)
      for (int col = 0; col < cam.width; ++col) {
        const Eigen::Vector3d dir = T_world_from_sensor.R * cam.ray(col, row);
        const auto hit = scene.intersect(T_world_from_sensor.t, dir, sensor.max_range);
        if (!hit || hit->distance < sensor.min_range) continue;
        PixelHit& p = hits[static_cast<std::size_t>(row) * cam.width + col];
        p.range = hit->distance;
        p.cos_incidence = std::abs(hit->normal.dot(dir));
        p.label = hit->label;
      }
  };
  int threads = sensor.threads > 0 ? sensor.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, std::max(1, cam.height));
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k)
    pool.emplace_back(cast_rows, cam.height * k / threads, cam.height * (k + 1) / threads);
  cast_rows(0, cam.height / threads);
  for (auto& t : pool) t.join();
  return hits;
}

}  // namespace

PointCloud scan_scene(const RayCaster& scene, const RigidPose& T_world_from_sensor,
                      const RangeSensor& sensor, std::mt19937_64& rng, bool organized) {
  const PinholeCamera& cam = sensor.camera;
  const RangeErrorModel& e = sensor.errors;
  const std::vector<PixelHit> hits = cast_all(scene, T_world_from_sensor, sensor);
  const double cos_max_incidence = std::cos(e.max_incidence_deg * M_PI / 180.0);
  // A depth edge: neighbouring ranges differ by more than a grazing surface would make them
  // (20 pixel footprints; a surface at 87 deg incidence changes range by ~19 footprints).
  const double edge_jump_per_range = 20.0 / cam.focal_px();
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gaussian(0.0, 1.0);

  PointCloud cloud;
  if (organized) {
    cloud.grid_rows = cam.height;
    cloud.grid_cols = cam.width;
    cloud.grid.assign(hits.size(), -1);
  }
  for (int row = 0; row < cam.height; ++row)
    for (int col = 0; col < cam.width; ++col) {
      const std::size_t index = static_cast<std::size_t>(row) * cam.width + col;
      const PixelHit& hit = hits[index];
      if (hit.range <= 0.0) continue;
      // Every surface pixel draws the same random numbers, so one option does not reshuffle
      // the others' outcomes.
      const double u_drop = uniform(rng), u_mixed = uniform(rng), u_outlier = uniform(rng);
      const double u_value = uniform(rng), g = gaussian(rng);
      if (hit.cos_incidence < cos_max_incidence || u_drop < e.dropout) continue;
      double range = hit.range;
      int label = hit.label;
      // Mixed pixel: the footprint straddles a depth edge, the sensor averages both surfaces.
      double farther = 0.0;
      if (e.mixed_pixel_fraction > 0.0) {
        const int neighbours[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        for (const auto& n : neighbours) {
          const int c = col + n[0], r = row + n[1];
          if (c < 0 || r < 0 || c >= cam.width || r >= cam.height) continue;
          const double other = hits[static_cast<std::size_t>(r) * cam.width + c].range;
          if (other > range + edge_jump_per_range * range) farther = std::max(farther, other);
        }
      }
      if (farther > 0.0 && u_mixed < e.mixed_pixel_fraction) {
        range += u_value * (farther - range);
        label = kLabelOutlier;
      } else if (u_outlier < e.outlier_fraction) {
        range = std::max(sensor.min_range, range + (2.0 * u_value - 1.0) * e.outlier_spread);
        label = kLabelOutlier;
      } else {
        range += g * e.sigma * std::pow(range / e.reference_range, e.growth_exponent);
      }
      if (organized) cloud.grid[index] = static_cast<std::int32_t>(cloud.points.size());
      cloud.points.push_back(range * cam.ray(col, row));
      cloud.labels.push_back(label);
    }
  return cloud;
}

}  // namespace jointscan::sim
