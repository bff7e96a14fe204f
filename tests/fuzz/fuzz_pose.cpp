// libFuzzer target: the pose reader (parse_pose_text) on arbitrary text, in every format. It
// must return rigid poses (orthonormal R, finite t) or throw InputError; anything else is a
// crash. See docs/robustness.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "jointscan/core/errors.hpp"
#include "jointscan/estimation/pose_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  using jointscan::PoseFormat;
  for (const PoseFormat format : {PoseFormat::automatic, PoseFormat::xyzq, PoseFormat::tum, PoseFormat::csv}) {
    std::istringstream in(text);
    try {
      const jointscan::PoseFile f = jointscan::parse_pose_text(in, "fuzz.txt", format);
      if (f.poses.empty() || f.poses.size() != f.lines.size()) __builtin_trap();
      for (const auto& p : f.poses)
        if (!p.t.allFinite() || !((p.R * p.R.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-9) ||
            !(std::abs(p.R.determinant() - 1.0) < 1e-9))
          __builtin_trap();
    } catch (const jointscan::InputError&) {
    }
  }
  return 0;
}
