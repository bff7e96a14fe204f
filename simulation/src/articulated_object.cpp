#include "jointscan/simulation/articulated_object.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/input_file.hpp"

namespace jointscan::sim {

namespace {

using nlohmann::json;

constexpr double kDeg = M_PI / 180.0;

// Thrown inside the JSON reader; turned into an InputError naming the file.
struct DescriptionError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Limits of what a description may hold (docs/robustness.md). Coordinates and lengths stay
// below kMaxInputMagnitude (input_file.hpp), as the ray caster's quadratic terms need.
// Descriptions nest a few levels; a deeper document is rejected while it is parsed, before
// anything recurses over it.
constexpr int kMaxNesting = 64;
constexpr std::uintmax_t kMaxDescriptionBytes = std::uintmax_t{16} << 20;

void check_magnitude(double v, const std::string& key) {
  if (!(std::abs(v) < kMaxInputMagnitude)) {
    std::ostringstream os;
    os << "'" << key << "' value " << v << " is " << (std::isfinite(v) ? "too large" : "not finite")
       << " (magnitudes must stay below " << kMaxInputMagnitude << ")";
    throw DescriptionError(os.str());
  }
}

Eigen::Vector3d vec3(const json& j, const std::string& key) {
  if (!j.is_array() || j.size() != 3) throw DescriptionError("'" + key + "' must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) throw DescriptionError("'" + key + "' must be an array of 3 numbers");
    v[i] = j[i].get<double>();
    check_magnitude(v[i], key);
  }
  return v;
}

double number(const json& j, const std::string& key) {
  if (!j.is_number()) throw DescriptionError("'" + key + "' must be a number");
  return j.get<double>();
}

const json& required(const json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw DescriptionError(where + " needs '" + key + "'");
  return j.at(key);
}

// A transform is a list of steps applied to the mesh in order:
// {"rotate_deg": a, "axis": [x,y,z]}, {"rotate_rad": a, "axis": [..]}, {"translate": [..]},
// or {"matrix": 4x4 row-major, rigid}.
RigidPose parse_transform(const json& steps) {
  if (!steps.is_array()) throw DescriptionError("'transform' must be a list of steps");
  RigidPose total;
  for (const auto& step : steps) {
    RigidPose s;
    if (step.contains("rotate_deg") || step.contains("rotate_rad")) {
      const double angle = step.contains("rotate_deg") ? number(step["rotate_deg"], "rotate_deg") * kDeg
                                                       : number(step["rotate_rad"], "rotate_rad");
      const Eigen::Vector3d axis = vec3(required(step, "axis", "a rotate step"), "axis");
      if (axis.norm() == 0.0) throw DescriptionError("rotate step has a zero-length axis");
      s.R = rotation_about(axis.normalized(), angle);
    } else if (step.contains("translate")) {
      s.t = vec3(step["translate"], "translate");
    } else if (step.contains("matrix")) {
      const json& m = step["matrix"];
      if (!m.is_array() || m.size() != 4) throw DescriptionError("'matrix' must be 4x4");
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        if (!m[r].is_array() || m[r].size() != 4) throw DescriptionError("'matrix' must be 4x4");
        for (int c = 0; c < 4; ++c) {
          M(r, c) = number(m[r][c], "matrix");
          check_magnitude(M(r, c), "matrix");
        }
      }
      s.R = M.topLeftCorner<3, 3>();
      s.t = M.topRightCorner<3, 1>();
      if ((s.R * s.R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || s.R.determinant() < 0)
        throw DescriptionError("'matrix' is not a rigid transform (rotation part not orthonormal)");
    } else {
      std::string shown = step.dump();
      if (shown.size() > 80) shown = shown.substr(0, 77) + "...";
      throw DescriptionError("unknown transform step " + shown +
                             " (expected rotate_deg, rotate_rad, translate or matrix)");
    }
    total = RigidPose{s.R * total.R, s.R * total.t + s.t};
  }
  return total;
}

// A part: {"meshes": [{"file": "a.stl" | "box": {"min": [..], "max": [..]}, "transform": [..]}]}
TriangleMesh parse_part(const json& part, const std::string& role, const std::filesystem::path& mesh_dir) {
  const json& meshes = required(part, "meshes", "part '" + role + "'");
  if (!meshes.is_array() || meshes.empty()) throw DescriptionError("part '" + role + "' has no meshes");
  TriangleMesh out;
  for (const auto& entry : meshes) {
    TriangleMesh mesh;
    if (entry.contains("file")) {
      if (!entry["file"].is_string()) throw DescriptionError("'file' must be a string");
      std::filesystem::path file = entry["file"].get<std::string>();
      if (file.is_relative()) file = mesh_dir / file;
      mesh = load_mesh(file.string());
    } else if (entry.contains("box")) {
      const Eigen::Vector3d lo = vec3(required(entry["box"], "min", "box"), "min");
      const Eigen::Vector3d hi = vec3(required(entry["box"], "max", "box"), "max");
      if (!(hi.array() > lo.array()).all()) throw DescriptionError("box max must exceed min");
      mesh = make_box(lo, hi);
    } else {
      throw DescriptionError("a mesh of part '" + role + "' needs 'file' or 'box'");
    }
    if (entry.contains("transform")) mesh = transformed(mesh, parse_transform(entry["transform"]));
    append(out, mesh);
  }
  return out;
}

std::pair<double, double> parse_range(const json& joint, JointType type) {
  const char* key = type == JointType::prismatic ? "range"
                    : joint.contains("range_rad")  ? "range_rad"
                                                   : "range_deg";
  const json& r = required(joint, key, "joint");
  if (!r.is_array() || r.size() != 2) throw DescriptionError(std::string("'") + key + "' must be [min, max]");
  const double scale = std::string(key) == "range_deg" ? kDeg : 1.0;
  const double lo = number(r[0], key), hi = number(r[1], key);
  check_magnitude(lo, key);
  check_magnitude(hi, key);
  return {lo * scale, hi * scale};
}

}  // namespace

RigidPose moving_in_base(const Joint& joint, double value) {
  RigidPose pose;
  if (joint.type == JointType::revolute) {
    pose.R = rotation_about(joint.axis, value);
    pose.t = joint.point - pose.R * joint.point;
  } else {
    pose.t = value * joint.axis;
  }
  return pose;
}

double metres_per_unit(const std::string& units) {
  using Names = std::vector<std::string>;
  for (const auto& [names, scale] : {std::pair<Names, double>{{"m", "metre", "metres", "meter", "meters"}, 1.0},
                                     {{"cm", "centimetre", "centimetres", "centimeter", "centimeters"}, 0.01},
                                     {{"mm", "millimetre", "millimetres", "millimeter", "millimeters"}, 0.001}})
    for (const auto& name : names)
      if (units == name) return scale;
  return 0.0;
}

void validate_object(ArticulatedObject& object, const std::string& source) {
  if (object.base.empty()) throw InputError(located(source, 0, "the base part has no triangles"));
  if (object.moving.empty()) throw InputError(located(source, 0, "the moving part has no triangles"));
  for (const TriangleMesh* part : {&object.base, &object.moving})
    for (const Eigen::Vector3d& v : part->vertices)
      if (!(v.cwiseAbs().maxCoeff() < kMaxInputMagnitude))
        throw InputError(located(source, 0, "a mesh vertex coordinate is too large or not finite (magnitudes must stay below 1e150)"));
  Joint& j = object.joint;
  const double norm = j.axis.norm();
  if (!(norm > 1e-12) || !j.axis.allFinite()) throw InputError(located(source, 0, "the joint axis has zero length"));
  j.axis /= norm;
  if (!j.point.allFinite()) throw InputError(located(source, 0, "the joint point is not finite"));
  if (!(j.min_value <= j.max_value)) throw InputError(located(source, 0, "the joint range is empty (min > max)"));
  if (!(object.scan_min >= j.min_value && object.scan_max <= j.max_value && object.scan_min <= object.scan_max))
    throw InputError(located(source, 0, "the scan range lies outside the joint range"));
  if (!(object.view_direction.norm() > 0) || !(object.up.norm() > 0))
    throw InputError(located(source, 0, "view direction and up must be non-zero"));
  object.view_direction.normalize();
  object.up.normalize();
}

double joint_value_to_user(const Joint& joint, double value) {
  return joint.type == JointType::revolute ? value / kDeg : value;
}
double joint_value_from_user(const Joint& joint, double user_value) {
  return joint.type == JointType::revolute ? user_value * kDeg : user_value;
}

void check_joint_value(const ArticulatedObject& object, double value) {
  const Joint& j = object.joint;
  const double tolerance = 1e-9 * std::max(1.0, std::abs(j.max_value - j.min_value));
  if (value < j.min_value - tolerance || value > j.max_value + tolerance) {
    std::ostringstream os;
    const std::string unit = j.type == JointType::revolute ? " deg" : " " + object.units;
    os << "joint value " << joint_value_to_user(j, value) << unit << " is outside the range ["
       << joint_value_to_user(j, j.min_value) << ", " << joint_value_to_user(j, j.max_value) << "]"
       << unit << " of object '" << object.name << "'";
    throw InputError(os.str());
  }
}

namespace {

ArticulatedObject parse_description(const std::string& text, const std::string& path, const std::string& mesh_dir) {
  json doc;
  try {
    // The callback sees every value as it is parsed (the parser itself does not recurse).
    doc = json::parse(text, [](int depth, json::parse_event_t, json&) {
      if (depth >= kMaxNesting)  // depth counts from 0 at the top level
        throw DescriptionError("nested deeper than " + std::to_string(kMaxNesting) + " levels");
      return true;
    });
  } catch (const DescriptionError& e) {
    throw InputError(located(path, 0, e.what()));
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e400
    throw InputError(located(path, 0, std::string("malformed JSON: ") + e.what()));
  }
  const std::filesystem::path dir(mesh_dir);
  ArticulatedObject object;
  try {
    if (!doc.is_object()) throw DescriptionError("the description must be a JSON object");
    object.name = doc.value("name", std::filesystem::path(path).stem().string());
    object.units = doc.value("units", "");
    object.base = parse_part(required(doc, "base", "the description"), "base", dir);
    object.moving = parse_part(required(doc, "moving", "the description"), "moving", dir);
    const json& joint = required(doc, "joint", "the description");
    const std::string type = required(joint, "type", "joint").get<std::string>();
    if (type == "revolute") object.joint.type = JointType::revolute;
    else if (type == "prismatic") object.joint.type = JointType::prismatic;
    else throw DescriptionError("unknown joint type '" + type + "' (revolute or prismatic)");
    object.joint.axis = vec3(required(joint, "axis", "joint"), "axis");
    object.joint.point = joint.contains("point") ? vec3(joint["point"], "point") : Eigen::Vector3d::Zero();
    std::tie(object.joint.min_value, object.joint.max_value) = parse_range(joint, object.joint.type);
    object.scan_min = object.joint.min_value;
    object.scan_max = object.joint.max_value;
    if (doc.contains("scan_range")) {
      json scan = doc["scan_range"];
      if (!scan.is_array() || scan.size() != 2) throw DescriptionError("'scan_range' must be [min, max]");
      for (const json& value : scan) check_magnitude(number(value, "scan_range"), "scan_range");
      object.scan_min = joint_value_from_user(object.joint, number(scan[0], "scan_range"));
      object.scan_max = joint_value_from_user(object.joint, number(scan[1], "scan_range"));
    }
    if (doc.contains("view")) {
      const json& view = doc["view"];
      if (view.contains("direction")) object.view_direction = vec3(view["direction"], "view.direction");
      if (view.contains("up")) object.up = vec3(view["up"], "view.up");
    }
  } catch (const DescriptionError& e) {
    throw InputError(located(path, 0, e.what()));
  } catch (const json::exception& e) {
    throw InputError(located(path, 0, std::string("invalid description: ") + e.what()));
  }
  validate_object(object, path);
  return object;
}

}  // namespace

ArticulatedObject load_object_description(const std::string& path, const std::string& mesh_dir) {
  const std::string text = read_input_text(path, "an object description", kMaxDescriptionBytes);
  const std::filesystem::path dir =
      mesh_dir.empty() ? std::filesystem::path(path).parent_path() : std::filesystem::path(mesh_dir);
  return parse_object_description(text, path, dir.string());
}

ArticulatedObject parse_object_description(const std::string& text, const std::string& source,
                                           const std::string& mesh_dir) {
  return read_with_memory_errors_as_input_errors(source, [&] { return parse_description(text, source, mesh_dir); });
}

ArticulatedObject load_object(const std::string& spec, const std::string& mesh_dir) {
  const std::string prefix = "builtin:";
  if (spec.rfind(prefix, 0) == 0) return builtin_object(spec.substr(prefix.size()));
  return load_object_description(spec, mesh_dir);
}


}  // namespace jointscan::sim
