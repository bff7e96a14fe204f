// libFuzzer target: the object description reader (parse_object_description) on arbitrary
// text. Mesh files are looked up in a folder that does not exist, so only boxes build parts.
// It must return a valid object (object_invariants.hpp) or throw InputError; anything else is
// a crash. See docs/robustness.md.
#include <cstddef>
#include <cstdint>
#include <string>

#include "jointscan/core/errors.hpp"
#include "jointscan/simulation/articulated_object.hpp"
#include "object_invariants.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    jointscan::fuzz::check_object(
        jointscan::sim::parse_object_description(text, "fuzz.json", "/nonexistent-jointscan-fuzz-meshes"));
  } catch (const jointscan::InputError&) {
  }
  return 0;
}
