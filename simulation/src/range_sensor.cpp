#include "jointscan/simulation/range_sensor.hpp"

#include <algorithm>
#include <cmath>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/parallel.hpp"
#include "jointscan/core/rotation.hpp"

namespace jointscan::sim {

double PinholeCamera::focal_px() const {
  return 0.5 * width / std::tan(0.5 * horizontal_fov_deg * M_PI / 180.0);
}

Eigen::Vector3d PinholeCamera::ray(int col, int row) const {
  const double f = focal_px();
  return Eigen::Vector3d((col + 0.5 - 0.5 * width) / f, (row + 0.5 - 0.5 * height) / f, 1.0).normalized();
}

SensorKind parse_sensor_kind(const std::string& name) {
  if (name == "laser") return SensorKind::laser;
  if (name == "structured-light") return SensorKind::structured_light;
  if (name == "tof") return SensorKind::tof;
  throw UsageError("unknown sensor '" + name + "' (laser, structured-light or tof)");
}

std::string sensor_kind_name(SensorKind kind) {
  switch (kind) {
    case SensorKind::structured_light: return "structured-light";
    case SensorKind::tof: return "tof";
    case SensorKind::laser: break;
  }
  return "laser";
}

namespace {

struct PixelHit {
  double range = 0.0;  // 0 = no surface within the range limits
  double cos_incidence = 0.0;
  int label = -1;
  bool shadowed = false;   // structured light: the projector does not see the surface
  double multipath = 0.0;  // time of flight: 0..1, how much nearby surface faces the hit
};

// True when something lies on the segment from `from` to `to` (ends excluded).
bool segment_blocked(const RayCaster& scene, const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d d = to - from;
  const double length = d.norm();
  return scene.intersect(from, d / length, length * (1.0 - 1e-7)).has_value();
}

// Multipath share at a hit: rays from the hit into the hemisphere it faces (6 directions
// 60 deg off the normal), each hit within `radius` weighted by (1 - distance / radius); the
// mean is 0 on an open surface and grows towards 1/2 and more in a concave corner.
double multipath_share(const RayCaster& scene, const Eigen::Vector3d& hit, const Eigen::Vector3d& normal,
                       double radius) {
  Eigen::Vector3d e1, e2;
  perpendicular_basis(normal, &e1, &e2);
  const Eigen::Vector3d start = hit + 1e-6 * radius * normal;
  constexpr int kRays = 6;
  double share = 0.0;
  for (int k = 0; k < kRays; ++k) {
    const double azimuth = 2.0 * M_PI * k / kRays;
    const Eigen::Vector3d dir = 0.5 * normal + 0.866025403784 * (std::cos(azimuth) * e1 + std::sin(azimuth) * e2);
    if (const auto h = scene.intersect(start, dir, radius)) share += 1.0 - h->distance / radius;
  }
  return share / kRays;
}

// Noise-free first hits for every pixel, a row at a time over the threads.
std::vector<PixelHit> cast_all(const RayCaster& scene, const RigidPose& T_world_from_sensor,
                               const RangeSensor& sensor) {
  const PinholeCamera& cam = sensor.camera;
  const RangeErrorModel& e = sensor.errors;
  const Eigen::Vector3d projector =
      T_world_from_sensor.t + T_world_from_sensor.R * Eigen::Vector3d(e.triangulation.baseline, 0.0, 0.0);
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
        const Eigen::Vector3d point = T_world_from_sensor.t + hit->distance * dir;
        const Eigen::Vector3d facing = hit->normal.dot(dir) < 0.0 ? hit->normal : Eigen::Vector3d(-hit->normal);
        if (e.kind == SensorKind::structured_light) {
          // The pattern must reach the surface too: the worse of the two incidences counts.
          const Eigen::Vector3d from_projector = (point - projector).normalized();
          p.cos_incidence = std::min(p.cos_incidence, std::abs(hit->normal.dot(from_projector)));
          p.shadowed = e.triangulation.projector_shadows && segment_blocked(scene, projector, point);
        }
        if (e.kind == SensorKind::tof && e.tof.multipath_bias > 0.0 && e.tof.multipath_radius > 0.0)
          p.multipath = multipath_share(scene, point, facing, e.tof.multipath_radius);
      }
  };
  parallel_for(cam.height, sensor.threads, [&](int row) { cast_rows(row, row + 1); });
  return hits;
}

