// Robust ICP, its kernels and length scales, and the global alignment: analytic surfaces with
// known transforms (in metres and in millimetres), articulated and outlier-ridden sources,
// and one real bunny pair against its reference alignment.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/rotation.hpp"
#include "jointscan/io/ply.hpp"
#include "jointscan/registration/global_alignment.hpp"
#include "jointscan/registration/local_geometry.hpp"
#include "jointscan/registration/prepared_target.hpp"
#include "jointscan/registration/robust_icp.hpp"
#include "test_helpers.hpp"

namespace jointscan::registration {
namespace {

constexpr double kDeg = M_PI / 180.0;

double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return rotation_angle(a.rotation() * b.rotation().transpose()) / kDeg;
}

// A bumpy, asymmetric height field over [-1, 1]^2 (scaled by `scale`), so that no rigid
// motion slides it onto itself; `n` random samples with Gaussian noise along z.
PointCloud height_field(int n, double scale, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, noise);
  PointCloud c;
  for (int i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    const double z = 0.25 * std::sin(2.5 * x + 0.5) * std::cos(3 * y) + 0.15 * x * x - 0.1 * x * y;
    c.points.push_back(scale * Eigen::Vector3d(x, y, z + g(rng)));
  }
  return c;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& axis, double angle_deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_about(axis.normalized(), angle_deg * kDeg);
  T.translation() = t;
  return T;
}

PointCloud transformed(const PointCloud& c, const Eigen::Isometry3d& T) {
  PointCloud out = c;
  for (auto& p : out.points) p = T * p;
  return out;
}

TEST(RobustKernel, WeightsHaveTheirDefiningValues) {
  for (const auto k : {RobustKernel::cauchy, RobustKernel::huber, RobustKernel::tukey,
                       RobustKernel::welsch}) {
    EXPECT_DOUBLE_EQ(robust_weight(k, 0.0, 2.0), 1.0);
    // Symmetric and non-increasing in |r|.
    double previous = 1.0;
    for (double r = 0.1; r < 20; r += 0.1) {
      const double w = robust_weight(k, r, 1.0);
      EXPECT_DOUBLE_EQ(w, robust_weight(k, -r, 1.0));
      EXPECT_LE(w, previous + 1e-15);
      previous = w;
    }
  }
  // At r = c sigma: Cauchy 1/2, Huber 1, Welsch 1/e, Tukey 0 (and beyond).
  EXPECT_NEAR(robust_weight(RobustKernel::cauchy, 2.3849 * 3, 3), 0.5, 1e-12);
  EXPECT_NEAR(robust_weight(RobustKernel::huber, 1.345 * 3, 3), 1.0, 1e-12);
  EXPECT_NEAR(robust_weight(RobustKernel::huber, 2 * 1.345 * 3, 3), 0.5, 1e-12);
  EXPECT_NEAR(robust_weight(RobustKernel::welsch, 2.9846 * 3, 3), std::exp(-1.0), 1e-12);
  EXPECT_EQ(robust_weight(RobustKernel::tukey, 4.6851 * 3 * 1.0001, 3), 0.0);
  EXPECT_EQ(parse_robust_kernel("lorentzian"), RobustKernel::cauchy);
  EXPECT_THROW(parse_robust_kernel("l2"), std::invalid_argument);
}

// The Cauchy kernel's loss and weight at scale a: loss ~ r^2 for |r| << a, its derivative in r^2
// is the weight (so IRLS with these weights minimises the loss), 1/2 at |r| = a; the ICP's
// Cauchy weight is that kernel at a = c sigma.
TEST(RobustKernel, CauchyWeightIsTheLossDerivativeAndHalfAtTheScale) {
  const double a = 0.7;
  const CauchyKernel cauchy(a);
  EXPECT_NEAR(cauchy.loss(1e-8), 1e-8 - 1e-16 / (2 * a * a), 1e-22);  // r^2 - r^4 / (2 a^2) + ...
  EXPECT_DOUBLE_EQ(cauchy.weight(a * a), 0.5);
  for (double r : {0.1, 0.7, 2.0, 9.0}) {
    const double s = r * r, h = 1e-6 * s;
    const double derivative = (cauchy.loss(s + h) - cauchy.loss(s - h)) / (2 * h);
    EXPECT_NEAR(derivative, cauchy.weight(s), 1e-8 * cauchy.weight(s)) << r;
    EXPECT_LT(cauchy.loss(s), s) << r;
    EXPECT_DOUBLE_EQ(robust_weight(RobustKernel::cauchy, r, a / kernel_constant(RobustKernel::cauchy)),
                     cauchy.weight(s));
  }
}

