#pragma once
// Background in a scan: large planes behind the object as the sensor sees it (a floor, the
// table the object stands on, a wall). They are not parts of the articulated object; whether
// one stays with the base or moves against it (the table an object was moved on) is decided
// later, from the part poses (docs/pipeline.md#background).
//
// A plane is background when, in the scan's own frame (the sensor at the origin):
//   - it holds at least kMinBackgroundFraction of the scan's points (RANSAC, largest first);
//   - the object is in front of it: at least kMinInFrontFraction of the points off it lie on
//     the sensor's side (an object's own face, seen from outside, has the object behind it);
//   - the object casts its shadow on it and it surrounds that shadow: at least
//     kMinShadowFraction of the points in front of it that are on no other such plane hit it,
//     along their sensor rays, inside its outline (the convex hull of its points), and the
//     outline reaches beyond the shadow's extent on at least kMinSidesBeyondShadow of its four
//     sides (along its principal directions) by kMinMarginBeyondShadow of that extent. A
//     floor, a table or a wall surrounds the object's shadow; a part of the object that other
//     parts stand on (a laptop's base under its screen) or a cabinet's back panel that its
//     shelf and door shadow does not. The object here is every point on no background plane:
//     a plane that fails the test counts as object in the others' (the laptop's screen is a
//     plane too, and its shadow falls beyond the base's outline).
// Every threshold is a fraction of points; the only length is the plane's inlier distance,
// which the caller derives from the scan's noise and spacing.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace jointscan::segmentation {

constexpr double kMinBackgroundFraction = 0.05;
constexpr double kMinInFrontFraction = 0.95;
constexpr double kMinShadowFraction = 0.5;
constexpr int kMinSidesBeyondShadow = 3;
constexpr double kMinMarginBeyondShadow = 0.1;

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
Background find_background_planes(const std::vector<Eigen::Vector3d>& points, double inlier_distance);

}  // namespace jointscan::segmentation
