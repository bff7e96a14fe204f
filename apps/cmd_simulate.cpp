// jointscan simulate: synthetic range scans of an articulated object with exact ground truth.
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/errors.hpp"
#include "jointscan/simulation/scan_session.hpp"

namespace jointscan::apps {

int run_simulate(int argc, char** argv) {
  std::string object_spec = "builtin:pliers", mesh_dir, out_dir;
  int scans = 8, seed = 1, width = 640, height = 480;
  std::vector<double> angles;
  double noise = -1.0, noise_growth = 0.0, fov_deg = 45.0, distance = 0.0;
  double min_range = -1.0, max_range = -1.0, dropout = -1.0, outliers = -1.0, outlier_spread = -1.0;
  double mixed_pixels = 0.0, max_incidence_deg = -1.0;
  bool reposition = false, table = false, unorganized = false, ascii = false, poses_only = false;
  double reposition_deg = 30.0, reposition_tilt_deg = 0.0, reposition_shift = -1.0;
  double pose_noise_deg = 0.0, pose_noise = 0.0;

  cli::ArgParser args(
      "simulate [options] -o DIR",
      "Synthetic range scans of an articulated object (two rigid parts and a joint) taken by one\n"
      "fixed ray-casting range sensor at a list of joint values, with exact ground truth.\n"
      "Writes DIR/scan_NN.ply (binary PLY: x y z, `label` per point, range grid), DIR/poses.txt\n"
      "(pose of the moving part seen from the base, `x y z qx qy qz qw`, readable by `jointscan\n"
      "estimate`) and DIR/ground_truth.json. Lengths are in the object's own units; defaults\n"
      "marked * are derived from the object's size (its swept bounding-sphere diameter D).");
  args.option("--object", "SPEC",
              "builtin:pliers (mm, 30 deg), builtin:laptop (m), builtin:cabinet (m), or an object "
              "description FILE.json (default builtin:pliers)",
              &object_spec);
  args.option("--mesh-dir", "DIR", "folder that relative mesh paths in FILE.json start from (default: the "
              "description's folder)", &mesh_dir);
  args.option("-o", "DIR", "output folder (created if needed; required)", &out_dir);
  args.option("--scans", "N", "number of scans, joint values spread evenly over the object's scan range "
              "(default 8; ignored with --angles)", &scans);
  args.option("--angles", "LIST", "joint values of the scans, comma-separated: degrees for revolute joints, "
              "object units for prismatic ones; the first scan is the reference", &angles);
  args.option("--noise", "SIGMA", "standard deviation of the range noise along each ray at distance "
              "--distance (* default 0.001 D; 0 = noise-free)", &noise);
  args.option("--noise-growth", "EXP", "noise grows as (range / distance)^EXP (default 0 = constant; "
              "2 for a triangulation scanner)", &noise_growth);
  args.option("--seed", "S", "random seed: same seed, same scans (default 1)", &seed);
  args.option("--width", "PX", "image columns (default 640)", &width);
  args.option("--height", "PX", "image rows (default 480)", &height);
  args.option("--fov-deg", "DEG", "horizontal field of view of the pinhole sensor (default 45)", &fov_deg);
  args.option("--distance", "L", "sensor distance from the object's centre (* default: the object "
              "fills the smaller field of view)", &distance);
  args.option("--min-range", "L", "no returns nearer than this (* default 0.25 x distance)", &min_range);
  args.option("--max-range", "L", "no returns farther than this (* default 4 x distance)", &max_range);
  args.option("--dropout", "P", "probability that a surface return is missing (default 0.01)", &dropout);
  args.option("--max-incidence-deg", "DEG", "no return where a ray meets the surface more obliquely "
              "(default 80)", &max_incidence_deg);
  args.option("--outliers", "P", "probability that a return is a random outlier (label 4) (default 0.002)",
              &outliers);
  args.option("--outlier-spread", "L", "outliers lie within +-L of the true range along the ray "
              "(* default 0.05 D)", &outlier_spread);
  args.option("--mixed-pixels", "P", "probability that a pixel on a depth edge returns a range between "
              "the two surfaces (label 4) (default 0)", &mixed_pixels);
  args.flag("--table", "put a support plane (label 3) under the object", &table);
  args.flag("--reposition", "move the whole object between scans (scan 0 stays put), as when it is "
            "put back on the table", &reposition);
  args.option("--reposition-deg", "DEG", "with --reposition: yaw about the up direction, uniform in "
              "+-DEG (default 30)", &reposition_deg);
  args.option("--reposition-tilt-deg", "DEG", "with --reposition: tilt, uniform in +-DEG (default 0)",
              &reposition_tilt_deg);
  args.option("--reposition-shift", "L", "with --reposition: horizontal shift up to L (* default 0.1 D)",
              &reposition_shift);
  args.flag("--unorganized", "write plain point lists without the range grid", &unorganized);
  args.flag("--ascii", "write ASCII PLY instead of binary", &ascii);
  args.option("--pose-noise-deg", "DEG", "poses.txt: rotate each pose by an angle uniform in [0, DEG] about "
              "a random axis (default 0)", &pose_noise_deg);
  args.option("--pose-noise", "L", "poses.txt: shift each pose by a length uniform in [0, L] (default 0)",
              &pose_noise);
  args.flag("--poses-only", "write only poses.txt and ground_truth.json, no scans", &poses_only);
  args.epilog(
      "Labels (`label` vertex property): 0 base part, 1 moving part, 3 support plane,\n"
      "4 outlier or mixed pixel. The reference scan is scan_00.ply; ground_truth.json holds the\n"
      "joint axis in its frame (axis_dir, axis_point nearest to the moving part's centroid), the\n"
      "joint in the base part's frame (axis_base, center_base), and per scan the joint angle\n"
      "relative to the reference and the true part poses (pose_base, pose_moving: part model\n"
      "frame -> scan frame, 4x4). Scans are in the sensor frame (x right, y down, z forward).\n"
      "The object description format (parts, meshes, transforms, joint) is in simulation/README.md.\n\n"
      "example: jointscan simulate --object builtin:cabinet --angles 0,15,30,45,60,75,90 \\\n"
      "           --reposition --seed 7 -o cabinet_scans");
  if (!args.parse(argc, argv)) return 0;

  if (out_dir.empty()) throw UsageError("missing -o DIR (see --help)");
  if (angles.empty() && scans < 1) throw UsageError("--scans must be at least 1");
  if (width < 1 || height < 1 || width * static_cast<long>(height) > 100'000'000L)
    throw UsageError("--width and --height must be positive (and the image at most 1e8 pixels)");
  if (!(fov_deg > 0.0 && fov_deg < 180.0)) throw UsageError("--fov-deg must lie in (0, 180)");
  auto probability = [](double p, const char* name) {
    if (p != -1.0 && !(p >= 0.0 && p <= 1.0)) throw UsageError(std::string(name) + " must lie in [0, 1]");
  };
  probability(dropout, "--dropout");
  probability(outliers, "--outliers");
  probability(mixed_pixels, "--mixed-pixels");
  if (!(pose_noise_deg >= 0.0 && pose_noise >= 0.0)) throw UsageError("pose noise must not be negative");
  if (noise != -1.0 && !(noise >= 0.0 && std::isfinite(noise))) throw UsageError("--noise must be >= 0");
  if (!(distance >= 0.0 && std::isfinite(distance))) throw UsageError("--distance must be positive");

  const sim::ArticulatedObject object = sim::load_object(object_spec, mesh_dir);
  sim::ScanPlan plan;
  plan.seed = static_cast<std::uint64_t>(seed);
  plan.table = table;
  plan.reposition = reposition;
  plan.reposition_yaw_deg = reposition_deg;
  plan.reposition_tilt_deg = reposition_tilt_deg;
  if (angles.empty()) {
    plan.joint_values = sim::default_joint_values(object, scans);
  } else {
    for (double a : angles) plan.joint_values.push_back(sim::joint_value_from_user(object.joint, a));
  }
  const double diameter = 2.0 * sim::swept_extent(object, plan.joint_values).radius;
  plan.reposition_shift = reposition_shift >= 0.0 ? reposition_shift : 0.1 * diameter;

  sim::PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.horizontal_fov_deg = fov_deg;
  sim::SensorSetup setup = sim::default_sensor_setup(object, plan, camera, distance);
  sim::RangeErrorModel& errors = setup.sensor.errors;
  if (noise >= 0.0) errors.sigma = noise;
  errors.growth_exponent = noise_growth;
  if (min_range >= 0.0) setup.sensor.min_range = min_range;
  if (max_range >= 0.0) setup.sensor.max_range = max_range;
  if (!(setup.sensor.min_range < setup.sensor.max_range)) throw UsageError("--min-range must be below --max-range");
  if (dropout >= 0.0) errors.dropout = dropout;
  if (outliers >= 0.0) errors.outlier_fraction = outliers;
  if (outlier_spread >= 0.0) errors.outlier_spread = outlier_spread;
  if (max_incidence_deg >= 0.0) errors.max_incidence_deg = max_incidence_deg;
  errors.mixed_pixel_fraction = mixed_pixels;

  const sim::ScanSession session = sim::simulate_session(object, setup, plan, !poses_only, !unorganized);
  sim::SessionOutput output;
  output.dir = out_dir;
  output.encoding = ascii ? PlyEncoding::ascii : PlyEncoding::binary_little_endian;
  output.pose_noise_deg = pose_noise_deg;
  output.pose_noise_translation = pose_noise;
  sim::write_session(session, object, setup, plan, output);

  for (std::size_t i = 0; i < session.scans.size() && !poses_only; ++i) {
    const std::size_t points = session.scans[i].cloud.size();
    std::cerr << sim::scan_file_name(static_cast<int>(i), static_cast<int>(session.scans.size())) << ": "
              << points << " points"
              << (points < 100 ? " (warning: almost empty; is the object outside the view or range limits?)" : "")
              << "\n";
  }
  std::cout << "wrote " << (poses_only ? 0 : session.scans.size()) << " scans of '" << object.name << "' ("
            << object.units << ") to " << out_dir << "\n";
  return 0;
}

}  // namespace jointscan::apps