TEST(RobustKernel, MadScaleEstimatesGaussianSigmaDespiteOutliers) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.7);
  std::uniform_real_distribution<double> wild(-100, 100);
  std::vector<double> r;
  for (int i = 0; i < 20000; ++i) r.push_back(i % 5 == 0 ? wild(rng) : g(rng));  // 20% outliers
  // The median of |r| moves with the outliers by at most their share; still within 35%.
  EXPECT_NEAR(mad_scale(r), 0.7, 0.25);
  r.erase(std::remove_if(r.begin(), r.end(), [](double v) { return std::abs(v) > 5; }), r.end());
  EXPECT_NEAR(mad_scale(r), 0.7, 0.05);
}

TEST(LocalGeometry, SpacingOfAGridAndItsUnits) {
  std::vector<Eigen::Vector3d> grid;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 50; ++j) grid.emplace_back(0.002 * i, 0.002 * j, 0.0);
  EXPECT_NEAR(estimate_point_spacing(grid), 0.002, 1e-8);  // float k-d tree
  for (auto& p : grid) p *= 1000.0;  // millimetres
  EXPECT_NEAR(estimate_point_spacing(grid), 2.0, 1e-6);
}

TEST(LocalGeometry, NormalsFaceTheViewpointAndNoiseIsMeasured) {
  // A tilted plane with Gaussian noise of 0.001 along its normal.
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.3, 1).normalized();
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 0.001);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 20000; ++i) points.push_back(u(rng) * a + u(rng) * b + g(rng) * n);
  const Eigen::Vector3d viewpoint = -5.0 * n;
  const LocalGeometry geo = estimate_local_geometry(points, 12, viewpoint, 2);
  int facing = 0;
  for (const auto& m : geo.normals) facing += m.dot(-n) > 0.95;
  EXPECT_GT(facing, 0.97 * points.size());
  EXPECT_NEAR(geo.noise_sigma, 0.001, 0.0003);
  EXPECT_NEAR(estimate_noise_sigma(points), geo.noise_sigma, 0.0001);
}

// Depth quantised in steps, as a structured-light camera's disparity levels are a few metres
// away (2 cm steps at 2.7 m in the simulated 320 x 240 frames): a plane at 0.5 to the depth
// axis, its depth rounded to steps of 2 at irregular positions about 1 apart, lies in terraces
// 4 wide, and most 12-point neighbourhoods fit exactly (median residual 0). The estimate then
// comes from the neighbourhoods that straddle steps: not 0 (every noise-scaled threshold
// downstream would collapse with it), and below the rounding's step / sqrt(12), since a
// quadric through 12 points absorbs part of a step.
TEST(LocalGeometry, QuantisedDepthIsNotNoiseFree) {
  const double step = 2.0;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 20000; ++i) {
    const double x = 200 * u(rng), y = 100 * u(rng);
    points.emplace_back(x, y, step * std::round((0.5 * x + 0.02 * y) / step));
  }
  const double rounding = step / std::sqrt(12.0);
  const double sigma = estimate_noise_sigma(points);
  EXPECT_GT(sigma, 0.05 * rounding);
  EXPECT_LT(sigma, rounding);
}

// On a curved surface the noise estimate must not take the curvature for noise: a unit sphere
// with Gaussian noise of 2e-4 along its normal, sampled so that a 12-point neighbourhood
// bends by more than the noise (the residual of a plane reads 2.0 times the noise, 3.6 times
// at half the density); the estimate is the noise, at full and at half density.
TEST(LocalGeometry, NoiseOnACurvedSurfaceIsNotCurvature) {
  std::mt19937 rng(21);
  std::normal_distribution<double> g(0, 1);
  const double noise = 2e-4;
  std::vector<Eigen::Vector3d> points, half;
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3d n(g(rng), g(rng), g(rng));
    n.normalize();
    points.push_back((1.0 + noise * g(rng)) * n);
    if (i % 2 == 0) half.push_back(points.back());
  }
  EXPECT_NEAR(estimate_noise_sigma(points), noise, 0.1 * noise);
  EXPECT_NEAR(estimate_noise_sigma(half), noise, 0.1 * noise);
  EXPECT_NEAR(estimate_local_geometry(points).noise_sigma, noise, 0.1 * noise);
}

