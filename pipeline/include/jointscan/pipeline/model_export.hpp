#pragma once
// Robot models of a process result: URDF (ROS, PyBullet, Isaac, Drake) and MJCF (MuJoCo), two
// links `base` and `moving` joined by the estimated joint, in metres (docs/robot-models.md).
//
// - Geometry: the part meshes as binary STL copies (MuJoCo reads STL and OBJ, not PLY), in
//   metres in the reference scan's frame, referenced by paths relative to the model file; each
//   link's visual and collision origin places them.
// - Frames: the base link's frame is the reference scan's (or, with base_centroid, the same axes
//   at the base's centre of mass); the moving link's frame has the same axes at the report's
//   axis point. The joint's zero is the reference scan's pose.
// - Inertials: from the enclosed volume of the part mesh when it is closed (every edge shared
//   by two consistently oriented faces), else of its convex hull (a range-scan mesh is a
//   surface seen from the sensor, open in practice), at `density_kg_m3`.
// - Joint: revolute (URDF revolute, MJCF hinge), prismatic (prismatic, slide), rigid (fixed; in
//   MJCF the moving body has no joint). Helical: a revolute joint about the axis in both
//   formats; the translation along the axis (pitch x angle) is lost. Limits are the observed
//   joint range widened by kLimitMargin of it at each end.
#include <Eigen/Core>
#include <string>

#include "jointscan/io/point_cloud.hpp"
#include "jointscan/pipeline/report.hpp"

namespace jointscan::pipeline {

// The scans show where the part has been, not where it stops: limits reach this fraction of
// the observed range beyond its ends.
constexpr double kLimitMargin = 0.1;

enum class ModelFrame { reference, base_centroid };

struct ModelOptions {
  ModelFrame frame = ModelFrame::reference;
  double density_kg_m3 = 1000.0;  // water; neither mass nor material is measured by scans
};

// Where the models go. The STL copies are always written to `mesh_dir` (as part_base.stl and
// part_moving.stl); an empty model path writes no model of that format.
struct ModelFiles {
  std::string mesh_dir;
  std::string urdf;
  std::string mjcf;
};

// Mass properties of a solid of unit density, metres.
struct MassProperties {
  double volume = 0.0;                                    // m^3
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();     // centre of mass
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();      // about the centroid, per kg/m^3
  bool closed_mesh = false;  // true: the mesh's own volume; false: its convex hull's
};

// Of the closed `mesh`, or of its convex hull (qhull) when it is open. Needs 4 vertices not in
// one plane; throws InputError otherwise.
MassProperties mass_properties(const PointCloud& mesh);

// Writes the STL copies and the requested models of `report` (its units say how long a unit
// is) and its part meshes (report's units, reference frame), each file whole or not at all.
// Throws InputError for a joint type neither format holds or a file that cannot be written.
void write_models(const Report& report, const PointCloud& base_mesh, const PointCloud& moving_mesh,
                  const ModelOptions& options, const ModelFiles& files);

}  // namespace jointscan::pipeline
