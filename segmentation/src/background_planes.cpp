#include "jointscan/segmentation/background_planes.hpp"

#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_plane.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <optional>
#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <boost/geometry/multi/geometries/multi_point.hpp>

namespace jointscan::segmentation {

namespace {

namespace bg = boost::geometry;
using Point2 = bg::model::d2::point_xy<double>;
using Outline = bg::model::polygon<Point2>;

// Points of the scan that the plane search looks at (an even subsample), and the most planes
// it extracts (largest first): a floor, a wall or two, and the object's own large faces.
constexpr std::size_t kSearchPoints = 20000;
constexpr int kMaxPlanes = 5;
constexpr int kRansacIterations = 500;

struct Candidate {
  BackgroundPlane plane;
  Eigen::Vector3d u, v;  // in-plane basis
  std::vector<int> sample_inliers;
  Outline outline;       // convex hull of the inliers, in (u, v)
  bool in_front = false, background = false;
};

double signed_distance(const BackgroundPlane& plane, const Eigen::Vector3d& p) {
  return plane.normal.dot(p) + plane.offset;
}

// The least-squares plane of the inliers (the smallest principal direction), its normal
// towards the sensor at the origin, and their outline.
Candidate fit_candidate(const std::vector<Eigen::Vector3d>& sample, std::vector<int> inliers) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k : inliers) mean += sample[k];
  mean /= static_cast<double>(inliers.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int k : inliers) scatter += (sample[k] - mean) * (sample[k] - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Candidate c;
  c.plane.normal = eig.eigenvectors().col(0);
  if (c.plane.normal.dot(-mean) < 0) c.plane.normal = -c.plane.normal;
  c.plane.offset = -c.plane.normal.dot(mean);
  c.u = eig.eigenvectors().col(2);
  c.v = c.plane.normal.cross(c.u);
  bg::model::multi_point<Point2> projected;
  for (int k : inliers) projected.emplace_back(c.u.dot(sample[k]), c.v.dot(sample[k]));
  bg::convex_hull(projected, c.outline);
  c.sample_inliers = std::move(inliers);
  return c;
}

// RANSAC planes, each from the points no earlier one holds, while one holds enough of them.
std::vector<Candidate> extract_planes(const std::vector<Eigen::Vector3d>& sample, double inlier_distance) {
  // PCL reports each degenerate random sample on stderr; the search just draws another.
  static const bool pcl_quiet = (pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS), true);
  (void)pcl_quiet;
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : sample) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  std::vector<char> taken(sample.size(), 0);
  std::vector<Candidate> planes;
  const std::size_t min_points = static_cast<std::size_t>(kMinBackgroundFraction * sample.size());
  for (int round = 0; round < kMaxPlanes; ++round) {
    std::vector<int> free;
    for (std::size_t k = 0; k < sample.size(); ++k)
      if (!taken[k]) free.push_back(static_cast<int>(k));
    if (free.size() < std::max<std::size_t>(min_points, 3)) break;
    // random = false: PCL seeds its generator with a constant, so the search is deterministic.
    auto model = std::make_shared<pcl::SampleConsensusModelPlane<pcl::PointXYZ>>(cloud, free, false);
    pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, inlier_distance);
    ransac.setMaxIterations(kRansacIterations);
    if (!ransac.computeModel()) break;
    std::vector<int> inliers;
    ransac.getInliers(inliers);
    if (inliers.size() < std::max<std::size_t>(min_points, 3)) break;
    for (int k : inliers) taken[k] = 1;
    planes.push_back(fit_candidate(sample, std::move(inliers)));
  }
  return planes;
}

// Where the sensor ray through p (from the origin) meets the plane behind p, in (u, v), if it
// does inside the plane's outline.
std::optional<Point2> shadow_on(const Candidate& c, const Eigen::Vector3d& p) {
  const double along = c.plane.normal.dot(p);
  if (along >= 0) return std::nullopt;  // the ray runs parallel to the plane or away from it
  const double t = -c.plane.offset / along;
  if (!(t > 1.0)) return std::nullopt;
  const Eigen::Vector3d hit = t * p;
  const Point2 q(c.u.dot(hit), c.v.dot(hit));
  if (!bg::within(q, c.outline)) return std::nullopt;
  return q;
}

