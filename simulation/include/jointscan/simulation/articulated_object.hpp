#pragma once
// An articulated test object: two rigid parts (base and moving) joined by one joint, with the
// exact joint parameters. Everything is expressed in the base part's model frame, in the
// object's own length units; the moving part's mesh is given at joint value 0, so its model
// frame coincides with the base frame there.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "jointscan/core/rotation.hpp"
#include "jointscan/simulation/triangle_mesh.hpp"

namespace jointscan::sim {

enum class JointType { revolute, prismatic };

struct Joint {
  JointType type = JointType::revolute;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();   // unit direction, base frame
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // a point on the axis, base frame
  double min_value = 0.0, max_value = 0.0;           // radians (revolute) or length (prismatic)
};

// Pose of the moving part's model frame in the base frame at joint value `value`:
// revolute p -> R(axis, value) (p - point) + point; prismatic p -> p + value * axis.
RigidPose moving_in_base(const Joint& joint, double value);

struct ArticulatedObject {
  std::string name;
  std::string units;                 // "mm", "cm", "m" or free text: lengths are never converted
  TriangleMesh base, moving;         // base frame; moving part at joint value 0
  Joint joint;
  // Default scan set-up, base frame: direction from the object towards the sensor, and the
  // up direction (normal of the support plane the object rests on).
  Eigen::Vector3d view_direction = Eigen::Vector3d(0.5, -1.0, 0.8).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double scan_min = 0.0, scan_max = 0.0;  // joint values a default scan plan spreads over
};

// Metres per object unit for "m", "cm", "mm" (also "metre(s)", "meter(s)", ...); 0 for any
// other text. Sensor models with metric device figures need it.
double metres_per_unit(const std::string& units);

// "builtin:NAME" (see builtin_object_names()) or the path of a JSON description (see
// load_object_description). Throws InputError for an unknown builtin or a bad description.
ArticulatedObject load_object(const std::string& spec, const std::string& mesh_dir = "");

// Procedural objects with exact joints: pliers (mm, 30 deg), laptop (m), cabinet (m).
ArticulatedObject builtin_object(const std::string& name);
std::vector<std::string> builtin_object_names();

// Reads a JSON description (format in simulation/README.md). Relative mesh paths are taken
// from `mesh_dir`, or from the description's own folder when `mesh_dir` is empty. Throws
// InputError naming the file and the problem (malformed JSON, missing mesh, zero axis, ...).
// Only a regular file of at most 16 MiB is read; limits in docs/robustness.md.
ArticulatedObject load_object_description(const std::string& path, const std::string& mesh_dir = "");

// The same for a description's text; `source` names it in messages, relative mesh paths are
// taken from `mesh_dir`. Throws only InputError.
ArticulatedObject parse_object_description(const std::string& text, const std::string& source,
                                           const std::string& mesh_dir);

// Checks the invariants every object must satisfy (non-empty parts, unit axis, ordered range);
// throws InputError naming `source` otherwise. Normalizes the axis.
void validate_object(ArticulatedObject& object, const std::string& source);

// Throws InputError when `value` lies outside the joint's range (with a small tolerance).
void check_joint_value(const ArticulatedObject& object, double value);

// A joint value in the user-facing unit: degrees for revolute joints, length otherwise.
double joint_value_to_user(const Joint& joint, double value);
double joint_value_from_user(const Joint& joint, double user_value);

}  // namespace jointscan::sim
