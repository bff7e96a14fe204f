// libFuzzer target: the report.json reader of `jointscan export` (parse_report) on arbitrary
// text, then poses.csv made from what it read. It must return a report whose numbers are
// finite, with a unit axis (when it has one), rigid scan poses and at least one scan, or throw
// InputError; anything else is a crash. See docs/robustness.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "jointscan/core/errors.hpp"
#include "jointscan/pipeline/report.hpp"

namespace {

bool rigid(const Eigen::Isometry3d& T) {
  return T.matrix().allFinite() && (T.linear().transpose() * T.linear()).isIdentity(1e-6);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const jointscan::pipeline::Report r = jointscan::pipeline::parse_report(text, "report.json", JOINTSCAN_VERSION);
    const auto& j = r.joint;
    if (r.scan_reports.empty() || !jointscan::pipeline::metres_per_unit(r.units)) __builtin_trap();
    if (j.has_axis && (!(std::abs(j.axis.norm() - 1.0) < 1e-6) || !j.point.allFinite())) __builtin_trap();
    for (const auto& s : r.scan_reports) {
      if (!rigid(s.pose_base) || !rigid(s.pose_moving) || !std::isfinite(s.joint_angle_deg)) __builtin_trap();
      // What poses.csv and the robot models compute from the poses.
      if (!rigid(s.pose_base.inverse() * s.pose_moving)) __builtin_trap();
    }
    (void)jointscan::pipeline::poses_csv(r);
  } catch (const jointscan::InputError&) {
  }
  return 0;
}
