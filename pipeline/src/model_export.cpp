#include "jointscan/pipeline/model_export.hpp"

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertexSet.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iomanip>
#include <optional>
#include <sstream>
#include <unordered_map>

#include "jointscan/core/errors.hpp"
#include "jointscan/io/atomic_file.hpp"

namespace jointscan::pipeline {

namespace fs = std::filesystem;

namespace {

using Faces = std::vector<Eigen::Vector3i>;

// Volume, centroid and inertia of the solid a closed, outward-oriented triangle mesh bounds, by
// the divergence theorem: a signed tetrahedron from an origin o to each face (a, b, c) adds
// V = det[a b c] / 6 and the second moment integral x x^T dV = V / 20 (a a^T + b b^T + c c^T +
// s s^T), s = a + b + c (coordinates relative to o; Tonon, J. Math. Stat. 1(1), 2004). The
// origin is the mean vertex, so that large coordinates do not cancel.
MassProperties solid_integrals(const std::vector<Eigen::Vector3d>& v, const Faces& faces) {
  Eigen::Vector3d o = Eigen::Vector3d::Zero();
  for (const auto& p : v) o += p;
  o /= static_cast<double>(v.size());
  double volume = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (const auto& f : faces) {
    const Eigen::Vector3d a = v[f[0]] - o, b = v[f[1]] - o, c = v[f[2]] - o, s = a + b + c;
    const double V = a.dot(b.cross(c)) / 6.0;
    volume += V;
    first += V * s / 4.0;
    second += V / 20.0 * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  MassProperties out;
  if (volume < 0) {  // inward-oriented: the same solid
    volume = -volume;
    first = -first;
    second = -second;
  }
  out.volume = volume;
  if (!(volume > 0)) return out;
  const Eigen::Vector3d c = first / volume;
  out.centroid = o + c;
  const Eigen::Matrix3d about_centroid = second - volume * c * c.transpose();
  out.inertia = about_centroid.trace() * Eigen::Matrix3d::Identity() - about_centroid;
  return out;
}

// Closed: every directed edge once, its reverse once (no boundary, consistent orientation).
bool is_closed(const Faces& faces) {
  if (faces.empty()) return false;
  std::unordered_map<std::uint64_t, int> directed;
  auto key = [](int i, int j) { return (static_cast<std::uint64_t>(i) << 32) | static_cast<std::uint32_t>(j); };
  for (const auto& f : faces)
    for (int e = 0; e < 3; ++e)
      if (++directed[key(f[e], f[(e + 1) % 3])] > 1) return false;
  for (const auto& [k, n] : directed)
    if (directed.count(key(static_cast<int>(k & 0xffffffffu), static_cast<int>(k >> 32))) == 0) return false;
  return true;
}

// The convex hull's triangles (qhull, triangulated output), each turned to face away from an
// interior point (the mean vertex) so that they bound the hull outward.
Faces convex_hull(const std::vector<Eigen::Vector3d>& v) {
  std::vector<double> coords;
  coords.reserve(3 * v.size());
  for (const auto& p : v) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  Eigen::Vector3d interior = Eigen::Vector3d::Zero();
  for (const auto& p : v) interior += p;
  interior /= static_cast<double>(v.size());
  std::ostringstream qhull_messages;
  orgQhull::Qhull qhull;
  qhull.setOutputStream(&qhull_messages);
  qhull.setErrorStream(&qhull_messages);
  try {
    qhull.runQhull("", 3, static_cast<int>(v.size()), coords.data(), "Qt");
  } catch (const std::exception& e) {
    throw InputError(std::string("no convex hull of the part mesh (qhull: ") + e.what() + ")");
  }
  Faces faces;
  for (const orgQhull::QhullFacet& facet : qhull.facetList()) {
    if (!facet.isGood()) continue;
    std::vector<int> ids;
    for (const orgQhull::QhullVertex& vertex : facet.vertices()) ids.push_back(vertex.point().id());
    if (ids.size() != 3) continue;
    Eigen::Vector3i f(ids[0], ids[1], ids[2]);
    const Eigen::Vector3d n = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]);
    if (n.dot(v[f[0]] - interior) < 0) std::swap(f[1], f[2]);
    faces.push_back(f);
  }
  return faces;
}

// A part in the model: its mesh in metres (reference frame) and mass properties, if it has a
// volume at all.
struct ModelPart {
  PointCloud mesh_m;
  std::optional<MassProperties> mass;
};

ModelPart model_part(const PointCloud& mesh, double metres_per_unit) {
  ModelPart part;
  part.mesh_m.points.reserve(mesh.size());
  for (const auto& p : mesh.points) part.mesh_m.points.push_back(metres_per_unit * p);
  part.mesh_m.faces = mesh.faces;
  if (part.mesh_m.faces.empty()) return part;
  try {
    part.mass = mass_properties(part.mesh_m);
  } catch (const InputError&) {  // flat or tiny: the link gets no inertial
  }
  return part;
}

// Binary STL (80-byte header, triangle count, per triangle a normal, 3 vertices and a 2-byte
// attribute, little-endian floats).
void write_stl(const std::string& path, const PointCloud& mesh) {
  write_file_atomically(
      path,
      [&](std::ostream& out) {
        char header[80] = "jointscan part mesh, metres";
        out.write(header, sizeof header);
        const std::uint32_t n = static_cast<std::uint32_t>(mesh.faces.size());
        out.write(reinterpret_cast<const char*>(&n), 4);
        for (const auto& f : mesh.faces) {
          const Eigen::Vector3d a = mesh.points[f[0]], b = mesh.points[f[1]], c = mesh.points[f[2]];
          const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
          float values[12];
          for (int k = 0; k < 3; ++k) {
            values[k] = static_cast<float>(normal[k]);
            values[3 + k] = static_cast<float>(a[k]);
            values[6 + k] = static_cast<float>(b[k]);
            values[9 + k] = static_cast<float>(c[k]);
          }
          out.write(reinterpret_cast<const char*>(values), sizeof values);
          const std::uint16_t attribute = 0;
          out.write(reinterpret_cast<const char*>(&attribute), 2);
        }
      },
      true);
}

// The joint as both formats hold it: kind, axis and line point (metres, reference frame),
// limits (radians or metres) and what was lost.
struct ModelJoint {
  enum class Kind { fixed, revolute, prismatic } kind = Kind::fixed;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  double lower = 0, upper = 0;
  std::string note;
};

ModelJoint model_joint(const Report& report, double metres_per_unit, const std::string& what) {
  const JointReport& j = report.joint;
  ModelJoint out;
  if (!j.has_axis || j.type == "rigid") {
    out.note = "rigid result: the parts are joined by a fixed joint";
    return out;
  }
  if (j.type == "revolute" || j.type == "helical") {
    out.kind = ModelJoint::Kind::revolute;
    if (j.type == "helical")
      out.note = "helical joint written as revolute about its axis: neither format has a screw joint, the "
                 "translation along the axis (pitch x angle) is lost";
  } else if (j.type == "prismatic") {
    out.kind = ModelJoint::Kind::prismatic;
  } else {
    throw InputError(located(what, 0, "a " + j.type + " joint has no URDF or MJCF model"));
  }
  out.axis = j.axis.normalized();
  out.point_m = metres_per_unit * j.point;
  bool first = true;
  for (const auto& s : report.scan_reports) {
    const double q = out.kind == ModelJoint::Kind::revolute ? s.joint_angle_deg * M_PI / 180.0
                                                            : metres_per_unit * s.joint_displacement;
    out.lower = first ? q : std::min(out.lower, q);
    out.upper = first ? q : std::max(out.upper, q);
    first = false;
  }
  const double margin = kLimitMargin * (out.upper - out.lower);
  out.lower -= margin;
  out.upper += margin;
  return out;
}

std::string xyz(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << std::setprecision(9) << v.x() + 0.0 << ' ' << v.y() + 0.0 << ' ' << v.z() + 0.0;  // no "-0"
  return s.str();
}

std::string num(double x) {
  std::ostringstream s;
  s << std::setprecision(9) << x;
  return s.str();
}

// The model file's path to a mesh, relative to the folder of the model file.
std::string relative_to(const std::string& model_file, const std::string& mesh_file) {
  const fs::path model = fs::absolute(model_file).lexically_normal();
  return fs::absolute(mesh_file).lexically_normal().lexically_relative(model.parent_path()).generic_string();
}

// What the model files say about themselves, as XML comment lines.
std::string notes(const Report& report, const ModelPart& base, const ModelPart& moving, const ModelJoint& joint,
                  const ModelOptions& options) {
  std::ostringstream s;
  s << "  jointscan " << report.version << " model of " << report.folder << " (scans in " << report.units
    << ", written in metres; frames: docs/robot-models.md).\n";
  auto inertial = [&](const char* name, const ModelPart& p) {
    s << "  " << name << " inertial: "
      << (!p.mass ? "none (no volume)" : p.mass->closed_mesh ? "the closed mesh's volume" : "the mesh's convex hull")
      << ", density " << num(options.density_kg_m3) << " kg/m^3.\n";
  };
  inertial("base", base);
  inertial("moving", moving);
  if (joint.kind != ModelJoint::Kind::fixed)
    s << "  joint limits: the observed range widened by " << num(100 * kLimitMargin)
      << "% of it at each end; zero at the reference scan " << report.reference << ".\n";
  if (!joint.note.empty()) s << "  " << joint.note << ".\n";
  return s.str();
}

std::string robot_name(const Report& report) {
  std::string name = fs::path(report.folder).lexically_normal().filename().string();
  if (name.empty()) name = fs::path(report.folder).lexically_normal().parent_path().filename().string();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name.empty() ? "jointscan_object" : name;
}

struct ModelLayout {
  Eigen::Vector3d base_origin_m;  // the base link frame's origin, reference frame
  ModelPart base, moving;
  ModelJoint joint;
  std::string base_stl, moving_stl;  // "" when the part has no faces
};

void urdf_link(std::ostream& out, const char* name, const ModelPart& part, const Eigen::Vector3d& origin_m,
               const std::string& mesh, double density) {
  out << "  <link name=\"" << name << "\">\n";
  if (part.mass) {
    const Eigen::Matrix3d I = density * part.mass->inertia;
    out << "    <inertial>\n      <origin xyz=\"" << xyz(part.mass->centroid - origin_m) << "\" rpy=\"0 0 0\"/>\n"
        << "      <mass value=\"" << num(density * part.mass->volume) << "\"/>\n"
        << "      <inertia ixx=\"" << num(I(0, 0)) << "\" ixy=\"" << num(I(0, 1)) << "\" ixz=\"" << num(I(0, 2))
        << "\" iyy=\"" << num(I(1, 1)) << "\" iyz=\"" << num(I(1, 2)) << "\" izz=\"" << num(I(2, 2)) << "\"/>\n"
        << "    </inertial>\n";
  }
  if (!mesh.empty())
    for (const char* role : {"visual", "collision"})
      out << "    <" << role << ">\n      <origin xyz=\"" << xyz(-origin_m) << "\" rpy=\"0 0 0\"/>\n"
          << "      <geometry><mesh filename=\"" << mesh << "\"/></geometry>\n    </" << role << ">\n";
  out << "  </link>\n";
}

std::string urdf_text(const Report& report, const ModelLayout& m, const ModelOptions& options,
                      const std::string& path) {
  std::ostringstream out;
  out << "<?xml version=\"1.0\"?>\n<!--\n" << notes(report, m.base, m.moving, m.joint, options)
      << "  effort and velocity limits are not measured by scans: written as 0.\n-->\n"
      << "<robot name=\"" << robot_name(report) << "\">\n";
  const std::string base_mesh = m.base_stl.empty() ? "" : relative_to(path, m.base_stl);
  const std::string moving_mesh = m.moving_stl.empty() ? "" : relative_to(path, m.moving_stl);
  const Eigen::Vector3d moving_origin = m.joint.kind == ModelJoint::Kind::fixed ? m.base_origin_m : m.joint.point_m;
  urdf_link(out, "base", m.base, m.base_origin_m, base_mesh, options.density_kg_m3);
  urdf_link(out, "moving", m.moving, moving_origin, moving_mesh, options.density_kg_m3);
  const char* type = m.joint.kind == ModelJoint::Kind::revolute    ? "revolute"
                     : m.joint.kind == ModelJoint::Kind::prismatic ? "prismatic"
                                                                   : "fixed";
  out << "  <joint name=\"joint\" type=\"" << type << "\">\n"
      << "    <parent link=\"base\"/>\n    <child link=\"moving\"/>\n"
      << "    <origin xyz=\"" << xyz(moving_origin - m.base_origin_m) << "\" rpy=\"0 0 0\"/>\n";
  if (m.joint.kind != ModelJoint::Kind::fixed)
    out << "    <axis xyz=\"" << xyz(m.joint.axis) << "\"/>\n    <limit lower=\"" << num(m.joint.lower)
        << "\" upper=\"" << num(m.joint.upper) << "\" effort=\"0\" velocity=\"0\"/>\n";
  out << "  </joint>\n</robot>\n";
  return out.str();
}

void mjcf_body_contents(std::ostream& out, const std::string& indent, const char* name, const ModelPart& part,
                        const Eigen::Vector3d& origin_m, bool has_mesh, double density) {
  if (part.mass) {
    const Eigen::Matrix3d I = density * part.mass->inertia;
    out << indent << "<inertial pos=\"" << xyz(part.mass->centroid - origin_m) << "\" mass=\""
        << num(density * part.mass->volume) << "\" fullinertia=\"" << num(I(0, 0)) << ' ' << num(I(1, 1)) << ' '
        << num(I(2, 2)) << ' ' << num(I(0, 1)) << ' ' << num(I(0, 2)) << ' ' << num(I(1, 2)) << "\"/>\n";
  }
  if (has_mesh)
    out << indent << "<geom name=\"" << name << "\" type=\"mesh\" mesh=\"" << name << "\" pos=\"" << xyz(-origin_m)
        << "\"/>\n";
}

std::string mjcf_text(const Report& report, const ModelLayout& m, const ModelOptions& options,
                      const std::string& path) {
  std::ostringstream out;
  out << "<mujoco model=\"" << robot_name(report) << "\">\n<!--\n"
      << notes(report, m.base, m.moving, m.joint, options)
      << "  the base body is fixed to the world; the moving body's mass matters only with a joint.\n-->\n"
      << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n  <asset>\n";
  if (!m.base_stl.empty()) out << "    <mesh name=\"base\" file=\"" << relative_to(path, m.base_stl) << "\"/>\n";
  if (!m.moving_stl.empty()) out << "    <mesh name=\"moving\" file=\"" << relative_to(path, m.moving_stl) << "\"/>\n";
  out << "  </asset>\n  <worldbody>\n    <body name=\"base\">\n";
  mjcf_body_contents(out, "      ", "base", m.base, m.base_origin_m, !m.base_stl.empty(), options.density_kg_m3);
  const Eigen::Vector3d moving_origin = m.joint.kind == ModelJoint::Kind::fixed ? m.base_origin_m : m.joint.point_m;
  out << "      <body name=\"moving\" pos=\"" << xyz(moving_origin - m.base_origin_m) << "\">\n";
  if (m.joint.kind != ModelJoint::Kind::fixed)
    out << "        <joint name=\"joint\" type=\"" << (m.joint.kind == ModelJoint::Kind::revolute ? "hinge" : "slide")
        << "\" axis=\"" << xyz(m.joint.axis) << "\" limited=\"true\" range=\"" << num(m.joint.lower) << ' '
        << num(m.joint.upper) << "\"/>\n";
  mjcf_body_contents(out, "        ", "moving", m.moving, moving_origin, !m.moving_stl.empty(),
                     options.density_kg_m3);
  out << "      </body>\n    </body>\n  </worldbody>\n</mujoco>\n";
  return out.str();
}

}  // namespace

