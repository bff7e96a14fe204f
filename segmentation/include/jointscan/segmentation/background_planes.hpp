#pragma once
// Background in a scan: large planes behind the object as the sensor sees it (a floor, the
// table the object stands on, a wall). They are not parts of the articulated object; whether
// one stays with the base or moves against it (the table an object was moved on) is decided
// later, from the part poses (docs/pipeline.md#background).
//
// A plane is background when, in the scan's own frame (the sensor at the origin):
//   - it holds at least min_plane_fraction of the scan's points (RANSAC, largest first);
//   - the object is in front of it: at least min_in_front_fraction of the points off it lie on
//     the sensor's side (an object's own face, seen from outside, has the object behind it).
//     Points less than behind_distance inlier distances from it and inside its outline by more
//     than edge_reach are its own noise, not off it (the far end of a floor, whose depth noise
//     grows with range beyond the scan's median noise); an object's body just behind its face
//     hangs at the face's edge;
//   - the object in front of it holds at least min_edge_plane_fraction of the points (the edges
//     left when a laptop's base and screen both count as candidates are not one);
//   - it surrounds the object: its outline (the convex hull of its points) reaches beyond the
//     object's extent on at least min_sides_beyond of its four sides (along its principal
//     directions) by min_margin_beyond of that extent, the object's extent being either
//       - its shadow on the plane, where at least min_shadow_fraction of the object meets the
//         plane along the sensor rays inside the outline (a floor or a table under it), or
//       - its footprint, its orthogonal projection on the plane, where the plane holds at
//         least as many points as the object (a wall behind it that the rays through the
//         object do not reach: they meet the floor first).
//     A part of the object that other parts stand on (a laptop's base under its screen) or a
//     cabinet's back panel that its shelf and door shadow does neither.
// The object here is every point on no background plane and not within behind_distance inlier
// distances of one: a plane that fails the test counts as object in the others' (the laptop's
// screen is a plane too, and its shadow falls beyond the base's outline).
// A smaller plane (down to min_edge_plane_fraction) that the object is in front of, not within
// min_edge_angle_deg of parallel to a background plane, is background too where it meets one at
// its outline: min_contact_points of its points within edge_reach inlier distances of it, their
// median inside its outline by at most max_edge_inside (the strip of a wall at the edge of the
// view, beyond the floor; a cabinet standing on the floor meets it well inside).
// The mask is every point within the inlier distance of a background plane, inside its outline,
// except the object's rim: a masked point within rim_reach inlier distances of the object whose
// rim_neighbours nearest points' surface leans more than max_rim_tilt_deg from the plane (the
// sides of pliers lying on a floor, a fifth of their points within a ToF camera's band).
// Every threshold is a fraction of points, an angle or a multiple of the plane's inlier
// distance, which the caller derives from the scan's noise and spacing.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace jointscan::segmentation {

// The thresholds of the test above (the distances in inlier distances).
struct BackgroundPlaneOptions {
  double min_plane_fraction = 0.05;      // of the scan's points, on a background plane
  double min_in_front_fraction = 0.95;   // of the points off it, in front of it
  double min_shadow_fraction = 0.5;      // of the object, its shadow on the plane
  int min_sides_beyond = 3;              // of the outline's four sides, beyond the object's extent
  double min_margin_beyond = 0.1;        // by this fraction of that extent
  double behind_distance = 3.0;          // a plane's own noise tail, and its object's reach
  double min_edge_plane_fraction = 0.01; // of the points: smallest plane searched, smallest object
  std::size_t min_contact_points = 10;   // where a smaller plane meets a background plane
  double edge_reach = 4.0;               // contact, and a plane's noise tail inside its outline
  double max_edge_inside = 10.0;         // a contact's median inside the outline
  double min_edge_angle_deg = 30.0;      // planes closer to parallel do not meet at an edge
  double rim_reach = 4.0;                // object rim: band points this near the object
  int rim_neighbours = 20;               // ... whose neighbourhood's surface
  double max_rim_tilt_deg = 45.0;        // ... leans more than this from the plane
};

struct BackgroundPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, towards the sensor
  double offset = 0;                                  // normal . x + offset = 0 on the plane
  std::size_t points = 0;                             // of the scan, on it
};

struct Background {
  std::vector<std::uint8_t> mask;      // per scan point: on a background plane
  std::vector<BackgroundPlane> planes;
};

// `points` in the scan's frame (the sensor at the origin); `inlier_distance` the distance from
// a plane within which a point lies on it. Deterministic.
Background find_background_planes(const std::vector<Eigen::Vector3d>& points, double inlier_distance,
                                   const BackgroundPlaneOptions& options = {});

}  // namespace jointscan::segmentation
