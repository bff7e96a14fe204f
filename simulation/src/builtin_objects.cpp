// Procedural articulated objects with exact joints. Each is modelled with z up, resting on
// z = 0, in its own units; the moving part is given at joint value 0.
#include <cmath>

#include "jointscan/core/errors.hpp"
#include "jointscan/simulation/articulated_object.hpp"

namespace jointscan::sim {

namespace {

constexpr double kDeg = M_PI / 180.0;
using V = Eigen::Vector3d;

// A flat bar of thickness [z0, z1] along a 2-D centreline (x, y), with a half width per
// centreline point: one convex hexahedron per segment (overlaps are hidden to a ray caster).
TriangleMesh flat_bar(const std::vector<Eigen::Vector2d>& line, const std::vector<double>& half_width,
                      double z0, double z1) {
  TriangleMesh bar;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector2d d = (line[i + 1] - line[i]).normalized();
    const Eigen::Vector2d n(-d.y(), d.x());
    const Eigen::Vector2d a0 = line[i] - half_width[i] * n, a1 = line[i] + half_width[i] * n;
    const Eigen::Vector2d b0 = line[i + 1] - half_width[i + 1] * n, b1 = line[i + 1] + half_width[i + 1] * n;
    append(bar, make_hexahedron({V(a0.x(), a0.y(), z0), V(b0.x(), b0.y(), z0), V(b1.x(), b1.y(), z0),
                                 V(a1.x(), a1.y(), z0), V(a0.x(), a0.y(), z1), V(b0.x(), b0.y(), z1),
                                 V(b1.x(), b1.y(), z1), V(a1.x(), a1.y(), z1)}));
  }
  return bar;
}

// One half of the pliers in mm: jaw ahead of the pivot (x > 0) on the side y < 0 when
// `mirror` is false, handle behind it on the other side, crossing at the pivot (origin).
TriangleMesh pliers_half(bool mirror, double z0, double z1) {
  const double s = mirror ? -1.0 : 1.0;
  TriangleMesh half;
  // Jaw: 48 mm long, its gripping edge on y = 0 when closed, tapering towards the tip.
  append(half, flat_bar({{0.0, -s * 5.0}, {24.0, -s * 3.8}, {48.0, -s * 2.2}}, {5.0, 3.8, 2.2}, z0, z1));
  // Pivot boss.
  append(half, make_cylinder(V(0, 0, 0), 10.0, z0, z1, 32));
  // Handle: 112 mm, gently curved outwards, widening towards the grip.
  append(half, flat_bar({{-4.0, s * 1.0}, {-40.0, s * 7.0}, {-76.0, s * 11.0}, {-112.0, s * 13.0}},
                        {5.5, 6.0, 6.5, 6.5}, z0, z1));
  return half;
}

ArticulatedObject pliers() {
  ArticulatedObject o;
  o.name = "pliers";
  o.units = "mm";
  // The halves are stacked at the pivot as in real pliers: base below, moving part on top.
  o.base = pliers_half(false, 0.0, 5.5);
  append(o.base, make_cylinder(V(0, 0, 0), 4.0, 0.0, 12.5, 24));  // rivet on the axis
  o.moving = pliers_half(true, 5.5, 11.0);
  o.joint.type = JointType::revolute;
  o.joint.axis = V::UnitZ();
  o.joint.point = V::Zero();
  o.joint.min_value = 0.0;
  o.joint.max_value = 30.0 * kDeg;
  o.scan_min = o.joint.min_value;
  o.scan_max = o.joint.max_value;
  o.view_direction = V(0.35, -0.45, 1.0);  // from above and a little aside: both halves in view
  return o;
}

ArticulatedObject laptop() {
  ArticulatedObject o;
  o.name = "laptop";
  o.units = "m";
  o.base = make_box(V(-0.16, -0.11, 0.0), V(0.16, 0.11, 0.016));
  append(o.base, make_box(V(-0.14, -0.01, 0.016), V(0.14, 0.095, 0.018)));    // keyboard
  append(o.base, make_box(V(-0.045, -0.095, 0.016), V(0.045, -0.03, 0.017)));  // touch pad
  // Lid, closed at joint value 0, hinged along its back lower edge.
  o.moving = make_box(V(-0.16, -0.11, 0.0185), V(0.16, 0.11, 0.0245));
  append(o.moving, make_box(V(-0.06, -0.11, 0.0245), V(0.06, -0.105, 0.026)));  // latch
  o.joint.type = JointType::revolute;
  o.joint.axis = V(-1.0, 0.0, 0.0);  // positive angles lift the front edge
  o.joint.point = V(0.0, 0.11, 0.0185);
  o.joint.min_value = 0.0;
  o.joint.max_value = 135.0 * kDeg;
  o.scan_min = 60.0 * kDeg;
  o.scan_max = 120.0 * kDeg;
  o.view_direction = V(0.45, -1.0, 0.8);
  return o;
}

ArticulatedObject cabinet() {
  ArticulatedObject o;
  o.name = "cabinet";
  o.units = "m";
  const double w = 0.3, d = 0.225, h = 0.8, t = 0.018;
  o.base = make_box(V(-w, -d, 0.0), V(-w + t, d, h));            // left side
  append(o.base, make_box(V(w - t, -d, 0.0), V(w, d, h)));       // right side
  append(o.base, make_box(V(-w + t, -d, 0.0), V(w - t, d, t)));  // bottom
  append(o.base, make_box(V(-w + t, -d, h - t), V(w - t, d, h)));  // top
  append(o.base, make_box(V(-w + t, d - t, t), V(w - t, d, h - t)));  // back
  append(o.base, make_box(V(-w + t, -d + 0.03, 0.39), V(w - t, d - t, 0.39 + t)));  // shelf
  // Door in front of the frame, hinged on its left outer edge, with a handle bar.
  o.moving = make_box(V(-w + 0.002, -d - t - 0.002, 0.002), V(w - 0.002, -d - 0.002, h - 0.002));
  append(o.moving, make_box(V(w - 0.07, -d - t - 0.032, 0.3), V(w - 0.05, -d - t - 0.002, 0.5)));
  o.joint.type = JointType::revolute;
  o.joint.axis = V(0.0, 0.0, -1.0);  // positive angles swing the door out towards -y
  o.joint.point = V(-w, -d - t - 0.002, 0.0);
  o.joint.min_value = 0.0;
  o.joint.max_value = 120.0 * kDeg;
  o.scan_min = 0.0;
  o.scan_max = 90.0 * kDeg;
  o.view_direction = V(-0.6, -1.0, 0.55);  // front left: the outer face stays in view as it opens
  return o;
}

}  // namespace

std::vector<std::string> builtin_object_names() { return {"pliers", "laptop", "cabinet"}; }

ArticulatedObject builtin_object(const std::string& name) {
  ArticulatedObject o;
  if (name == "pliers") o = pliers();
  else if (name == "laptop") o = laptop();
  else if (name == "cabinet") o = cabinet();
  else {
    std::string known;
    for (const auto& n : builtin_object_names()) known += (known.empty() ? "" : ", ") + n;
    throw InputError("unknown builtin object '" + name + "' (known: " + known + ")");
  }
  validate_object(o, "builtin:" + name);
  return o;
}

}  // namespace jointscan::sim