// The box from the 2nd to the 98th percentile of the points along each axis: a few stray
// returns (outliers, mixed pixels) in front of the plane do not stretch the shadow.
bg::model::box<Point2> robust_extent(const std::vector<Point2>& points) {
  std::vector<double> u, v;
  for (const auto& p : points) u.push_back(p.x()), v.push_back(p.y());
  auto quantile = [](std::vector<double>& x, double q) {
    const auto at = x.begin() + static_cast<std::ptrdiff_t>(q * (x.size() - 1));
    std::nth_element(x.begin(), at, x.end());
    return *at;
  };
  return {Point2(quantile(u, 0.02), quantile(v, 0.02)), Point2(quantile(u, 0.98), quantile(v, 0.98))};
}

// On how many of its four sides (along u and v) the outline's extent reaches beyond the
// shadow's by kMinMarginBeyondShadow of the shadow's extent that way.
int sides_beyond(const bg::model::box<Point2>& outline, const bg::model::box<Point2>& shadow) {
  const double du = kMinMarginBeyondShadow * (shadow.max_corner().x() - shadow.min_corner().x());
  const double dv = kMinMarginBeyondShadow * (shadow.max_corner().y() - shadow.min_corner().y());
  return (outline.min_corner().x() < shadow.min_corner().x() - du) +
         (outline.max_corner().x() > shadow.max_corner().x() + du) +
         (outline.min_corner().y() < shadow.min_corner().y() - dv) +
         (outline.max_corner().y() > shadow.max_corner().y() + dv);
}

}  // namespace

Background find_background_planes(const std::vector<Eigen::Vector3d>& points, double inlier_distance) {
  Background out;
  out.mask.assign(points.size(), 0);
  const std::size_t step = std::max<std::size_t>(1, (points.size() + kSearchPoints - 1) / kSearchPoints);
  std::vector<Eigen::Vector3d> sample;
  for (std::size_t k = 0; k < points.size(); k += step) sample.push_back(points[k]);
  if (sample.size() < 20 || !(inlier_distance > 0)) return out;
  std::vector<Candidate> planes = extract_planes(sample, inlier_distance);

  // On which plane each sample point lies (-1: none); the object in front of each plane.
  std::vector<int> on_plane(sample.size(), -1);
  for (std::size_t c = 0; c < planes.size(); ++c)
    for (int k : planes[c].sample_inliers) on_plane[k] = static_cast<int>(c);
  for (std::size_t c = 0; c < planes.size(); ++c) {
    std::size_t off = 0, in_front = 0;
    for (std::size_t k = 0; k < sample.size(); ++k) {
      if (on_plane[k] == static_cast<int>(c)) continue;
      ++off;
      in_front += signed_distance(planes[c].plane, sample[k]) > -inlier_distance;
    }
    planes[c].in_front = off > 0 && in_front >= kMinInFrontFraction * off;
  }
  // The object is every point on no background plane. Which planes are background depends on
  // that, so each in-front plane starts as a candidate and the test runs until no candidate
  // fails: a plane that fails gives its points back to the object for the others' tests (the
  // object only grows, so this ends within one round per plane). A laptop's screen, a plane
  // with the rest of the laptop in front of it, is no background, and its shadow on the base
  // under it falls mostly beyond the base's outline; tested as if the screen were background
  // too, the base would be judged on the shadow of its own edges alone.
  for (auto& c : planes) c.background = c.in_front;
  for (bool changed = true; changed;) {
    changed = false;
    for (auto& c : planes) {
      if (!c.background) continue;
      std::size_t object = 0;
      std::vector<Point2> hits;
      for (std::size_t k = 0; k < sample.size(); ++k) {
        if (on_plane[k] >= 0 && planes[on_plane[k]].background) continue;  // on this or another candidate
        if (!(signed_distance(c.plane, sample[k]) > inlier_distance)) continue;
        ++object;
        if (const auto hit = shadow_on(c, sample[k])) hits.push_back(*hit);
      }
      c.background = object > 0 && hits.size() >= kMinShadowFraction * object &&
                     sides_beyond(bg::return_envelope<bg::model::box<Point2>>(c.outline), robust_extent(hits)) >=
                         kMinSidesBeyondShadow;
      changed = changed || !c.background;
    }
  }

  // Every scan point on a background plane, within its outline (grown by the inlier distance:
  // the outline is the subsample's).
  for (const auto& c : planes) {
    if (!c.background) continue;
    BackgroundPlane plane = c.plane;
    plane.points = 0;
    for (std::size_t k = 0; k < points.size(); ++k) {
      if (out.mask[k] || std::abs(signed_distance(c.plane, points[k])) > inlier_distance) continue;
      const Point2 q(c.u.dot(points[k]), c.v.dot(points[k]));
      if (bg::distance(q, c.outline) <= inlier_distance) out.mask[k] = 1, ++plane.points;
    }
    out.planes.push_back(plane);
  }
  return out;
}

}  // namespace jointscan::segmentation
