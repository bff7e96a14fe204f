// libFuzzer target: the PLY reader (parse_ply) on arbitrary bytes, with and without
// vertices_only. It must return a consistent cloud or throw InputError; anything else (another
// exception, a sanitizer report, a broken invariant) is a crash. See docs/robustness.md.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/ply.hpp"

namespace {

// Every attribute is empty or one per point; faces and grid cells index existing points.
void check_consistent(const jointscan::PointCloud& c) {
  const std::size_t n = c.points.size();
  auto sized = [n](std::size_t m) { return m == 0 || m == n; };
  if (!sized(c.normals.size()) || !sized(c.colors.size()) || !sized(c.confidence.size()) ||
      !sized(c.labels.size()))
    __builtin_trap();
  for (const auto& f : c.faces)
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || static_cast<std::size_t>(f[k]) >= n) __builtin_trap();
  for (const std::int32_t cell : c.grid)
    if (cell < -1 || (cell >= 0 && static_cast<std::size_t>(cell) >= n)) __builtin_trap();
  for (const auto& p : c.points)
    if (!p.allFinite()) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  for (const bool vertices_only : {false, true}) {
    jointscan::PlyReadOptions options;
    options.vertices_only = vertices_only;
    try {
      check_consistent(jointscan::parse_ply(bytes, "fuzz.ply", nullptr, options));
    } catch (const jointscan::InputError&) {
    }
  }
  return 0;
}