// The bounded search finds exactly the unbounded nearest neighbour when it lies within the
// radius and nothing otherwise, for queries on and far off the surface.
TEST(PreparedTarget, NearestWithinIsTheNearestInsideTheRadius) {
  const PointCloud target = height_field(3000, 1.0, 0.002, 11);
  const PreparedTarget prepared(target);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<Eigen::Vector3d> queries;
  for (int i = 0; i < 2000; ++i) queries.emplace_back(u(rng), u(rng), u(rng));
  const double radius = 0.2;
  std::vector<int> all, near;
  std::vector<double> d2_all, d2_near;
  prepared.nearest(queries, &all, &d2_all, 2);
  prepared.nearest_within(queries, radius, &near, &d2_near, 2);
  int inside = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    // Brute force: the true nearest distance.
    double best = std::numeric_limits<double>::infinity();
    for (const auto& p : target.points) best = std::min(best, (p - queries[i]).squaredNorm());
    EXPECT_NEAR(d2_all[i], best, 1e-6);
    if (best < radius * radius * 0.999) {
      ++inside;
      EXPECT_EQ(near[i], all[i]);
      EXPECT_NEAR(d2_near[i], best, 1e-6);
    } else if (best > radius * radius * 1.001) {
      EXPECT_EQ(near[i], -1);
      EXPECT_TRUE(std::isinf(d2_near[i]));
    }
  }
  EXPECT_GT(inside, 100);                      // both kinds of query occur
  EXPECT_LT(inside, static_cast<int>(queries.size()) - 100);
}

// The k-d tree on clouds that defeat naive splitting (a flat grid: one axis of zero extent;
// a line; 200 copies of one point; scattered points) finds the exact nearest neighbour,
// bounded or not.
TEST(PreparedTarget, SearchesAreExactOnDegenerateClouds) {
  PointCloud target;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) target.points.emplace_back(0.01 * i, 0.01 * j, 0.0);
  for (int i = 0; i < 300; ++i) target.points.emplace_back(0.2, 0.2, 0.001 * i);
  for (int i = 0; i < 200; ++i) target.points.emplace_back(0.1, 0.3, 0.05);
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-0.2, 0.6);
  for (int i = 0; i < 100; ++i) target.points.emplace_back(u(rng), u(rng), u(rng));
  const PreparedTarget prepared(target);
  std::vector<Eigen::Vector3d> queries;
  for (int i = 0; i < 1500; ++i) queries.emplace_back(u(rng), u(rng), 0.5 * u(rng));
  queries.insert(queries.end(), target.points.begin(), target.points.begin() + 300);
  std::vector<int> all, near;
  std::vector<double> d2_all, d2_near;
  prepared.nearest(queries, &all, &d2_all, 2);
  const double radius = 0.02;
  prepared.nearest_within(queries, radius, &near, &d2_near, 2);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Eigen::Vector3f q = queries[i].cast<float>();  // the tree works in float
    float best = std::numeric_limits<float>::infinity();
    for (const auto& p : target.points) best = std::min(best, (p.cast<float>() - q).squaredNorm());
    EXPECT_NEAR(d2_all[i], best, 1e-7);
    ASSERT_GE(all[i], 0);
    EXPECT_NEAR((target.points[all[i]].cast<float>() - q).squaredNorm(), best, 1e-7);
    if (best < radius * radius * 0.999) {
      EXPECT_NEAR(d2_near[i], best, 1e-7);
    } else if (best > radius * radius * 1.001) {
      EXPECT_EQ(near[i], -1);
    }
  }
}

