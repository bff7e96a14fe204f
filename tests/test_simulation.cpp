// The simulated range sensor against analytic scenes: exact depths, occlusion, field of view,
// range limits, and the error model's statistics (noise, dropout, outliers, mixed pixels).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <sstream>

#include "jointscan/simulation/range_sensor.hpp"

namespace jointscan::sim {
namespace {

using Eigen::Vector3d;

// A square of half size `half` in the plane z = depth (world), facing the sensor.
TriangleMesh square_at(double depth, double half) {
  TriangleMesh m;
  m.vertices = {{-half, -half, depth}, {half, -half, depth}, {half, half, depth}, {-half, half, depth}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

RangeSensor exact_sensor(int width, int height, double fov_deg) {
  RangeSensor s;
  s.camera.width = width;
  s.camera.height = height;
  s.camera.horizontal_fov_deg = fov_deg;
  s.min_range = 1e-3;
  s.max_range = 1e3;
  s.errors.max_incidence_deg = 90.0;
  return s;
}

RayCaster caster_of(const TriangleMesh& mesh, int label = 0) {
  return RayCaster(mesh, std::vector<int>(mesh.triangles.size(), label));
}

// Sensor at the world origin looking along +z.
const RigidPose kAtOrigin;

TEST(RangeSensor, PlaneAtKnownDistanceHasExactDepth) {
  const double depth = 2.5;
  const RangeSensor sensor = exact_sensor(160, 120, 60.0);
  const RayCaster scene = caster_of(square_at(depth, 100.0));
  std::mt19937_64 rng(1);
  const PointCloud cloud = scan_scene(scene, kAtOrigin, sensor, rng, true);
  ASSERT_EQ(cloud.size(), 160u * 120u);  // every pixel sees the plane
  double worst = 0.0;
  for (const auto& p : cloud.points) worst = std::max(worst, std::abs(p.z() - depth) / depth);
  EXPECT_LE(worst, 1e-6);
  std::ostringstream worst_text;
  worst_text << std::scientific << worst;
  RecordProperty("max_relative_depth_error", worst_text.str());
  ASSERT_TRUE(cloud.has_grid());
  // The grid cell of a point is the pixel its ray went through.
  for (int row = 0; row < 120; row += 17)
    for (int col = 0; col < 160; col += 13) {
      const int k = cloud.grid[row * 160 + col];
      ASSERT_GE(k, 0);
      EXPECT_NEAR(cloud.points[k].normalized().dot(sensor.camera.ray(col, row)), 1.0, 1e-12);
    }
}

TEST(RangeSensor, SpherePointsLieOnTheSphereWhereRaysHitIt) {
  const Vector3d center(0.2, -0.1, 4.0);
  const double radius = 1.0;
  const int rings = 200;
  const RayCaster scene = caster_of(make_sphere(center, radius, rings, 2 * rings));
  const RangeSensor sensor = exact_sensor(200, 150, 40.0);
  std::mt19937_64 rng(1);
  const PointCloud cloud = scan_scene(scene, kAtOrigin, sensor, rng, true);
  // Facets sit inside the sphere by at most the sagitta of one facet edge.
  const double sagitta = radius * (1.0 - std::cos(M_PI / rings));
  int checked = 0;
  for (int row = 0; row < 150; ++row)
    for (int col = 0; col < 200; ++col) {
      const Vector3d d = sensor.camera.ray(col, row);
      // Analytic ray-sphere: |t d - c|^2 = r^2.
      const double b = d.dot(center), disc = b * b - (center.squaredNorm() - radius * radius);
      const int k = cloud.grid[row * 200 + col];
      if (disc > 0.05 * radius * radius) {  // clearly inside the silhouette
        ASSERT_GE(k, 0) << "pixel " << col << "," << row << " should see the sphere";
        const Vector3d& p = cloud.points[k];
        EXPECT_LE(radius - (p - center).norm(), sagitta + 1e-12);
        EXPECT_GE(radius - (p - center).norm(), -1e-12);
        ++checked;
      } else if (disc < -0.05 * radius * radius) {
        EXPECT_EQ(k, -1) << "pixel " << col << "," << row << " should miss the sphere";
      }
    }
  EXPECT_GT(checked, 1000);
}

TEST(RangeSensor, BoxBehindABoxIsHidden) {
  const TriangleMesh front = make_box(Vector3d(-0.5, -0.5, 2.0), Vector3d(0.5, 0.5, 2.2));
  const TriangleMesh back = make_box(Vector3d(-0.6, -0.6, 4.0), Vector3d(0.6, 0.6, 4.5));  // smaller in view
  TriangleMesh both = front;
  append(both, back);
  std::vector<int> labels(front.triangles.size(), 0);
  labels.resize(both.triangles.size(), 1);
  const RangeSensor sensor = exact_sensor(120, 120, 30.0);
  std::mt19937_64 rng(1);
  int hidden_seen = 0;
  for (int l : scan_scene(RayCaster(both, labels), kAtOrigin, sensor, rng, false).labels) hidden_seen += l == 1;
  EXPECT_EQ(hidden_seen, 0);
  // Without the front box the back box is in view: the test above could fail.
  EXPECT_GT(scan_scene(caster_of(back, 1), kAtOrigin, sensor, rng, false).size(), 1000u);
}

TEST(RangeSensor, FieldOfViewIsHonoured) {
  RangeSensor sensor = exact_sensor(64, 48, 45.0);
  std::mt19937_64 rng(1);
  const double half = std::tan(22.5 * M_PI / 180.0);
  // Points of a huge plane reach the edge of the field of view but not beyond it.
  const PointCloud cloud = scan_scene(caster_of(square_at(1.0, 100.0)), kAtOrigin, sensor, rng, false);
  double max_tan_x = 0.0, max_tan_y = 0.0;
  for (const auto& p : cloud.points) {
    max_tan_x = std::max(max_tan_x, std::abs(p.x() / p.z()));
    max_tan_y = std::max(max_tan_y, std::abs(p.y() / p.z()));
  }
  EXPECT_NEAR(max_tan_x, half * 63.0 / 64.0, 1e-9);  // outermost pixel centre
  EXPECT_NEAR(max_tan_y, half * 47.0 / 64.0, 1e-9);
  // A sphere just outside the field of view gives nothing; moved inside it, it is seen.
  const double off = std::tan(30.0 * M_PI / 180.0) * 5.0;
  EXPECT_EQ(scan_scene(caster_of(make_sphere(Vector3d(off, 0, 5), 0.4, 20, 40)), kAtOrigin, sensor, rng, false).size(), 0u);
  EXPECT_GT(scan_scene(caster_of(make_sphere(Vector3d(0.5 * off, 0, 5), 0.4, 20, 40)), kAtOrigin, sensor, rng, false).size(), 0u);
}

TEST(RangeSensor, RangeLimitsAreHonoured) {
  // A plane tilted by 60 deg: ranges from well below the minimum to beyond the maximum.
  TriangleMesh plane = square_at(0.0, 100.0);
  plane = transformed(plane, RigidPose{rotation_about(Vector3d::UnitX(), 60.0 * M_PI / 180.0), Vector3d(0, 0, 3.0)});
  RangeSensor sensor = exact_sensor(100, 100, 60.0);
  sensor.min_range = 2.5;
  sensor.max_range = 4.0;
  std::mt19937_64 rng(1);
  const PointCloud cloud = scan_scene(caster_of(plane), kAtOrigin, sensor, rng, false);
  ASSERT_GT(cloud.size(), 100u);
  double lo = 1e9, hi = 0.0;
  for (const auto& p : cloud.points) lo = std::min(lo, p.norm()), hi = std::max(hi, p.norm());
  EXPECT_GE(lo, 2.5);
  EXPECT_LE(hi, 4.0);
  EXPECT_LT(lo, 2.6);  // the limits, not the scene, cut the ranges
  EXPECT_GT(hi, 3.9);
  EXPECT_LT(cloud.size(), 100u * 100u);
}

// 400 x 250 = 1e5 pixels on a plane; range errors are measured along each pixel's ray.
struct NoiseRun {
  std::vector<double> range_errors, true_ranges;
  std::size_t returns = 0, outliers = 0, pixels = 0;
};
NoiseRun run_plane(const RangeErrorModel& errors, double depth, std::uint64_t seed) {
  RangeSensor sensor = exact_sensor(400, 250, 50.0);
  sensor.errors = errors;
  std::mt19937_64 rng(seed);
  const PointCloud cloud = scan_scene(caster_of(square_at(depth, 100.0)), kAtOrigin, sensor, rng, false);
  NoiseRun run;
  run.pixels = 400 * 250;
  run.returns = cloud.size();
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    const Vector3d& p = cloud.points[k];
    if (cloud.labels[k] == kLabelOutlier) {
      ++run.outliers;
      continue;
    }
    const Vector3d d = p.normalized();
    run.true_ranges.push_back(depth / d.z());  // true range along this ray
    run.range_errors.push_back(p.norm() - run.true_ranges.back());
  }
  return run;
}

double stddev(const std::vector<double>& v) {
  double mean = 0.0, sq = 0.0;
  for (double x : v) mean += x;
  mean /= v.size();
  for (double x : v) sq += (x - mean) * (x - mean);
  return std::sqrt(sq / (v.size() - 1));
}

TEST(RangeSensor, NoiseAlongRaysHasTheRequestedDeviation) {
  RangeErrorModel e;
  e.sigma = 0.004;
  e.reference_range = 2.0;
  const NoiseRun run = run_plane(e, 2.0, 7);
  ASSERT_EQ(run.range_errors.size(), 100000u);
  // Ranges vary by ~10% over the image, so sigma(r) with growth 0 is constant.
  EXPECT_NEAR(stddev(run.range_errors) / e.sigma, 1.0, 0.05);
  RecordProperty("sigma_ratio", std::to_string(stddev(run.range_errors) / e.sigma));
  // Growing noise: sigma * (r / reference)^2 at a plane twice as far away.
  e.growth_exponent = 2.0;
  const NoiseRun far = run_plane(e, 4.0, 8);
  std::vector<double> normalized;
  for (std::size_t k = 0; k < far.range_errors.size(); ++k)
    normalized.push_back(far.range_errors[k] / (e.sigma * std::pow(far.true_ranges[k] / e.reference_range, 2.0)));
  EXPECT_NEAR(stddev(normalized), 1.0, 0.05);
  RecordProperty("sigma_ratio_growth2", std::to_string(stddev(normalized)));
  EXPECT_GT(stddev(far.range_errors), 3.5 * e.sigma);  // it did grow
}

TEST(RangeSensor, NoiseIsAlongTheRay) {
  RangeErrorModel e;
  e.sigma = 0.05;
  e.reference_range = 2.0;
  RangeSensor sensor = exact_sensor(50, 40, 50.0);
  sensor.errors = e;
  std::mt19937_64 rng(3);
  const PointCloud cloud = scan_scene(caster_of(square_at(2.0, 100.0)), kAtOrigin, sensor, rng, true);
  for (int row = 0; row < 40; ++row)
    for (int col = 0; col < 50; ++col)
      EXPECT_NEAR(cloud.points[cloud.grid[row * 50 + col]].normalized().dot(sensor.camera.ray(col, row)), 1.0, 1e-12);
}

TEST(RangeSensor, DropoutAndOutlierFractionsMatch) {
  RangeErrorModel e;
  e.reference_range = 2.0;
  e.dropout = 0.15;
  e.outlier_fraction = 0.04;
  e.outlier_spread = 0.5;
  const NoiseRun run = run_plane(e, 2.0, 11);
  EXPECT_NEAR(1.0 - double(run.returns) / run.pixels, e.dropout, 0.01);
  EXPECT_NEAR(double(run.outliers) / run.returns, e.outlier_fraction, 0.01);
  RecordProperty("dropout_measured", std::to_string(1.0 - double(run.returns) / run.pixels));
  RecordProperty("outliers_measured", std::to_string(double(run.outliers) / run.returns));
  // Outliers really are off the surface (within the spread) and the rest are on it.
  double worst = 0.0;
  for (double r : run.range_errors) worst = std::max(worst, std::abs(r));
  EXPECT_LT(worst, 1e-9);
}

TEST(RangeSensor, GrazingSurfacesGiveNoReturn) {
  // A plane seen at 70..80 deg incidence in most of the image disappears with a 60 deg limit.
  TriangleMesh plane = transformed(square_at(0.0, 100.0),
                                   RigidPose{rotation_about(Vector3d::UnitX(), 75.0 * M_PI / 180.0), Vector3d(0, 0, 3)});
  RangeSensor sensor = exact_sensor(60, 60, 20.0);
  std::mt19937_64 rng(1);
  EXPECT_GT(scan_scene(caster_of(plane), kAtOrigin, sensor, rng, false).size(), 1000u);
  sensor.errors.max_incidence_deg = 60.0;
  EXPECT_EQ(scan_scene(caster_of(plane), kAtOrigin, sensor, rng, false).size(), 0u);
}

// A 0.6 m box whose front face is at z = 2, before a wall at z = 3.
TriangleMesh box_before_wall() {
  TriangleMesh scene = make_box(Vector3d(-0.3, -0.3, 2.0), Vector3d(0.3, 0.3, 2.1));
  append(scene, square_at(3.0, 100.0));
  return scene;
}

TEST(RangeSensor, MixedPixelsLieBetweenTheSurfacesAtDepthEdges) {
  const TriangleMesh scene = box_before_wall();
  RangeSensor sensor = exact_sensor(100, 100, 40.0);
  sensor.errors.mixed_pixel_fraction = 1.0;
  std::mt19937_64 rng(5);
  const PointCloud cloud = scan_scene(caster_of(scene), kAtOrigin, sensor, rng, true);
  int mixed = 0;
  for (int row = 0; row < 100; ++row)
    for (int col = 0; col < 100; ++col) {
      const int k = cloud.grid[row * 100 + col];
      if (k < 0 || cloud.labels[k] != kLabelOutlier) continue;
      ++mixed;
      const Vector3d& p = cloud.points[k];
      EXPECT_GT(p.z(), 2.0 - 1e-9);  // between the front face and the background plane
      EXPECT_LT(p.z(), 3.0 + 1e-9);
      // ... and on the box's silhouette: a neighbouring ray misses the box.
      const double edge = std::max(std::abs(p.x() / p.z()), std::abs(p.y() / p.z()));
      EXPECT_NEAR(edge, 0.3 / 2.0, 2.0 / sensor.camera.focal_px());
    }
  EXPECT_GT(mixed, 4 * 30);  // the silhouette is about 4 x 40 pixels long
}

TEST(RayCaster, NearestHitMatchesBruteForce) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  TriangleMesh soup;
  for (int k = 0; k < 2000; ++k) {
    const Vector3d c(u(rng), u(rng), u(rng));
    const int base = static_cast<int>(soup.vertices.size());
    for (int j = 0; j < 3; ++j) soup.vertices.push_back(c + 0.1 * Vector3d(u(rng), u(rng), u(rng)));
    soup.triangles.emplace_back(base, base + 1, base + 2);
  }
  std::vector<int> labels(soup.triangles.size());
  for (std::size_t k = 0; k < labels.size(); ++k) labels[k] = static_cast<int>(k);
  const RayCaster caster(soup, labels);
  int hits = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const Vector3d origin = 3.0 * Vector3d(u(rng), u(rng), u(rng));
    const Vector3d dir = (Vector3d(0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng)) - origin).normalized();
    // Brute force over every triangle (independent of the BVH).
    double best = std::numeric_limits<double>::infinity();
    for (const auto& t : soup.triangles) {
      const Vector3d a = soup.vertices[t[0]], e1 = soup.vertices[t[1]] - a, e2 = soup.vertices[t[2]] - a;
      Eigen::Matrix3d M;
      M << -dir, e1, e2;
      const Vector3d x = M.colPivHouseholderQr().solve(origin - a);  // origin + s dir = a + u e1 + v e2
      if (x[0] > 0 && x[1] >= 0 && x[2] >= 0 && x[1] + x[2] <= 1) best = std::min(best, x[0]);
    }
    const auto hit = caster.intersect(origin, dir, 100.0);
    ASSERT_EQ(hit.has_value(), std::isfinite(best)) << "trial " << trial;
    if (hit) {
      EXPECT_NEAR(hit->distance, best, 1e-9);
      ++hits;
    }
  }
  EXPECT_GT(hits, 250);
}

