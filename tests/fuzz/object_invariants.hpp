#pragma once
// What every articulated object a reader returns must satisfy, for the fuzz targets of the
// object description and URDF readers: a unit axis, an ordered range holding the scan range,
// two non-empty parts with finite vertices, and a finite joint motion at the range ends (what a
// scan plan uses). A broken one traps (a crash for libFuzzer).
#include <cmath>

#include "jointscan/simulation/articulated_object.hpp"

namespace jointscan::fuzz {

inline void check_object(const sim::ArticulatedObject& o) {
  const auto& j = o.joint;
  if (!(std::abs(j.axis.norm() - 1.0) < 1e-9) || !(j.min_value <= j.max_value) || o.base.empty() ||
      o.moving.empty() || !(o.scan_min >= j.min_value && o.scan_max <= j.max_value))
    __builtin_trap();
  for (const auto* part : {&o.base, &o.moving})
    for (const auto& v : part->vertices)
      if (!v.allFinite()) __builtin_trap();
  for (const double value : {j.min_value, j.max_value}) {
    const RigidPose pose = sim::moving_in_base(j, value);
    if (!pose.R.allFinite() || !pose.t.allFinite()) __builtin_trap();
  }
}

}  // namespace jointscan::fuzz