// PCA normals are those of each point's 12 nearest neighbours, found here by brute force.
TEST(LocalGeometry, NormalsAreThoseOfTheTwelveNearestPoints) {
  const PointCloud cloud = height_field(1500, 1.0, 0.01, 17);
  const Eigen::Vector3d viewpoint(0, 0, 5);
  const LocalGeometry g = estimate_local_geometry(cloud.points, 12, viewpoint, 2);
  ASSERT_EQ(g.normals.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); i += 7) {
    std::vector<std::pair<double, int>> by_distance;
    for (std::size_t j = 0; j < cloud.size(); ++j)
      by_distance.emplace_back((cloud.points[j] - cloud.points[i]).squaredNorm(), static_cast<int>(j));
    std::partial_sort(by_distance.begin(), by_distance.begin() + 12, by_distance.end());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k = 0; k < 12; ++k) mean += cloud.points[by_distance[k].second] / 12.0;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 12; ++k) {
      const Eigen::Vector3d d = cloud.points[by_distance[k].second] - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if (n.dot(viewpoint - cloud.points[i]) < 0) n = -n;
    EXPECT_LT((g.normals[i] - n).norm(), 1e-6) << "point " << i;
  }
}

// Normals fitted on demand, from several threads at once, equal those of the whole-cloud
// estimate (estimate_local_geometry with the same k and viewpoint).
TEST(PreparedTarget, SurfacesOnDemandEqualTheWholeCloudGeometry) {
  const PointCloud target = height_field(3000, 1.0, 0.002, 13);
  TargetOptions options;
  options.viewpoint = Eigen::Vector3d(0, 0, 5);
  const PreparedTarget prepared(target, options);
  std::vector<int> some;
  for (int j = 0; j < 3000; j += 3) some.push_back(j);
  some.push_back(-1);
  std::vector<PreparedTarget::Surface> surfaces;
  prepared.surfaces_at(some, &surfaces, 2);
  const LocalGeometry g = estimate_local_geometry(target.points, 12, options.viewpoint, 1);
  for (std::size_t i = 0; i + 1 < some.size(); ++i) {
    EXPECT_LT((surfaces[i].normal - g.normals[some[i]]).norm(), 1e-9);
    EXPECT_EQ(surfaces[i].boundary, g.boundary[some[i]] != 0);
  }
  EXPECT_TRUE(surfaces.back().boundary);  // index -1: no surface
  std::vector<int> all(target.size());  // a third cached above, the rest fitted now
  std::iota(all.begin(), all.end(), 0);
  prepared.surfaces_at(all, &surfaces, 2);
  for (std::size_t j = 0; j < target.size(); ++j) {
    EXPECT_LT((surfaces[j].normal - g.normals[j]).norm(), 1e-9);
    EXPECT_EQ(surfaces[j].boundary, g.boundary[j] != 0);
  }
}

// Registration of a resampled, noisy copy of the height field from a pose 8 deg / 0.1 scale
// off the truth; the same in metres and in millimetres.
class RegistersKnownMotion : public ::testing::TestWithParam<double> {};

TEST_P(RegistersKnownMotion, RecoversTheTransform) {
  const double scale = GetParam();
  const PointCloud target = height_field(6000, scale, 0.002, 1);
  const Eigen::Isometry3d T_true = pose({1, 2, -0.5}, 12.0, scale * Eigen::Vector3d(0.3, -0.1, 0.2));
  // source = T_true^-1 (a different sampling of the same surface)
  const PointCloud source = transformed(height_field(5000, scale, 0.002, 2), T_true.inverse());
  const Eigen::Isometry3d T0 = pose({0, 1, 1}, 8.0, scale * Eigen::Vector3d(0.05, 0.05, -0.05)) * T_true;
  const RegistrationResult r = register_robust(source, target, T0);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(rotation_error_deg(r.T_target_from_source, T_true), 0.05);
  EXPECT_LT((r.T_target_from_source.translation() - T_true.translation()).norm(), 0.002 * scale);
  // The floor of the scale is the noise of both clouds: sqrt(2) * 0.002 * scale.
  EXPECT_NEAR(r.sigma, std::sqrt(2.0) * 0.002 * scale, 0.001 * scale);
  EXPECT_GT(r.inlier_fraction, 0.95);
  EXPECT_LT(r.inlier_rmse, 0.006 * scale);
  ASSERT_EQ(r.weights.size(), source.size());
  ASSERT_EQ(r.residuals.size(), source.size());
}

INSTANTIATE_TEST_SUITE_P(Units, RegistersKnownMotion, ::testing::Values(0.1, 100.0));

