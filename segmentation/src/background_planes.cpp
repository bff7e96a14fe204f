#include "jointscan/segmentation/background_planes.hpp"

#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_plane.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/linestring.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <boost/geometry/multi/geometries/multi_point.hpp>

#include "jointscan/core/kd_tree.hpp"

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
  bg::model::linestring<Point2> boundary;  // the outline's ring, for distances from inside it
  bool in_front = false, background = false;
};

double signed_distance(const BackgroundPlane& plane, const Eigen::Vector3d& p) {
  return plane.normal.dot(p) + plane.offset;
}

// The principal directions of points[indices] (eigenvectors of their scatter about `mean`,
// smallest first).
Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> principal_directions(const std::vector<Eigen::Vector3d>& points,
                                                                     const std::vector<int>& indices,
                                                                     Eigen::Vector3d* mean) {
  *mean = Eigen::Vector3d::Zero();
  for (int k : indices) *mean += points[k];
  *mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int k : indices) scatter += (points[k] - *mean) * (points[k] - *mean).transpose();
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter);
}

// The least-squares plane of the inliers (the smallest principal direction), its normal
// towards the sensor at the origin, and their outline.
Candidate fit_candidate(const std::vector<Eigen::Vector3d>& sample, std::vector<int> inliers) {
  Eigen::Vector3d mean;
  const auto eig = principal_directions(sample, inliers, &mean);
  Candidate c;
  c.plane.normal = eig.eigenvectors().col(0);
  if (c.plane.normal.dot(-mean) < 0) c.plane.normal = -c.plane.normal;
  c.plane.offset = -c.plane.normal.dot(mean);
  c.u = eig.eigenvectors().col(2);
  c.v = c.plane.normal.cross(c.u);
  bg::model::multi_point<Point2> projected;
  for (int k : inliers) projected.emplace_back(c.u.dot(sample[k]), c.v.dot(sample[k]));
  bg::convex_hull(projected, c.outline);
  c.boundary.assign(c.outline.outer().begin(), c.outline.outer().end());
  c.sample_inliers = std::move(inliers);
  return c;
}

// RANSAC planes, each from the points no earlier one holds, while one holds enough of them.
std::vector<Candidate> extract_planes(const std::vector<Eigen::Vector3d>& sample, double inlier_distance,
                                      const BackgroundPlaneOptions& o) {
  // PCL reports each degenerate random sample on stderr; the search just draws another.
  static const bool pcl_quiet = (pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS), true);
  (void)pcl_quiet;
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : sample) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  std::vector<char> taken(sample.size(), 0);
  std::vector<Candidate> planes;
  const std::size_t min_points = static_cast<std::size_t>(o.min_edge_plane_fraction * sample.size());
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
// shadow's by min_margin_beyond of the shadow's extent that way.
int sides_beyond(const bg::model::box<Point2>& outline, const bg::model::box<Point2>& shadow,
                 const BackgroundPlaneOptions& o) {
  const double du = o.min_margin_beyond * (shadow.max_corner().x() - shadow.min_corner().x());
  const double dv = o.min_margin_beyond * (shadow.max_corner().y() - shadow.min_corner().y());
  return (outline.min_corner().x() < shadow.min_corner().x() - du) +
         (outline.max_corner().x() > shadow.max_corner().x() + du) +
         (outline.min_corner().y() < shadow.min_corner().y() - dv) +
         (outline.max_corner().y() > shadow.max_corner().y() + dv);
}

// Distance from q, in c's plane, to c's outline boundary.
double inside_by(const Candidate& c, const Point2& q) { return bg::distance(q, c.boundary); }

// Whether two planes are within min_edge_angle_deg of parallel.
bool parallel(const Candidate& a, const Candidate& b, const BackgroundPlaneOptions& o) {
  return std::abs(a.plane.normal.dot(b.plane.normal)) > std::cos(o.min_edge_angle_deg * M_PI / 180.0);
}

// Whether p, off plane c's band, is the plane's own noise: less than behind_distance inlier
// distances from it and inside its outline by more than edge_reach inlier distances (the far
// end of a floor, whose depth noise grows with range beyond the scan's median noise). An
// object's body just behind its face hangs at the face's edge.
bool noise_tail_of(const Candidate& c, const Eigen::Vector3d& p, double inlier_distance,
                   const BackgroundPlaneOptions& o) {
  if (std::abs(signed_distance(c.plane, p)) > o.behind_distance * inlier_distance) return false;
  const Point2 q(c.u.dot(p), c.v.dot(p));
  return bg::within(q, c.outline) && inside_by(c, q) > o.edge_reach * inlier_distance;
}