// ---- structured light and time of flight, against their analytic models ----

// Kinect-v1-like triangulation figures in metres, shadows and scale error off unless set.
RangeErrorModel structured_light(double step_px) {
  RangeErrorModel e;
  e.kind = SensorKind::structured_light;
  e.triangulation.baseline = 0.075;
  e.triangulation.focal_px = 580.0;
  e.triangulation.disparity_sigma_px = 0.07;
  e.triangulation.disparity_step_px = step_px;
  return e;
}

TEST(StructuredLight, DepthNoiseGrowsAsTheSquareOfTheDepth) {
  const RangeErrorModel e = structured_light(0.0);
  // Depth residuals on fronto-parallel planes: sigma_z = z^2 sigma_d / (f b).
  for (double depth : {0.8, 1.6, 3.2}) {
    RangeSensor sensor = exact_sensor(200, 150, 50.0);
    sensor.errors = e;
    std::mt19937_64 rng(21);
    const PointCloud cloud = scan_scene(caster_of(square_at(depth, 100.0)), kAtOrigin, sensor, rng, false);
    ASSERT_EQ(cloud.size(), 200u * 150u);
    std::vector<double> residuals;
    for (const auto& p : cloud.points) residuals.push_back(p.z() - depth);
    const double model = depth * depth * 0.07 / (580.0 * 0.075);
    EXPECT_NEAR(stddev(residuals) / model, 1.0, 0.03) << "depth " << depth;
    RecordProperty("sigma_ratio_at_" + std::to_string(depth), std::to_string(stddev(residuals) / model));
  }
}