TEST(RobustIcp, EveryKernelAndPointToPointConverge) {
  const PointCloud target = height_field(4000, 1.0, 0.002, 3);
  const Eigen::Isometry3d T_true = pose({0.3, -1, 0.2}, 5.0, Eigen::Vector3d(0.05, 0.02, -0.04));
  const PointCloud source = transformed(height_field(3000, 1.0, 0.002, 4), T_true.inverse());
  for (const auto kernel : {RobustKernel::cauchy, RobustKernel::huber, RobustKernel::tukey,
                            RobustKernel::welsch}) {
    for (const auto metric : {ResidualMetric::point_to_plane, ResidualMetric::point_to_point}) {
      RegistrationOptions o;
      o.kernel = kernel;
      o.metric = metric;
      o.max_iterations = 200;
      const RegistrationResult r = register_robust(source, target, Eigen::Isometry3d::Identity(), o);
      // Point-to-point is biased by the different samplings of source and target (0.43-0.56
      // degrees here with the weights at the true noise, 0.002).
      const bool plane = metric == ResidualMetric::point_to_plane;
      EXPECT_LT(rotation_error_deg(r.T_target_from_source, T_true), plane ? 0.05 : 0.75)
          << int(kernel) << " " << int(metric);
      EXPECT_LT((r.T_target_from_source.translation() - T_true.translation()).norm(),
                plane ? 0.002 : 0.02);
    }
  }
}

// A third of the surface (x > 1/3) turned about the hinge line x = 1/3 by 25 degrees: the
// base aligns, and the moved points are down-weighted.
TEST(RobustIcp, ArticulatedPartActsAsOutliers) {
  const PointCloud target = height_field(8000, 1.0, 0.002, 5);
  PointCloud source = height_field(8000, 1.0, 0.002, 6);
  const Eigen::Vector3d hinge(1.0 / 3, 0, 0.1);
  const Eigen::Matrix3d R = rotation_about(Eigen::Vector3d::UnitY(), 25 * kDeg);
  std::vector<bool> moved(source.size());
  for (std::size_t i = 0; i < source.size(); ++i)
    if ((moved[i] = source.points[i].x() > 1.0 / 3))
      source.points[i] = hinge + R * (source.points[i] - hinge);
  const Eigen::Isometry3d T_true = pose({1, 1, 0}, 6.0, Eigen::Vector3d(0.04, 0, 0.03));
  source = transformed(source, T_true.inverse());
  const RegistrationResult r = register_robust(source, target, Eigen::Isometry3d::Identity());
  EXPECT_LT(rotation_error_deg(r.T_target_from_source, T_true), 0.1);
  std::size_t n_moved = 0, low = 0, base_high = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (moved[i]) ++n_moved, low += r.weights[i] < 0.5;
    else base_high += r.weights[i] >= 0.5;
  }
  EXPECT_GT(low, 0.9 * n_moved);
  EXPECT_GT(base_high, 0.8 * (source.size() - n_moved));
}

TEST(RobustIcp, ThirtyPercentRandomOutliersDoNotCostAccuracy) {
  const PointCloud target = height_field(6000, 1.0, 0.002, 7);
  const Eigen::Isometry3d T_true = pose({-1, 0.5, 2}, 7.0, Eigen::Vector3d(0.03, -0.05, 0.02));
  PointCloud source = transformed(height_field(5000, 1.0, 0.002, 8), T_true.inverse());
  const RegistrationResult clean = register_robust(source, target, Eigen::Isometry3d::Identity());
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 1500; ++i) source.points.emplace_back(u(rng), u(rng), 0.5 * u(rng));
  const RegistrationResult noisy = register_robust(source, target, Eigen::Isometry3d::Identity());
  const double clean_error = rotation_error_deg(clean.T_target_from_source, T_true);
  const double noisy_error = rotation_error_deg(noisy.T_target_from_source, T_true);
  EXPECT_LT(clean_error, 0.05);
  EXPECT_LT(noisy_error, 0.05);
  EXPECT_LT((noisy.T_target_from_source.translation() - T_true.translation()).norm(), 0.002);
}