// Whether plane c meets plane b at b's outline: at least min_contact_points of c's points lie
// within edge_reach inlier distances of b, and their median, in b's plane, lies inside b's
// outline by at most max_edge_inside inlier distances (a wall standing at the floor's far edge; a
// cabinet's side standing on the floor meets it well inside the floor's outline).
bool meets_at_outline(const Candidate& c, const Candidate& b, const std::vector<Eigen::Vector3d>& sample,
                      double inlier_distance, const BackgroundPlaneOptions& o) {
  std::vector<double> inside;
  for (int k : c.sample_inliers) {
    if (std::abs(signed_distance(b.plane, sample[k])) > o.edge_reach * inlier_distance) continue;
    const Point2 q(b.u.dot(sample[k]), b.v.dot(sample[k]));
    inside.push_back(bg::within(q, b.outline) ? inside_by(b, q) : 0.0);
  }
  if (inside.size() < o.min_contact_points) return false;
  const auto median = inside.begin() + inside.size() / 2;
  std::nth_element(inside.begin(), median, inside.end());
  return *median <= o.max_edge_inside * inlier_distance;
}

// The object's own points within a background plane's band go back to the object: the bottom
// rim of a thin object lying on the plane (the sides of pliers on a floor: 17% of their points
// lie within the band of a ToF camera's noise). A masked point within rim_reach inlier
// distances of the object (unmasked points clear of every plane's band and its noise tail) is
// one when the surface through its rim_neighbours nearest unmasked or candidate points (their
// smallest principal direction) leans more than max_rim_tilt_deg from its plane's normal: the
// object's side rises from the plane, the plane's own points around it lie in it.
void keep_rims_with_the_object(const std::vector<Eigen::Vector3d>& points, double inlier_distance,
                               const std::vector<BackgroundPlane>& planes, const BackgroundPlaneOptions& o,
                               std::vector<std::uint8_t>* mask) {
  auto clear_of_planes = [&](const Eigen::Vector3d& p) {
    for (const auto& plane : planes)
      if (std::abs(signed_distance(plane, p)) <= o.behind_distance * inlier_distance) return false;
    return true;
  };
  std::vector<Eigen::Vector3d> object, unmasked;
  for (std::size_t k = 0; k < points.size(); ++k) {
    if ((*mask)[k]) continue;
    unmasked.push_back(points[k]);
    if (clear_of_planes(points[k])) object.push_back(points[k]);
  }
  if (object.empty() || unmasked.size() == points.size()) return;
  std::vector<std::size_t> masked;
  std::vector<Eigen::Vector3d> queries;
  for (std::size_t k = 0; k < points.size(); ++k)
    if ((*mask)[k]) masked.push_back(k), queries.push_back(points[k]);
  std::vector<int> index;
  std::vector<float> d2;
  KdTree(object).nearest_within(queries, o.rim_reach * inlier_distance, &index, &d2, 1);
  // The rim candidates and the object: the points whose neighbourhoods are looked at.
  std::vector<std::size_t> near;
  std::vector<Eigen::Vector3d> local = unmasked;
  for (std::size_t q = 0; q < masked.size(); ++q)
    if (index[q] >= 0) near.push_back(masked[q]), local.push_back(points[masked[q]]);
  if (near.empty() || local.size() < static_cast<std::size_t>(o.rim_neighbours)) return;
  const KdTree tree(local);
  const double min_tilt_cos = std::cos(o.max_rim_tilt_deg * M_PI / 180.0);
  std::vector<int> nb(o.rim_neighbours);
  std::vector<float> nb_d2(o.rim_neighbours);
  for (std::size_t k : near) {
    tree.knn(points[k], o.rim_neighbours, nb.data(), nb_d2.data());
    Eigen::Vector3d mean;
    const Eigen::Vector3d normal = principal_directions(local, nb, &mean).eigenvectors().col(0);
    bool in_a_plane = false;  // the surface there is a background plane's
    for (const auto& plane : planes)
      in_a_plane = in_a_plane || (std::abs(signed_distance(plane, points[k])) <= inlier_distance &&
                                  std::abs(normal.dot(plane.normal)) >= min_tilt_cos);
    if (!in_a_plane) (*mask)[k] = 0;
  }
}

// Whether the object is in front of each plane: at least min_in_front_fraction of the sample
// points off it (and off its noise tail) lie in front. `on_plane`: each sample point's plane, or -1.
void mark_in_front(const std::vector<Eigen::Vector3d>& sample, const std::vector<int>& on_plane,
                   double inlier_distance, const BackgroundPlaneOptions& o, std::vector<Candidate>* planes) {
  for (std::size_t c = 0; c < planes->size(); ++c) {
    Candidate& plane = (*planes)[c];
    std::size_t off = 0, in_front = 0;
    for (std::size_t k = 0; k < sample.size(); ++k) {
      if (on_plane[k] == static_cast<int>(c) || noise_tail_of(plane, sample[k], inlier_distance, o)) continue;
      ++off;
      in_front += signed_distance(plane.plane, sample[k]) > -inlier_distance;
    }
    plane.in_front = off > 0 && in_front >= o.min_in_front_fraction * off;
  }
}