TEST(StructuredLight, DisparityIsQuantisedToItsSubpixelStep) {
  // A plane tilted in depth from about 1.5 m to 2.5 m: every measured disparity f b / z lies
  // on the 1/8 px lattice, and the levels fill the disparity range.
  const RangeErrorModel e = structured_light(0.125);
  const RigidPose tilted{rotation_about(Vector3d::UnitY(), 60.0 * M_PI / 180.0), Vector3d(0, 0, 2.0)};
  const TriangleMesh plane = transformed(square_at(0.0, 10.0), tilted);
  RangeSensor sensor = exact_sensor(300, 100, 30.0);
  sensor.errors = e;
  std::mt19937_64 rng(4);
  const PointCloud cloud = scan_scene(caster_of(plane), kAtOrigin, sensor, rng, false);
  ASSERT_GT(cloud.size(), 20000u);
  const double fb = 580.0 * 0.075;
  std::set<long> levels;
  double worst_off_lattice = 0.0, d_min = 1e9, d_max = 0.0;
  for (const auto& p : cloud.points) {
    const double steps = fb / p.z() / 0.125;
    worst_off_lattice = std::max(worst_off_lattice, std::abs(steps - std::round(steps)));
    levels.insert(std::lround(steps));
    d_min = std::min(d_min, fb / p.z()), d_max = std::max(d_max, fb / p.z());
  }
  EXPECT_LT(worst_off_lattice, 1e-6);
  EXPECT_GE(static_cast<double>(levels.size()), 0.9 * (d_max - d_min) / 0.125);
  // The depth step there is z^2 step / (f b): ~3.6 mm at 1.5 m.
  RecordProperty("levels", static_cast<int>(levels.size()));
}