// With residuals_of_all_points = false the pose is the same, and the iteration points keep
// exactly the residuals they have in the full evaluation while the others are off the target.
TEST(RobustIcp, ResidualsOfTheIterationSubsetOnly) {
  const PointCloud target = height_field(6000, 1.0, 0.002, 13);
  const Eigen::Isometry3d T_true = pose({0.5, 1, -1}, 4.0, Eigen::Vector3d(0.02, 0.01, -0.03));
  const PointCloud source = transformed(height_field(5000, 1.0, 0.002, 14), T_true.inverse());
  RegistrationOptions o;
  o.max_iteration_points = 1000;
  const RegistrationResult all = register_robust(source, target, Eigen::Isometry3d::Identity(), o);
  o.residuals_of_all_points = false;
  const RegistrationResult some = register_robust(source, target, Eigen::Isometry3d::Identity(), o);
  EXPECT_TRUE(some.T_target_from_source.isApprox(all.T_target_from_source, 1e-12));
  std::size_t evaluated = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (some.target_index[i] < 0) {
      EXPECT_TRUE(std::isinf(some.residuals[i]));
      EXPECT_EQ(some.weights[i], 0.0);
      continue;
    }
    ++evaluated;
    EXPECT_EQ(some.residuals[i], all.residuals[i]);
    EXPECT_EQ(some.weights[i], all.weights[i]);
  }
  EXPECT_GT(evaluated, 900u);
  EXPECT_LE(evaluated, 1000u);
  EXPECT_NEAR(some.inlier_fraction, all.inlier_fraction, 0.05);
}

TEST(RobustIcp, TooFewPointsIsAnInputError) {
  PointCloud tiny;
  for (int i = 0; i < 9; ++i) tiny.points.emplace_back(i, i * i, 0);
  const PointCloud target = height_field(100, 1.0, 0.0, 1);
  EXPECT_THROW(register_robust(tiny, target, Eigen::Isometry3d::Identity()), InputError);
  EXPECT_THROW(register_robust(target, tiny, Eigen::Isometry3d::Identity()), InputError);
}

// ---- the real bunny: 045 -> 000 against bun.conf (data README: p_common = R(q)^T p + t)

Eigen::Isometry3d conf_pose(const std::string& conf, const std::string& file) {
  std::ifstream in(conf);
  for (std::string line; std::getline(in, line);) {
    std::istringstream w(line);
    std::string kind, name;
    double tx, ty, tz, qx, qy, qz, qw;
    if (w >> kind >> name >> tx >> ty >> tz >> qx >> qy >> qz >> qw && name == file) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix().transpose();
      T.translation() = Eigen::Vector3d(tx, ty, tz);
      return T;
    }
  }
  ADD_FAILURE() << file << " not in " << conf;
  return Eigen::Isometry3d::Identity();
}

struct BunnyPair {
  PointCloud source, target;
  Eigen::Isometry3d T_ref;
};

bool load_bunny_pair(BunnyPair* pair) {
  const std::string dir = test::shared_data("stanford-bunny");
  if (dir.empty()) return false;
  pair->source = read_ply(dir + "/bun045.ply");
  pair->target = read_ply(dir + "/bun000.ply");
  pair->T_ref = conf_pose(dir + "/bun.conf", "bun000.ply").inverse() *
                conf_pose(dir + "/bun.conf", "bun045.ply");
  return true;
}

TEST(RobustIcpBunny, PerturbedReferenceConvergesToIt) {
  BunnyPair b;
  if (!load_bunny_pair(&b)) GTEST_SKIP() << "shared data absent";
  const PreparedTarget target(b.target);
  for (const auto& [axis, dir] : {std::pair{Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(-1, 0, 1)},
                                  std::pair{Eigen::Vector3d(0, -1, 1), Eigen::Vector3d(2, 1, 0)}}) {
    const Eigen::Isometry3d T0 = pose(axis, 5.0, 0.005 * dir.normalized()) * b.T_ref;
    const RegistrationResult r = register_robust(b.source, target, T0);
    EXPECT_LT(rotation_error_deg(r.T_target_from_source, b.T_ref), 0.3);
    EXPECT_LT((r.T_target_from_source.translation() - b.T_ref.translation()).norm(), 0.001);
    EXPECT_TRUE(r.converged);
  }
}