// The object is every point on no background plane. Which planes are background depends on
// that, so each in-front plane starts as a candidate and the test runs until no candidate
// fails: a plane that fails gives its points back to the object for the others' tests (the
// object only grows, so this ends within one round per plane). A laptop's screen, a plane
// with the rest of the laptop in front of it, is no background, and its shadow on the base
// under it falls mostly beyond the base's outline; tested as if the screen were background
// too, the base would be judged on the shadow of its own edges alone.
void keep_planes_around_the_object(const std::vector<Eigen::Vector3d>& sample, const std::vector<int>& on_plane,
                                   double inlier_distance, const BackgroundPlaneOptions& o,
                                   std::vector<Candidate>* candidates) {
  std::vector<Candidate>& planes = *candidates;
  for (auto& c : planes) c.background = c.in_front && c.sample_inliers.size() >= o.min_plane_fraction * sample.size();
  // On this or another candidate, or within behind_distance inlier distances of one (its noise
  // tail outside RANSAC's band, which would spread the object over the plane's whole extent).
  auto near_candidate = [&](std::size_t k) {
    if (on_plane[k] >= 0 && planes[on_plane[k]].background) return true;
    for (const auto& b : planes)
      if (b.background && std::abs(signed_distance(b.plane, sample[k])) <= o.behind_distance * inlier_distance)
        return true;
    return false;
  };
  for (bool changed = true; changed;) {
    changed = false;
    for (auto& c : planes) {
      if (!c.background) continue;
      std::vector<Point2> hits, footprint;
      for (std::size_t k = 0; k < sample.size(); ++k) {
        if (near_candidate(k)) continue;
        if (!(signed_distance(c.plane, sample[k]) > inlier_distance)) continue;
        footprint.emplace_back(c.u.dot(sample[k]), c.v.dot(sample[k]));
        if (const auto hit = shadow_on(c, sample[k])) hits.push_back(*hit);
      }
      const auto extent = bg::return_envelope<bg::model::box<Point2>>(c.outline);
      const bool surrounds_shadow = !hits.empty() && hits.size() >= o.min_shadow_fraction * footprint.size() &&
                                    sides_beyond(extent, robust_extent(hits), o) >= o.min_sides_beyond;
      const bool surrounds_footprint = !footprint.empty() && c.sample_inliers.size() >= footprint.size() &&
                                       sides_beyond(extent, robust_extent(footprint), o) >= o.min_sides_beyond;
      // An object to be the background of: as many points as the smallest plane searched for
      // (the edges left when a laptop's base and screen both count as candidates are not one).
      const bool object_in_front = footprint.size() >= o.min_edge_plane_fraction * sample.size();
      c.background = object_in_front && (surrounds_shadow || surrounds_footprint);
      changed = changed || !c.background;
    }
  }
}

// A smaller plane that the object is in front of and that meets a background plane along
// that plane's outline: the strip of a wall at the edge of the view, beyond the floor.
// (Not one within min_edge_angle_deg of parallel to a background plane: a layer of its noise, or
// an object's face lying on it.)
void add_strips_at_background_edges(const std::vector<Eigen::Vector3d>& sample, double inlier_distance,
                                    const BackgroundPlaneOptions& o, std::vector<Candidate>* candidates) {
  std::vector<Candidate>& planes = *candidates;
  auto parallel_to_background = [&](const Candidate& c) {
    for (const auto& b : planes)
      if (b.background && parallel(c, b, o)) return true;
    return false;
  };
  for (auto& c : planes)
    if (!c.background && c.in_front && !parallel_to_background(c))
      for (const auto& b : planes)
        if (&b != &c && b.background && meets_at_outline(c, b, sample, inlier_distance, o)) c.background = true;
}

}  // namespace

Background find_background_planes(const std::vector<Eigen::Vector3d>& points, double inlier_distance,
                                   const BackgroundPlaneOptions& o) {
  Background out;
  out.mask.assign(points.size(), 0);
  const std::size_t step = std::max<std::size_t>(1, (points.size() + kSearchPoints - 1) / kSearchPoints);
  std::vector<Eigen::Vector3d> sample;
  for (std::size_t k = 0; k < points.size(); k += step) sample.push_back(points[k]);
  if (sample.size() < 20 || !(inlier_distance > 0)) return out;
  std::vector<Candidate> planes = extract_planes(sample, inlier_distance, o);

  std::vector<int> on_plane(sample.size(), -1);  // on which plane each sample point lies (-1: none)
  for (std::size_t c = 0; c < planes.size(); ++c)
    for (int k : planes[c].sample_inliers) on_plane[k] = static_cast<int>(c);
  mark_in_front(sample, on_plane, inlier_distance, o, &planes);
  keep_planes_around_the_object(sample, on_plane, inlier_distance, o, &planes);
  add_strips_at_background_edges(sample, inlier_distance, o, &planes);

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
  keep_rims_with_the_object(points, inlier_distance, out.planes, o, &out.mask);
  return out;
}

}  // namespace jointscan::segmentation
