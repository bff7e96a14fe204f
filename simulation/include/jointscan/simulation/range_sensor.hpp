#pragma once
// A ray-casting range finder: one viewpoint, a pinhole ray per pixel, nearest surface wins
// (so self-occlusion is exact), then the error model of a real sensor: Gaussian noise along
// the ray, missing returns (random dropout and grazing incidence), random outlier returns and
// mixed pixels at depth edges. Points are in the sensor frame (x right, y down, z forward).
#include <Eigen/Core>
#include <cstdint>
#include <random>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/simulation/ray_caster.hpp"

namespace jointscan::sim {

// Per-point labels of simulated scans (`label` vertex property). Surface labels are those of
// the scene's triangles: 0 base part, 1 moving part, 3 support plane (table). Points that lie
// on no surface (outlier returns, mixed pixels) get kLabelOutlier. (2 is left out: the
// pipeline uses it for "unassigned".)
constexpr int kLabelBase = 0;
constexpr int kLabelMoving = 1;
constexpr int kLabelTable = 3;
constexpr int kLabelOutlier = 4;

struct PinholeCamera {
  int width = 640, height = 480;
  double horizontal_fov_deg = 45.0;  // square pixels: the vertical FOV follows from the aspect

  double focal_px() const;
  // Unit ray direction through the centre of pixel (col, row), sensor frame.
  Eigen::Vector3d ray(int col, int row) const;
};

struct RangeErrorModel {
  // Noise along the ray: sigma(r) = sigma * (r / reference_range)^growth_exponent.
  double sigma = 0.0;
  double growth_exponent = 0.0;
  double reference_range = 1.0;
  double dropout = 0.0;            // probability that a surface return is missing
  double max_incidence_deg = 90.0; // no return where the ray meets the surface more obliquely
  double outlier_fraction = 0.0;   // probability that a return is a random outlier ...
  double outlier_spread = 0.0;     // ... at a range uniform within +-spread of the surface
  // Probability that a pixel on a depth edge returns a mixed range between the two surfaces.
  double mixed_pixel_fraction = 0.0;
};

struct RangeSensor {
  PinholeCamera camera;
  double min_range = 0.0, max_range = 1.0;  // true ranges outside give no return
  RangeErrorModel errors;
  int threads = 0;                          // ray casting threads; 0 = hardware concurrency
};

// One scan of `scene` seen from `T_world_from_sensor`. The cloud holds points (sensor frame)
// and labels; with `organized`, also the height x width range grid (-1 = no return).
// Deterministic given the state of `rng` (casting is parallel, the error model serial).
PointCloud scan_scene(const RayCaster& scene, const RigidPose& T_world_from_sensor,
                      const RangeSensor& sensor, std::mt19937_64& rng, bool organized);

}  // namespace jointscan::sim