TEST(StructuredLight, DepthScaleErrorIsOnePerScanWithTheRequestedDeviation) {
  RangeErrorModel e = structured_light(0.0);
  e.triangulation.disparity_sigma_px = 0.0;
  e.depth_scale_sigma = 0.003;
  RangeSensor sensor = exact_sensor(20, 15, 40.0);
  sensor.errors = e;
  std::mt19937_64 rng(9);
  std::vector<double> scales;
  for (int scan = 0; scan < 200; ++scan) {
    const PointCloud cloud = scan_scene(caster_of(square_at(2.0, 100.0)), kAtOrigin, sensor, rng, false);
    const double scale = cloud.points.front().z() / 2.0;
    for (const auto& p : cloud.points) ASSERT_NEAR(p.z() / 2.0, scale, 1e-12);  // one scale per scan
    scales.push_back(scale - 1.0);
  }
  EXPECT_NEAR(stddev(scales) / e.depth_scale_sigma, 1.0, 0.15);
  RecordProperty("scale_sigma_ratio", std::to_string(stddev(scales) / e.depth_scale_sigma));
}

TEST(StructuredLight, ProjectorShadowsLeaveHolesBesideDepthEdges) {
  // A box 1 m in front of a wall; the projector 0.3 m to the right (+x) of the camera casts
  // the box's shadow onto the wall, which the camera sees as a hole left of the box.
  RangeErrorModel e = structured_light(0.0);
  e.triangulation.disparity_sigma_px = 0.0;
  e.triangulation.baseline = 0.3;
  const TriangleMesh scene = box_before_wall();
  RangeSensor sensor = exact_sensor(120, 100, 40.0);
  sensor.errors = e;
  std::mt19937_64 rng(2);
  const PointCloud cloud = scan_scene(caster_of(scene), kAtOrigin, sensor, rng, true);
  // On the wall (z = 3) the shadow spans x in (b + (-0.3 - b) 3/2, b + (0.3 - b) 3 / 2);
  // the camera sees the wall outside |x| < 0.45 (the box's silhouette).
  const double b = 0.3, shadow_lo = b + (-0.3 - b) * 1.5, shadow_hi = b + (0.3 - b) * 1.5;
  const double pixel_at_wall = 3.0 / sensor.camera.focal_px();
  int holes = 0;
  for (int row = 0; row < 100; ++row)
    for (int col = 0; col < 120; ++col) {
      const Vector3d ray = sensor.camera.ray(col, row);
      const Vector3d at_wall = ray * 3.0 / ray.z();
      if (std::abs(at_wall.y()) > 0.45 - pixel_at_wall) continue;  // rows beside the box only
      const bool behind_box = std::abs(at_wall.x()) < 0.45;
      const bool in_shadow = at_wall.x() > shadow_lo + pixel_at_wall && at_wall.x() < shadow_hi - pixel_at_wall;
      const bool clear = at_wall.x() < shadow_lo - pixel_at_wall || at_wall.x() > shadow_hi + pixel_at_wall;
      const bool has_return = cloud.grid[row * 120 + col] >= 0;
      if (!behind_box && in_shadow) {
        EXPECT_FALSE(has_return) << col << "," << row;
        holes += !has_return;
      }
      if (!behind_box && clear) EXPECT_TRUE(has_return) << col << "," << row;
    }
  EXPECT_GT(holes, 100);
}