// The global alignment from the identity (34 degrees off) and the robust ICP from its best
// pose, with the scans in metres and in millimetres: the same defaults, the same answer.
TEST(GlobalAlignmentBunny, FromTheIdentityInMetresAndMillimetres) {
  BunnyPair b;
  if (!load_bunny_pair(&b)) GTEST_SKIP() << "shared data absent";
  for (const double unit : {1.0, 1000.0}) {
    PointCloud source = b.source, target = b.target;
    for (auto& p : source.points) p *= unit;
    for (auto& p : target.points) p *= unit;
    const GlobalAlignmentResult g = align_globally(source, target);
    ASSERT_TRUE(g.found) << "unit " << unit;
    ASSERT_EQ(g.candidates.size(), g.candidate_inlier_fractions.size());
    EXPECT_TRUE(std::is_sorted(g.candidate_inlier_fractions.rbegin(),
                               g.candidate_inlier_fractions.rend()));
    EXPECT_LT(rotation_error_deg(g.T_target_from_source, b.T_ref), 10.0) << "unit " << unit;
    const RegistrationResult r = register_robust(source, target, g.T_target_from_source);
    EXPECT_LT(rotation_error_deg(r.T_target_from_source, b.T_ref), 0.3) << "unit " << unit;
    EXPECT_LT((r.T_target_from_source.translation() - unit * b.T_ref.translation()).norm(),
              0.001 * unit);
  }
}

// Articulated, on a real scan with an exact truth: the even-indexed points of bun000 with a
// third of them (beyond a cut across the longest extent) turned about a hinge in the cut,
// registered onto the odd-indexed points (disjoint samples of the same surface, so the truth
// is the identity) from a 5 degree / 5 mm start: the base stays within 0.2 degree, and at
// least 90% of the turned points end up weighted below 0.5.
TEST(RobustIcpBunny, TurnedThirdIsDownWeightedAndTheBaseHolds) {
  const std::string dir = test::shared_data("stanford-bunny");
  if (dir.empty()) GTEST_SKIP() << "shared data absent";
  const PointCloud scan = read_ply(dir + "/bun000.ply");
  PointCloud base_source, target;
  for (std::size_t i = 0; i < scan.size(); ++i)
    (i % 2 ? target : base_source).points.push_back(scan.points[i]);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : base_source.points) c += p;
  c /= static_cast<double>(base_source.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : base_source.points) cov += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d longest = eig.eigenvectors().col(2), hinge_dir = eig.eigenvectors().col(1);
  std::vector<double> along;
  for (const auto& p : base_source.points) along.push_back((p - c).dot(longest));
  std::vector<double> sorted = along;
  std::nth_element(sorted.begin(), sorted.begin() + 2 * sorted.size() / 3, sorted.end());
  const double cut = sorted[2 * sorted.size() / 3];
  const PreparedTarget prepared(target);
  for (const double hinge_deg : {10.0, 40.0}) {
    PointCloud source = base_source;
    const Eigen::Matrix3d R = rotation_about(hinge_dir, hinge_deg * kDeg);
    const Eigen::Vector3d hinge_point = c + cut * longest;
    std::vector<bool> turned(source.size());
    for (std::size_t i = 0; i < source.size(); ++i)
      if ((turned[i] = along[i] > cut))
        source.points[i] = hinge_point + R * (source.points[i] - hinge_point);
    // 5 degrees about an axis through the centroid, then 5 mm.
    Eigen::Isometry3d T0 = pose({1, -2, 1}, 5.0, Eigen::Vector3d::Zero());
    T0.translation() = c - T0.linear() * c + 0.005 * Eigen::Vector3d(2, 1, -2).normalized();
    const RegistrationResult r = register_robust(source, prepared, T0);
    EXPECT_LT(rotation_error_deg(r.T_target_from_source, Eigen::Isometry3d::Identity()), 0.2)
        << "hinge " << hinge_deg;
    EXPECT_LT(r.T_target_from_source.translation().norm(), 0.0003) << "hinge " << hinge_deg;
    std::size_t n_turned = 0, low = 0;
    for (std::size_t i = 0; i < source.size(); ++i)
      if (turned[i]) ++n_turned, low += r.weights[i] < 0.5;
    EXPECT_GE(low, 0.9 * n_turned) << "hinge " << hinge_deg;
  }
}

}  // namespace
}  // namespace jointscan::registration
