#pragma once
// An articulated test object from a URDF robot description (parsed with urdfdom): the child
// subtree of one chosen joint is the moving part, every other link the base; the other
// joints are held at given values. Format notes and the package:// rule are in
// simulation/README.md.
#include <map>
#include <string>

#include "jointscan/simulation/articulated_object.hpp"

namespace jointscan::sim {

struct UrdfSelection {
  std::string moving_joint;  // empty: the only movable, non-mimic joint (else an InputError)
  // Values of the other joints in user units (degrees for revolute and continuous joints,
  // metres for prismatic ones); unlisted joints are at 0. Mimic joints follow their master,
  // except that a mimic of the moving joint is held at its offset (the parts must stay rigid).
  std::map<std::string, double> joint_values;
};

// Each link's visual geometry (meshes with scale, boxes, cylinders, spheres), or its collision
// geometry when it has no visual, placed in the root link's frame (the base frame). Mesh
// file names are `package://NAME/...` (the folder holding the package.xml whose <name> is
// NAME, searched in the URDF's folder, its ancestors and their sub-folders), `file://` or
// relative to the URDF's folder. Units are metres; up is +z. Throws InputError naming the
// file for a description that does not parse, an unknown or fixed joint, a missing mesh, ...
// Only a regular file of at most 16 MiB is read; limits in docs/robustness.md.
ArticulatedObject load_urdf_object(const std::string& path, const UrdfSelection& selection);

// The same for a URDF's text; `source` names it in messages, and mesh paths are resolved from
// `urdf_dir` as from the URDF's folder. Throws only InputError.
ArticulatedObject parse_urdf_object(const std::string& text, const std::string& source, const std::string& urdf_dir,
                                    const UrdfSelection& selection);

}  // namespace jointscan::sim
