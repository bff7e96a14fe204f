// libFuzzer target: the URDF reader (parse_urdf_object, urdfdom underneath) on arbitrary text,
// with the only movable joint as the moving one. Relative and package:// meshes are looked up
// in a folder that does not exist, so boxes, cylinders and spheres build the parts. It must
// return a valid object (object_invariants.hpp) or throw InputError; anything else is a crash.
// See docs/robustness.md.
#include <console_bridge/console.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "jointscan/core/errors.hpp"
#include "jointscan/simulation/urdf_object.hpp"
#include "object_invariants.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);  // urdfdom's messages per input
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    jointscan::fuzz::check_object(jointscan::sim::parse_urdf_object(
        text, "fuzz.urdf", "/nonexistent-jointscan-fuzz-urdf", jointscan::sim::UrdfSelection{}));
  } catch (const jointscan::InputError&) {
  }
  return 0;
}