MassProperties mass_properties(const PointCloud& mesh) {
  std::vector<Eigen::Vector3d> used;
  {
    std::vector<char> in_face(mesh.size(), 0);
    for (const auto& f : mesh.faces)
      for (int k = 0; k < 3; ++k) in_face[f[k]] = 1;
    for (std::size_t i = 0; i < mesh.size(); ++i)
      if (in_face[i]) used.push_back(mesh.points[i]);
  }
  if (used.size() < 4) throw InputError("a part mesh of fewer than 4 vertices has no volume");
  if (is_closed(mesh.faces)) {
    MassProperties closed = solid_integrals(mesh.points, mesh.faces);
    if (closed.volume > 0) {
      closed.closed_mesh = true;
      return closed;
    }
  }
  const MassProperties hull = solid_integrals(used, convex_hull(used));
  if (!(hull.volume > 0)) throw InputError("the part mesh is flat: no volume");
  return hull;
}

void write_models(const Report& report, const PointCloud& base_mesh, const PointCloud& moving_mesh,
                  const ModelOptions& options, const ModelFiles& files) {
  const std::optional<double> scale = metres_per_unit(report.units);
  if (!scale) throw InputError("unknown length unit '" + report.units + "' (m, cm or mm)");
  ModelLayout m;
  m.base = model_part(base_mesh, *scale);
  m.moving = model_part(moving_mesh, *scale);
  m.joint = model_joint(report, *scale, files.urdf.empty() ? files.mjcf : files.urdf);
  m.base_origin_m = options.frame == ModelFrame::base_centroid && m.base.mass ? m.base.mass->centroid
                                                                               : Eigen::Vector3d::Zero();
  const fs::path dir(files.mesh_dir);
  if (!m.base.mesh_m.faces.empty()) m.base_stl = (dir / "part_base.stl").string();
  if (!m.moving.mesh_m.faces.empty()) m.moving_stl = (dir / "part_moving.stl").string();
  if (!m.base_stl.empty()) write_stl(m.base_stl, m.base.mesh_m);
  if (!m.moving_stl.empty()) write_stl(m.moving_stl, m.moving.mesh_m);
  if (!files.urdf.empty())
    write_file_atomically(files.urdf, [&](std::ostream& out) { out << urdf_text(report, m, options, files.urdf); });
  if (!files.mjcf.empty())
    write_file_atomically(files.mjcf, [&](std::ostream& out) { out << mjcf_text(report, m, options, files.mjcf); });
}

}  // namespace jointscan::pipeline
