#pragma once
// A ray-casting range finder: one viewpoint, a pinhole ray per pixel, nearest surface wins
// (so self-occlusion is exact), then the error model of a real sensor of one of three kinds
// (see simulation/README.md for the devices the defaults come from):
// - laser: Gaussian noise along the ray, missing returns (random dropout and grazing
//   incidence), random outlier returns and mixed pixels at depth edges;
// - structured light (triangulation): depth from a noisy disparity quantised to a sub-pixel
//   step (noise and step grow as z^2), a per-scan depth-scale error, no return where the
//   projector does not see the surface (shadows) or sees it too obliquely;
// - time of flight: range noise constant + proportional to the range, flying pixels between
//   foreground and background at depth edges, a multipath bias in concave corners.
// Points are in the sensor frame (x right, y down, z forward).
#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/simulation/ray_caster.hpp"

namespace jointscan::sim {

// Per-point labels of simulated scans (`label` vertex property). Surface labels are those of
// the scene's triangles: 0 base part, 1 moving part, 3 background (table, floor, walls).
// Points that lie on no surface (outlier returns, mixed pixels) get kLabelOutlier. (2 is
// left out: the pipeline uses it for "unassigned".)
constexpr int kLabelBase = 0;
constexpr int kLabelMoving = 1;
constexpr int kLabelTable = 3;  // any background surface: table, floor, walls
constexpr int kLabelOutlier = 4;

struct PinholeCamera {
  int width = 640, height = 480;
  double horizontal_fov_deg = 45.0;  // square pixels: the vertical FOV follows from the aspect

  double focal_px() const;
  // Unit ray direction through the centre of pixel (col, row), sensor frame.
  Eigen::Vector3d ray(int col, int row) const;
};

enum class SensorKind { laser, structured_light, tof };

// "laser", "structured-light", "tof" <-> SensorKind; parse throws UsageError for other names.
SensorKind parse_sensor_kind(const std::string& name);
std::string sensor_kind_name(SensorKind kind);

// Triangulation (structured light or active stereo): disparity d = f b / z in the device's
// pixels, measured with Gaussian noise of disparity_sigma_px and rounded to disparity_step_px,
// so depth noise is z^2 disparity_sigma_px / (f b) and the depth step z^2 step / (f b).
struct TriangulationModel {
  double baseline = 0.0;             // projector to camera, object units, along sensor +x
  double focal_px = 0.0;             // the device's focal length in its own pixels
  double disparity_sigma_px = 0.0;
  double disparity_step_px = 0.0;    // 0: no quantisation
  bool projector_shadows = true;     // no return where the projector's ray is blocked
};

// Time of flight: range noise sigma_constant + sigma_proportional * r along the ray; a pixel
// next to a depth edge flies (range uniform between its surface and its neighbour's) with
// probability mixed_pixel_fraction of RangeErrorModel; a multipath bias that lengthens the
// range by up to multipath_bias where other surfaces lie within multipath_radius of the hit
// (concave corners), see range_sensor.cpp.
struct TimeOfFlightModel {
  double sigma_constant = 0.0;       // object units
  double sigma_proportional = 0.0;   // fraction of the range
  double multipath_bias = 0.0;       // object units
  double multipath_radius = 0.0;     // object units
};

struct RangeErrorModel {
  SensorKind kind = SensorKind::laser;
  // laser: noise along the ray: sigma(r) = sigma * (r / reference_range)^growth_exponent.
  double sigma = 0.0;
  double growth_exponent = 0.0;
  double reference_range = 1.0;
  double dropout = 0.0;            // probability that a surface return is missing
  double max_incidence_deg = 90.0; // no return where the ray meets the surface more obliquely
  double outlier_fraction = 0.0;   // probability that a return is a random outlier ...
  double outlier_spread = 0.0;     // ... at a range uniform within +-spread of the surface
  // Probability that a pixel on a depth edge returns a mixed range between the two surfaces.
  double mixed_pixel_fraction = 0.0;
  // structured light and time of flight: the depth of each scan is scaled by (1 + s) with s
  // drawn once per scan, Gaussian of this deviation (a calibration that drifts between frames).
  double depth_scale_sigma = 0.0;
  TriangulationModel triangulation;  // structured light only
  TimeOfFlightModel tof;             // time of flight only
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
// `depth_scale`, when given, receives the scan's depth-scale factor 1 + s (1 for a laser).
PointCloud scan_scene(const RayCaster& scene, const RigidPose& T_world_from_sensor,
                      const RangeSensor& sensor, std::mt19937_64& rng, bool organized,
                      double* depth_scale = nullptr);

}  // namespace jointscan::sim
