// libFuzzer target: the object description reader (parse_object_description) on arbitrary
// text. Mesh files are looked up in a folder that does not exist, so only boxes build parts.
// It must return a valid object (unit axis, ordered range, finite vertices) or throw
// InputError; anything else is a crash. See docs/robustness.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "jointscan/core/errors.hpp"
#include "jointscan/simulation/articulated_object.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const jointscan::sim::ArticulatedObject o =
        jointscan::sim::parse_object_description(text, "fuzz.json", "/nonexistent-jointscan-fuzz-meshes");
    const auto& j = o.joint;
    if (!(std::abs(j.axis.norm() - 1.0) < 1e-9) || !(j.min_value <= j.max_value) || o.base.empty() ||
        o.moving.empty())
      __builtin_trap();
    for (const auto* part : {&o.base, &o.moving})
      for (const auto& v : part->vertices)
        if (!v.allFinite()) __builtin_trap();
    // The joint motion at the ends of its range is finite (what a scan plan would use).
    for (const double value : {j.min_value, j.max_value}) {
      const jointscan::RigidPose pose = jointscan::sim::moving_in_base(j, value);
      if (!pose.R.allFinite() || !pose.t.allFinite()) __builtin_trap();
    }
  } catch (const jointscan::InputError&) {
  }
  return 0;
}