RangeErrorModel time_of_flight() {
  RangeErrorModel e;
  e.kind = SensorKind::tof;
  e.tof.sigma_constant = 0.001;
  e.tof.sigma_proportional = 0.001;
  return e;
}

TEST(TimeOfFlight, RangeNoiseIsConstantPlusProportional) {
  for (double depth : {0.5, 1.5, 4.0}) {
    const NoiseRun run = run_plane(time_of_flight(), depth, 13);
    std::vector<double> normalized;
    for (std::size_t k = 0; k < run.range_errors.size(); ++k)
      normalized.push_back(run.range_errors[k] / (0.001 + 0.001 * run.true_ranges[k]));
    EXPECT_NEAR(stddev(normalized), 1.0, 0.02) << "depth " << depth;
    RecordProperty("sigma_ratio_at_" + std::to_string(depth), std::to_string(stddev(normalized)));
  }
}

TEST(TimeOfFlight, FlyingPixelsLieBetweenTheSurfacesOnlyAtDepthEdges) {
  RangeErrorModel e = time_of_flight();
  e.tof.sigma_constant = e.tof.sigma_proportional = 0.0;  // surface points exact
  e.mixed_pixel_fraction = 1.0;
  const TriangleMesh scene = box_before_wall();
  RangeSensor sensor = exact_sensor(100, 100, 40.0);
  sensor.errors = e;
  std::mt19937_64 rng(5);
  const PointCloud cloud = scan_scene(caster_of(scene), kAtOrigin, sensor, rng, true);
  const double pixel = 1.0 / sensor.camera.focal_px();
  int near_side = 0, far_side = 0;
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    const Vector3d& p = cloud.points[k];
    const double silhouette = std::max(std::abs(p.x() / p.z()), std::abs(p.y() / p.z()));
    if (cloud.labels[k] != kLabelOutlier) {
      EXPECT_TRUE(std::abs(p.z() - 2.0) < 1e-9 || std::abs(p.z() - 3.0) < 1e-9) << p.transpose();
      continue;
    }
    EXPECT_GT(p.z(), 2.0 - 1e-9);  // between the box's front face and the wall
    EXPECT_LT(p.z(), 3.0 + 1e-9);
    EXPECT_NEAR(silhouette, 0.15, 2.0 * pixel) << p.transpose();  // only at the box's outline
    (silhouette < 0.15 ? near_side : far_side) += 1;
  }
  // The outline is about 4 x 40 pixels long, on both sides of it.
  EXPECT_GT(near_side, 4 * 30);
  EXPECT_GT(far_side, 4 * 30);
  RecordProperty("flying_near_side", near_side);
  RecordProperty("flying_far_side", far_side);
}