// Structured light: the range along `ray` after the disparity is measured with noise
// `gaussian` (unit normal draw) and quantised; 0 when the disparity falls to zero or below.
double triangulated_range(double true_range, const Eigen::Vector3d& ray, const TriangulationModel& t, double gaussian) {
  const double depth = true_range * ray.z();
  const double fb = t.focal_px * t.baseline;
  double disparity = fb / depth + t.disparity_sigma_px * gaussian;
  if (t.disparity_step_px > 0.0) disparity = std::round(disparity / t.disparity_step_px) * t.disparity_step_px;
  return disparity > 0.0 ? fb / disparity / ray.z() : 0.0;
}

}  // namespace

PointCloud scan_scene(const RayCaster& scene, const RigidPose& T_world_from_sensor,
                      const RangeSensor& sensor, std::mt19937_64& rng, bool organized,
                      double* depth_scale_out) {
  const PinholeCamera& cam = sensor.camera;
  const RangeErrorModel& e = sensor.errors;
  const std::vector<PixelHit> hits = cast_all(scene, T_world_from_sensor, sensor);
  const double cos_max_incidence = std::cos(e.max_incidence_deg * M_PI / 180.0);
  // A depth edge: neighbouring ranges differ by more than a grazing surface would make them
  // (20 pixel footprints; a surface at 87 deg incidence changes range by ~19 footprints).
  const double edge_jump_per_range = 20.0 / cam.focal_px();
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gaussian(0.0, 1.0);
  // Time-of-flight pixels fly on both sides of an edge; a laser's mixed pixels lie on the
  // near side only (the far side's return is the stronger one there).
  const bool laser = e.kind == SensorKind::laser;
  const double depth_scale = laser ? 1.0 : 1.0 + e.depth_scale_sigma * gaussian(rng);
  if (depth_scale_out) *depth_scale_out = depth_scale;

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
      if (hit.cos_incidence < cos_max_incidence || hit.shadowed || u_drop < e.dropout) continue;
      double range = hit.range;
      int label = hit.label;
      // Mixed pixel: the footprint straddles a depth edge, the sensor averages both surfaces.
      double other_side = 0.0;
      if (e.mixed_pixel_fraction > 0.0) {
        const int neighbours[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        for (const auto& n : neighbours) {
          const int c = col + n[0], r = row + n[1];
          if (c < 0 || r < 0 || c >= cam.width || r >= cam.height) continue;
          const double other = hits[static_cast<std::size_t>(r) * cam.width + c].range;
          if (other > range + edge_jump_per_range * range) {
            other_side = std::max(other_side, other);
          } else if (!laser && other > 0.0 && other < range - edge_jump_per_range * other && other_side == 0.0) {
            other_side = other;
          }
        }
      }
      const Eigen::Vector3d ray = cam.ray(col, row);
      if (other_side > 0.0 && u_mixed < e.mixed_pixel_fraction) {
        range += u_value * (other_side - range);
        label = kLabelOutlier;
      } else if (u_outlier < e.outlier_fraction) {
        range = std::max(sensor.min_range, range + (2.0 * u_value - 1.0) * e.outlier_spread);
        label = kLabelOutlier;
      } else if (e.kind == SensorKind::structured_light) {
        range = triangulated_range(range, ray, e.triangulation, g);
        if (range <= 0.0) continue;
      } else if (e.kind == SensorKind::tof) {
        range += e.tof.multipath_bias * hit.multipath + g * (e.tof.sigma_constant + e.tof.sigma_proportional * range);
      } else {
        range += g * e.sigma * std::pow(range / e.reference_range, e.growth_exponent);
      }
      range *= depth_scale;
      if (organized) cloud.grid[index] = static_cast<std::int32_t>(cloud.points.size());
      cloud.points.push_back(range * ray);
      cloud.labels.push_back(label);
    }
  return cloud;
}

}  // namespace jointscan::sim
