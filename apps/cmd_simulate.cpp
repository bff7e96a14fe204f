// jointscan simulate: synthetic range scans of an articulated object with exact ground truth.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "jointscan/core/errors.hpp"
#include "jointscan/simulation/real_scan_session.hpp"
#include "jointscan/simulation/scan_session.hpp"
#include "jointscan/simulation/urdf_object.hpp"

namespace jointscan::apps {

namespace {

// `simulate --from-scans`: see the options' help.
int run_from_scans(const std::string& dir, const std::string& conf, const std::string& files,
                   const std::string& cut, const std::vector<double>& hinge, const std::vector<double>& slide,
                   const std::string& units, const std::vector<double>& angles, const std::string& out_dir,
                   bool ascii, bool unorganized) {
  if (conf.empty()) throw UsageError("--from-scans needs --poses FILE");
  if (cut.empty()) throw UsageError("--from-scans needs --cut");
  if (hinge.empty() == slide.empty()) throw UsageError("--from-scans needs one of --hinge and --slide");
  if (!hinge.empty() && hinge.size() != 6) throw UsageError("--hinge needs six numbers PX,PY,PZ,DX,DY,DZ");
  if (!slide.empty() && slide.size() != 3) throw UsageError("--slide needs three numbers DX,DY,DZ");
  if (!slide.empty() && angles.empty()) throw UsageError("--slide needs --angles (lengths, one per scan)");
  sim::RealScanPlan plan;
  plan.units = units;
  plan.name = "from-scans:" + std::filesystem::path(conf).filename().string();
  plan.cut = sim::parse_part_cut(cut);
  std::vector<sim::RegisteredScan> all = sim::read_stanford_conf(conf, dir);
  if (files.empty()) {
    plan.scans = all;
  } else {
    std::stringstream list(files);
    for (std::string name; std::getline(list, name, ',');) {
      const auto it = std::find_if(all.begin(), all.end(), [&](const sim::RegisteredScan& s) {
        return std::filesystem::path(s.file).filename() == name;
      });
      if (it == all.end()) throw UsageError("--scan-files: '" + name + "' is not listed in " + conf);
      plan.scans.push_back(*it);
    }
  }
  sim::Joint& joint = plan.joint;
  joint.type = hinge.empty() ? sim::JointType::prismatic : sim::JointType::revolute;
  const std::vector<double>& axis_numbers = hinge.empty() ? slide : hinge;
  joint.axis = Eigen::Vector3d(axis_numbers[axis_numbers.size() - 3], axis_numbers[axis_numbers.size() - 2],
                               axis_numbers.back());
  if (!(joint.axis.norm() > 0.0) || !joint.axis.allFinite()) throw UsageError("the joint direction is zero");
  joint.axis.normalize();
  if (!hinge.empty()) joint.point = Eigen::Vector3d(hinge[0], hinge[1], hinge[2]);
  if (angles.empty()) {
    for (std::size_t i = 0; i < plan.scans.size(); ++i)
      plan.joint_values.push_back(plan.scans.size() == 1 ? 0.0 : 30.0 * M_PI / 180.0 * i / (plan.scans.size() - 1));
  } else {
    if (angles.size() > plan.scans.size())
      throw UsageError("--angles has " + std::to_string(angles.size()) + " values for " +
                       std::to_string(plan.scans.size()) + " scans");
    plan.scans.resize(angles.size());
    for (double a : angles) plan.joint_values.push_back(sim::joint_value_from_user(joint, a));
  }
  joint.min_value = *std::min_element(plan.joint_values.begin(), plan.joint_values.end());
  joint.max_value = *std::max_element(plan.joint_values.begin(), plan.joint_values.end());
  sim::ScanSession session = sim::session_from_real_scans(plan);
  if (unorganized)
    for (auto& scan : session.scans) {
      scan.cloud.grid.clear();
      scan.cloud.grid_rows = scan.cloud.grid_cols = 0;
    }
  sim::SessionOutput output;
  output.dir = out_dir;
  output.encoding = ascii ? PlyEncoding::ascii : PlyEncoding::binary_little_endian;
  sim::write_real_scan_session(session, plan, output);
  for (std::size_t i = 0; i < session.scans.size(); ++i) {
    const auto& labels = session.scans[i].cloud.labels;
    std::cerr << sim::scan_file_name(static_cast<int>(i), static_cast<int>(session.scans.size())) << ": "
              << labels.size() << " points, " << std::count(labels.begin(), labels.end(), sim::kLabelMoving)
              << " moved (" << std::filesystem::path(plan.scans[i].file).filename().string() << ")\n";
  }
  std::cout << "wrote " << session.scans.size() << " scans of '" << plan.name << "' (" << units << ") to " << out_dir
            << "\n";
  return 0;
}

}  // namespace

int run_simulate(int argc, char** argv) {
  std::string object_spec = "builtin:pliers", mesh_dir, out_dir;
  int scans = 8, seed = 1, width = 640, height = 480;
  std::vector<double> angles;
  double noise = -1.0, noise_growth = 0.0, fov_deg = 45.0, distance = 0.0;
  double min_range = -1.0, max_range = -1.0, dropout = -1.0, outliers = -1.0, outlier_spread = -1.0;
  double mixed_pixels = -1.0, max_incidence_deg = -1.0;
  std::string sensor_name = "laser";
  double depth_scale_error = -1.0, disparity_sigma = -1.0, disparity_step = -1.0, baseline = -1.0;
  double tof_noise = -1.0, tof_noise_proportional = -1.0, multipath_bias = -1.0;
  std::string urdf_joint, urdf_joint_values;
  std::vector<double> view_dir;
  std::string from_scans, poses_conf, cut_spec, scan_files, units = "m";
  std::vector<double> hinge, slide;
  bool reposition = false, table = false, unorganized = false, ascii = false, poses_only = false;
  bool floor = false, walls = false, handheld = false;
  double handheld_deg = 30.0;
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
              "builtin:pliers (mm, 30 deg), builtin:laptop (m), builtin:cabinet (m), an object "
              "description FILE.json, or a robot description FILE.urdf (m; see --joint) (default builtin:pliers)",
              &object_spec);
  args.option("--joint", "NAME", "FILE.urdf: the joint that moves (its child links are the moving part, all "
              "other links the base; default: the only movable joint)", &urdf_joint);
  args.option("--joint-values", "LIST", "FILE.urdf: values of the other joints, NAME=V,... (degrees for "
              "revolute, metres for prismatic; default 0; mimic joints follow their master, those of the "
              "moving joint stay at 0)", &urdf_joint_values);
  args.option("--view-dir", "X,Y,Z", "direction from the object towards the sensor in the object's frame "
              "(default: the object's own)", &view_dir);
  args.option("--mesh-dir", "DIR", "folder that relative mesh paths in FILE.json start from (default: the "
              "description's folder)", &mesh_dir);
  args.option("-o", "DIR", "output folder (created if needed; required)", &out_dir);
  args.option("--scans", "N", "number of scans, joint values spread evenly over the object's scan range "
              "(default 8; ignored with --angles)", &scans);
  args.option("--angles", "LIST", "joint values of the scans, comma-separated: degrees for revolute joints, "
              "object units for prismatic ones; the first scan is the reference", &angles);
  args.option("--sensor", "KIND",
              "laser (default: the model below), structured-light (Kinect v1 figures: depth from a "
              "disparity with 0.07 px noise quantised to 1/8 px over a 75 mm baseline at f = 580 px, so "
              "noise and step grow as z^2; 0.2% depth-scale error per scan; projector shadows; no "
              "return beyond 75 deg) or tof (Kinect v2 / Azure Kinect figures: noise 1 mm + 0.1% of the "
              "range, flying pixels, multipath bias up to 10 mm in concave corners, 0.1% scale error "
              "per scan). The metric figures need the object's units (m, cm or mm)", &sensor_name);
  args.option("--noise", "SIGMA", "laser: standard deviation of the range noise along each ray at distance "
              "--distance (* default 0.001 D; 0 = noise-free)", &noise);
  args.option("--noise-growth", "EXP", "laser: noise grows as (range / distance)^EXP (default 0 = constant; "
              "2 for a triangulation scanner)", &noise_growth);
  args.option("--depth-scale-error", "S", "structured-light, tof: each scan's depths are scaled by 1 + s, s "
              "Gaussian with deviation S (defaults 0.002, 0.001)", &depth_scale_error);
  args.option("--disparity-noise-px", "PX", "structured-light: disparity noise (default 0.07)", &disparity_sigma);
  args.option("--disparity-step-px", "PX", "structured-light: disparity quantisation step (default 0.125; "
              "0 = none)", &disparity_step);
  args.option("--baseline", "L", "structured-light: projector-camera baseline (default 0.075 m, given in the "
              "object's units)", &baseline);
  args.option("--tof-noise", "L", "tof: constant part of the range noise (default 0.001 m, in the object's units)",
              &tof_noise);
  args.option("--tof-noise-proportional", "F", "tof: part of the range noise proportional to the range "
              "(default 0.001)", &tof_noise_proportional);
  args.option("--multipath-bias", "L", "tof: largest multipath lengthening in a concave corner (default "
              "0.01 m, in the object's units; 0 = none)", &multipath_bias);
  args.option("--seed", "S", "random seed: same seed, same scans (default 1)", &seed);
  args.option("--width", "PX", "image columns (default 640, every sensor)", &width);
  args.option("--height", "PX", "image rows (default 480)", &height);
  args.option("--fov-deg", "DEG", "horizontal field of view of the pinhole sensor (default 45, every sensor; "
              "a Kinect v1's is 57, a Kinect v2's 70 at 512 x 424)", &fov_deg);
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
              "the two surfaces (label 4); tof: flying pixels on both sides of the edge (default 0; tof 0.5)",
              &mixed_pixels);
  args.flag("--table", "put a support plate (label 3) under the object", &table);
  args.flag("--floor", "put a floor (label 3) under the object, reaching past the sensor", &floor);
  args.flag("--walls", "put two walls (label 3) meeting in a corner behind the object, 1.5 bounding radii from "
            "its centre. Table, floor and walls stand still in the room: with the base, unless --reposition "
            "moves the object on them", &walls);
  args.flag("--handheld", "carry the sensor around the static scene between scans (scan 0 stays put): view "
            "turned about the up direction by up to +-DEG, elevation +-DEG/3, distance +-10%, roll +-5 deg",
            &handheld);
  args.option("--handheld-deg", "DEG", "with --handheld: DEG above (default 30)", &handheld_deg);
  args.flag("--reposition", "move the whole object between scans (scan 0 stays put), as when it is "
            "put back on the table", &reposition);
  args.option("--reposition-deg", "DEG", "with --reposition: yaw about the up direction, uniform in "
              "+-DEG (default 30)", &reposition_deg);
  args.option("--reposition-tilt-deg", "DEG", "with --reposition: tilt, uniform in +-DEG (default 0)",
              &reposition_tilt_deg);
  args.option("--reposition-shift", "L", "with --reposition: horizontal shift up to L (* default 0.1 D)",
              &reposition_shift);
  args.option("--from-scans", "DIR", "semi-real set instead of a simulation: real range scans from DIR, "
              "registered by --poses, a part cut off by --cut and moved about --hinge (or along --slide) "
              "by --angles (default: all scans, 0 to 30 deg); each scan stays in its own sensor frame",
              &from_scans);
  args.option("--poses", "FILE", "--from-scans: the scans' registration, Stanford .conf lines `bmesh FILE tx ty tz "
              "qx qy qz qw` (p_common = R(q)^T p + t), scans in the order listed", &poses_conf);
  args.option("--scan-files", "LIST", "--from-scans: use these files of --poses, in this order (default all)",
              &scan_files);
  args.option("--cut", "SPEC", "--from-scans: the moving part in the common frame, plane:PX,PY,PZ,NX,NY,NZ (the "
              "side the normal points to) or box:X0,Y0,Z0,X1,Y1,Z1", &cut_spec);
  args.option("--hinge", "PX,PY,PZ,DX,DY,DZ", "--from-scans: revolute joint, a point and the direction of its "
              "axis in the common frame (--angles in degrees)", &hinge);
  args.option("--slide", "DX,DY,DZ", "--from-scans: prismatic joint along this direction (--angles are lengths)",
              &slide);
  args.option("--units", "TEXT", "--from-scans: the scans' length units (default m)", &units);
  args.flag("--unorganized", "write plain point lists without the range grid", &unorganized);
  args.flag("--ascii", "write ASCII PLY instead of binary", &ascii);
  args.option("--pose-noise-deg", "DEG", "poses.txt: rotate each pose by an angle uniform in [0, DEG] about "
              "a random axis (default 0)", &pose_noise_deg);
  args.option("--pose-noise", "L", "poses.txt: shift each pose by a length uniform in [0, L] (default 0)",
              &pose_noise);
  args.flag("--poses-only", "write only poses.txt and ground_truth.json, no scans", &poses_only);
  args.epilog(
      "Labels (`label` vertex property): 0 base part, 1 moving part, 3 background (table, floor, walls),\n"
      "4 outlier or mixed pixel. The reference scan is scan_00.ply; ground_truth.json holds the\n"
      "joint axis in its frame (axis_dir, axis_point nearest to the moving part's centroid), the\n"
      "joint in the base part's frame (axis_base, center_base), and per scan the joint angle\n"
      "relative to the reference and the true part poses (pose_base, pose_moving: part model\n"
      "frame -> scan frame, 4x4). Scans are in the sensor frame (x right, y down, z forward).\n"
      "The object description format (parts, meshes, transforms, joint) is in simulation/README.md.\n\n"
      "Sensor models, scenes, URDF objects and --from-scans sets: simulation/README.md.\n\n"
      "examples: jointscan simulate --object builtin:cabinet --angles 0,15,30,45,60,75,90 \\\n"
      "            --reposition --seed 7 -o cabinet_scans\n"
      "          jointscan simulate --object builtin:cabinet --sensor structured-light --floor --walls \\\n"
      "            --handheld -o cabinet_kinect\n"
      "          jointscan simulate --object sektion_cabinet_2.urdf --joint drawer_top_joint \\\n"
      "            --angles 0.1,0.15,0.2,0.25,0.3 --sensor tof -o drawer\n"
      "          jointscan simulate --from-scans bunny --poses bunny/bun.conf --cut plane:0,0.15,0,0,1,0 \\\n"
      "            --hinge -0.045,0.15,-0.02,0,0,1 -o bunny_ears");
  if (!args.parse(argc, argv)) return 0;

  if (out_dir.empty()) throw UsageError("missing -o DIR (see --help)");
  if (!from_scans.empty()) return run_from_scans(from_scans, poses_conf, scan_files, cut_spec, hinge, slide, units,
                                                 angles, out_dir, ascii, unorganized);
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
  const sim::SensorKind sensor_kind = sim::parse_sensor_kind(sensor_name);
  const bool laser = sensor_kind == sim::SensorKind::laser;
  if (!laser && (noise != -1.0 || noise_growth != 0.0))
    throw UsageError("--noise and --noise-growth set the laser model; --sensor " + sensor_name +
                     " has its own (see --help)");
  for (const auto& [value, name] : {std::pair{depth_scale_error, "--depth-scale-error"},
                                    {disparity_sigma, "--disparity-noise-px"}, {disparity_step, "--disparity-step-px"},
                                    {baseline, "--baseline"}, {tof_noise, "--tof-noise"},
                                    {tof_noise_proportional, "--tof-noise-proportional"},
                                    {multipath_bias, "--multipath-bias"}})
    if (value != -1.0 && !(value >= 0.0 && std::isfinite(value)))
      throw UsageError(std::string(name) + " must be >= 0");
  if (baseline == 0.0) throw UsageError("--baseline must be positive");

  const bool urdf = object_spec.size() > 5 && object_spec.substr(object_spec.size() - 5) == ".urdf";
  if (!urdf && !(urdf_joint.empty() && urdf_joint_values.empty()))
    throw UsageError("--joint and --joint-values apply to --object FILE.urdf only");
  sim::ArticulatedObject object;
  if (urdf) {
    sim::UrdfSelection selection;
    selection.moving_joint = urdf_joint;
    std::stringstream list(urdf_joint_values);
    for (std::string item; std::getline(list, item, ',');) {
      const auto eq = item.find('=');
      char* end = nullptr;
      const double value = eq == std::string::npos ? 0.0 : std::strtod(item.c_str() + eq + 1, &end);
      if (eq == std::string::npos || eq == 0 || end == item.c_str() + eq + 1 || *end != '\0' || !std::isfinite(value))
        throw UsageError("--joint-values: '" + item + "' is not NAME=VALUE");
      selection.joint_values[item.substr(0, eq)] = value;
    }
    object = sim::load_urdf_object(object_spec, selection);
  } else {
    object = sim::load_object(object_spec, mesh_dir);
  }
  if (!view_dir.empty()) {
    const Eigen::Vector3d v = view_dir.size() == 3 ? Eigen::Vector3d(view_dir[0], view_dir[1], view_dir[2])
                                                   : Eigen::Vector3d::Zero();
    if (!(v.norm() > 0.0) || !v.allFinite()) throw UsageError("--view-dir must be three numbers, not all zero");
    object.view_direction = v.normalized();
  }
  sim::ScanPlan plan;
  plan.seed = static_cast<std::uint64_t>(seed);
  plan.table = table;
  plan.floor = floor;
  plan.walls = walls;
  plan.handheld = handheld;
  plan.handheld_deg = handheld_deg;
  if (table && floor) throw UsageError("--table and --floor both put a plane under the object; choose one");
  if (!(handheld_deg >= 0.0 && handheld_deg <= 90.0)) throw UsageError("--handheld-deg must lie in [0, 90]");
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
  sim::SensorSetup setup = sim::default_sensor_setup(object, plan, camera, distance, sensor_kind);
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
  if (mixed_pixels >= 0.0) errors.mixed_pixel_fraction = mixed_pixels;
  if (depth_scale_error >= 0.0) errors.depth_scale_sigma = depth_scale_error;
  if (disparity_sigma >= 0.0) errors.triangulation.disparity_sigma_px = disparity_sigma;
  if (disparity_step >= 0.0) errors.triangulation.disparity_step_px = disparity_step;
  if (baseline > 0.0) errors.triangulation.baseline = baseline;
  if (tof_noise >= 0.0) errors.tof.sigma_constant = tof_noise;
  if (tof_noise_proportional >= 0.0) errors.tof.sigma_proportional = tof_noise_proportional;
  if (multipath_bias >= 0.0) errors.tof.multipath_bias = multipath_bias;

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