TEST(TimeOfFlight, MultipathLengthensRangesOnlyNearConcaveCorners) {
  // A wall at z = 3 meeting a floor at y = 0.5 (y is down): the bias grows towards their
  // corner and vanishes farther than the multipath radius from the other surface.
  RangeErrorModel e = time_of_flight();
  e.tof.sigma_constant = e.tof.sigma_proportional = 0.0;
  e.tof.multipath_bias = 0.01;
  e.tof.multipath_radius = 0.2;
  TriangleMesh scene = square_at(3.0, 100.0);
  TriangleMesh floor;
  floor.vertices = {{-100, 0.5, 0}, {100, 0.5, 0}, {100, 0.5, 3}, {-100, 0.5, 3}};
  floor.triangles = {{0, 1, 2}, {0, 2, 3}};
  append(scene, floor);
  RangeSensor sensor = exact_sensor(100, 100, 40.0);
  sensor.errors = e;
  std::mt19937_64 rng(6);
  const PointCloud cloud = scan_scene(caster_of(scene), kAtOrigin, sensor, rng, false);
  int near_corner = 0, open = 0;
  double worst_open = 0.0;
  for (const auto& p : cloud.points) {
    const Vector3d d = p.normalized();
    const double t_wall = 3.0 / d.z(), t_floor = d.y() > 0.0 ? 0.5 / d.y() : 1e300;
    const double truth = std::min(t_wall, t_floor);
    const Vector3d on_surface = truth * d;
    const double to_other = t_wall < t_floor ? 0.5 - on_surface.y() : 3.0 - on_surface.z();
    const double bias = p.norm() - truth;
    EXPECT_GT(bias, -1e-9);
    EXPECT_LT(bias, e.tof.multipath_bias);
    if (to_other > e.tof.multipath_radius) worst_open = std::max(worst_open, std::abs(bias)), ++open;
    if (to_other < 0.05) {
      EXPECT_GT(bias, 0.2 * e.tof.multipath_bias) << p.transpose();
      ++near_corner;
    }
  }
  EXPECT_LT(worst_open, 1e-9);
  EXPECT_GT(open, 1000);
  EXPECT_GT(near_corner, 50);
}

}  // namespace
}  // namespace jointscan::sim
