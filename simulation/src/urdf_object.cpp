#include "jointscan/simulation/urdf_object.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tinyxml.h>  // libtinyxml-dev, urdfdom's XML parser
#include <urdf_parser/urdf_parser.h>
#include <vector>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/input_file.hpp"

namespace jointscan::sim {

namespace {

namespace fs = std::filesystem;

// Thrown while reading; turned into an InputError naming the URDF.
struct UrdfError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A robot description is text of some kilobytes; its meshes are files of their own.
constexpr std::uintmax_t kMaxUrdfBytes = std::uintmax_t{16} << 20;
// TinyXML (urdfdom's parser) descends one call per nested element: some 10^5 levels overflow
// the stack. A URDF nests a handful (robot, link, visual, geometry, mesh).
constexpr int kMaxXmlNesting = 256;

// How deep the elements of an XML text nest: start tags not closed by "/>" count one level
// down, end tags one up; comments, CDATA, declarations and quoted attribute values are
// skipped. Exact for well-formed XML, an upper bound for anything else (which TinyXML would
// reject in any case).
int xml_nesting(const std::string& text) {
  int depth = 0, deepest = 0;
  auto skip_past = [&](std::size_t from, const char* end) {
    const std::size_t at = text.find(end, from);
    return at == std::string::npos ? text.size() : at + std::strlen(end);
  };
  for (std::size_t i = text.find('<'); i < text.size(); i = text.find('<', i)) {
    if (text.compare(i, 4, "<!--") == 0) {
      i = skip_past(i + 4, "-->");
    } else if (text.compare(i, 9, "<![CDATA[") == 0) {
      i = skip_past(i + 9, "]]>");
    } else if (text.compare(i, 2, "<?") == 0 || text.compare(i, 2, "<!") == 0) {
      i = skip_past(i + 2, ">");
    } else if (text.compare(i, 2, "</") == 0) {
      depth = std::max(depth - 1, 0);
      i = skip_past(i + 2, ">");
    } else {
      char quote = 0, last = 0;
      for (++i; i < text.size() && (quote || text[i] != '>'); ++i) {
        if (quote ? text[i] == quote : text[i] == '"' || text[i] == '\'') quote = quote ? 0 : text[i];
        last = text[i];
      }
      if (last != '/') deepest = std::max(deepest, ++depth);
    }
  }
  return deepest;
}

// The joints must form a tree, checked on the XML before urdfdom builds its model: urdfdom
// accepts a link that is the child of two joints (walking its tree then visits the link once
// per path to it: 2^n times below n such diamonds in a row) or of a joint below it (a loop: the
// links' shared_ptrs to their children hold one another and are never freed). Elements urdfdom
// would reject (a joint without parent or child) are left to it.
void check_joint_tree(const std::string& text) {
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  const TiXmlElement* robot = doc.Error() ? nullptr : doc.FirstChildElement("robot");
  if (!robot) return;
  struct ParentJoint {
    std::string joint, parent_link;
  };
  std::map<std::string, ParentJoint> parent_of;  // child link -> its joint and parent link
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const TiXmlElement* parent = j->FirstChildElement("parent");
    const TiXmlElement* child = j->FirstChildElement("child");
    const char* name = j->Attribute("name");
    const char* parent_link = parent ? parent->Attribute("link") : nullptr;
    const char* child_link = child ? child->Attribute("link") : nullptr;
    if (!name || !parent_link || !child_link) continue;
    const auto [it, first] = parent_of.emplace(child_link, ParentJoint{name, parent_link});
    if (!first)
      throw UrdfError(std::string("link '") + child_link + "' is the child of two joints, '" + it->second.joint +
                      "' and '" + name + "' (the links of a URDF form a tree)");
  }
  // Up from every link to a root, each link passed once: one met again on the way up is in a loop.
  enum class Mark { on_path, done };
  std::map<std::string, Mark> marks;
  for (const auto& start : parent_of) {
    std::vector<std::string> path;
    std::string link = start.first;
    for (auto up = parent_of.find(link); up != parent_of.end() && !marks.count(link); up = parent_of.find(link)) {
      marks[link] = Mark::on_path;
      path.push_back(link);
      link = up->second.parent_link;
    }
    const auto mark = marks.find(link);
    if (mark != marks.end() && mark->second == Mark::on_path)
      throw UrdfError("joint '" + parent_of.at(link).joint + "' closes a loop: link '" + link + "' is below itself");
    for (const auto& l : path) marks[l] = Mark::done;
  }
}

RigidPose pose_of(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  RigidPose pose;
  pose.R = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  pose.t = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return pose;
}

RigidPose compose(const RigidPose& a, const RigidPose& b) { return {a.R * b.R, a.R * b.t + a.t}; }

// The <name> of a package.xml outside its comments (the first <name>TOKEN</name>, blanks
// around TOKEN allowed), or "" if it has none. Plain searches, not std::regex: libstdc++'s
// matcher recurses per character, and a package.xml with a 300 kB comment overflowed the stack.
std::string package_name(const fs::path& package_xml) {
  const std::string text = read_input_text(package_xml.string(), "a package.xml", kMaxUrdfBytes);
  std::string outside;
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t comment = text.find("<!--", at);
    outside.append(text, at, comment == std::string::npos ? std::string::npos : comment - at);
    if (comment == std::string::npos) break;
    const std::size_t end = text.find("-->", comment + 4);
    at = end == std::string::npos ? text.size() : end + 3;
  }
  const char* blanks = " \t\r\n\f\v";
  for (std::size_t at = outside.find("<name>"); at != std::string::npos; at = outside.find("<name>", at + 1)) {
    const std::size_t start = at + 6, end = outside.find('<', start);
    if (end == std::string::npos || outside.compare(end, 7, "</name>") != 0) continue;
    const std::string inside = outside.substr(start, end - start);
    const std::size_t first = inside.find_first_not_of(blanks);
    if (first == std::string::npos) continue;
    const std::size_t last = inside.find_last_not_of(blanks);
    const std::string name = inside.substr(first, last - first + 1);
    if (name.find_first_of(blanks) == std::string::npos) return name;
  }
  return "";
}

// The folder of package NAME: one holding a package.xml with that <name>, among the URDF's
// folder, its ancestors, and their immediate sub-folders.
fs::path find_package(const std::string& name, const fs::path& urdf_dir) {
  for (fs::path dir = fs::absolute(urdf_dir);; dir = dir.parent_path()) {
    std::vector<fs::path> candidates = {dir};
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec))
      if (entry.is_directory(ec)) candidates.push_back(entry.path());
    for (const auto& c : candidates)
      if (fs::is_regular_file(c / "package.xml") && package_name(c / "package.xml") == name) return c;
    if (dir == dir.root_path() || dir.parent_path() == dir) break;
  }
  throw UrdfError("package://" + name + "/ not found: no package.xml with <name>" + name +
                  "</name> in the URDF's folder, its ancestors or their sub-folders");
}

fs::path resolve_mesh(const std::string& uri, const fs::path& urdf_dir, std::map<std::string, fs::path>& packages) {
  const std::string package = "package://", file = "file://";
  if (uri.rfind(package, 0) == 0) {
    const std::string rest = uri.substr(package.size());
    const std::string name = rest.substr(0, rest.find('/'));
    if (!packages.count(name)) packages[name] = find_package(name, urdf_dir);
    return packages[name] / (rest.size() > name.size() ? rest.substr(name.size() + 1) : "");
  }
  if (uri.rfind(file, 0) == 0) return uri.substr(file.size());
  const fs::path p = uri;
  return p.is_relative() ? urdf_dir / p : p;
}

struct GeometryReader {
  fs::path urdf_dir;
  std::map<std::string, fs::path> packages;
  std::map<fs::path, TriangleMesh> meshes;  // each file read once

  TriangleMesh read(const urdf::Geometry& g) {
    switch (g.type) {
      case urdf::Geometry::MESH: {
        const auto& m = static_cast<const urdf::Mesh&>(g);
        const fs::path file = resolve_mesh(m.filename, urdf_dir, packages);
        if (!meshes.count(file)) meshes[file] = load_mesh(file.string());
        TriangleMesh mesh = meshes[file];
        const Eigen::Vector3d scale(m.scale.x, m.scale.y, m.scale.z);
        for (auto& v : mesh.vertices) v = v.cwiseProduct(scale);
        return mesh;
      }
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(g);
        const Eigen::Vector3d half = 0.5 * Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
        return make_box(-half, half);
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(g);
        return make_cylinder(Eigen::Vector3d::Zero(), c.radius, -0.5 * c.length, 0.5 * c.length, 32);
      }
      case urdf::Geometry::SPHERE:
        return make_sphere(Eigen::Vector3d::Zero(), static_cast<const urdf::Sphere&>(g).radius, 16, 32);
    }
    return {};
  }

  // The link's visuals, or its collisions when it has no visual, in the link's frame.
  TriangleMesh link_mesh(const urdf::Link& link) {
    TriangleMesh out;
    auto add = [&](const auto& elements) {
      for (const auto& e : elements)
        if (e && e->geometry) append(out, transformed(read(*e->geometry), pose_of(e->origin)));
    };
    if (!link.visual_array.empty()) add(link.visual_array);
    else add(link.collision_array);
    return out;
  }
};

bool movable(const urdf::Joint& j) {
  return j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS || j.type == urdf::Joint::PRISMATIC;
}
bool angular(const urdf::Joint& j) { return j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS; }

// A joint's numbers below kMaxInputMagnitude (input_file.hpp) and a movable joint's axis not
// zero: the axis is normalised (an axis of 1e200 had an infinite norm and became zero) and the
// limits are the range scans are planned over. The links' numbers are checked through the
// vertices they make (validate_object).
void check_joint_numbers(const urdf::Joint& j) {
  auto check = [&](const char* what, std::initializer_list<double> values) {
    for (const double v : values)
      if (!(std::abs(v) < kMaxInputMagnitude)) {
        std::ostringstream os;
        os << "joint '" << j.name << "': " << what << " value " << v << " is "
           << (std::isfinite(v) ? "too large" : "not finite") << " (magnitudes must stay below "
           << kMaxInputMagnitude << ")";
        throw UrdfError(os.str());
      }
  };
  const urdf::Vector3& p = j.parent_to_joint_origin_transform.position;
  check("origin xyz", {p.x, p.y, p.z});
  check("axis", {j.axis.x, j.axis.y, j.axis.z});
  if (j.limits) check("limit", {j.limits->lower, j.limits->upper});
  if (j.mimic) check("mimic", {j.mimic->multiplier, j.mimic->offset});
  if (movable(j) && j.axis.x == 0 && j.axis.y == 0 && j.axis.z == 0)
    throw UrdfError("joint '" + j.name + "' has a zero axis");
}

// The motion of a joint at value q in its own frame.
RigidPose joint_motion(const urdf::Joint& j, double q) {
  const Eigen::Vector3d axis = Eigen::Vector3d(j.axis.x, j.axis.y, j.axis.z).normalized();
  RigidPose m;
  if (angular(j)) m.R = rotation_about(axis, q);
  else if (j.type == urdf::Joint::PRISMATIC) m.t = q * axis;
  return m;
}

// The URDF's model, its nesting, joint tree and joint numbers checked.
urdf::ModelInterfaceSharedPtr parse_checked(const std::string& text) {
  if (xml_nesting(text) > kMaxXmlNesting)
    throw UrdfError("elements nested deeper than " + std::to_string(kMaxXmlNesting) + " levels");
  check_joint_tree(text);
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(text);
  if (!model || !model->getRoot()) throw UrdfError("not a valid URDF robot description (urdfdom could not parse it)");
  for (const auto& [name, j] : model->joints_) check_joint_numbers(*j);
  return model;
}

// The name of the moving joint: the selected one, or the model's only movable joint that is no
// mimic.
std::string moving_joint_name(const urdf::ModelInterface& model, const UrdfSelection& selection) {
  std::vector<std::string> candidates;
  for (const auto& [name, j] : model.joints_)
    if (movable(*j) && !j->mimic) candidates.push_back(name);
  std::string moving_name = selection.moving_joint;
  if (moving_name.empty()) {
    if (candidates.size() != 1) {
      std::string list;
      for (const auto& c : candidates) list += (list.empty() ? "" : ", ") + c;
      throw UrdfError("choose the moving joint with --joint (movable joints: " + list + ")");
    }
    moving_name = candidates.front();
  }
  const auto found = model.joints_.find(moving_name);
  if (found == model.joints_.end()) throw UrdfError("no joint named '" + moving_name + "'");
  if (!movable(*found->second))
    throw UrdfError("joint '" + moving_name + "' is not revolute, continuous or prismatic");
  return moving_name;
}

// Joint values (native units): the chosen one at 0, the given ones, mimics following.
std::map<std::string, double> joint_values(const urdf::ModelInterface& model, const UrdfSelection& selection,
                                           const std::string& moving_name) {
  std::map<std::string, double> q;
  for (const auto& [name, value] : selection.joint_values) {
    const auto it = model.joints_.find(name);
    if (it == model.joints_.end()) throw UrdfError("--joint-values names no joint '" + name + "'");
    if (name == moving_name) throw UrdfError("--joint-values sets the moving joint '" + name + "' (use --angles)");
    const urdf::Joint& j = *it->second;
    q[name] = angular(j) ? value * M_PI / 180.0 : value;
    if (j.type != urdf::Joint::CONTINUOUS && j.limits &&
        (q[name] < j.limits->lower - 1e-9 || q[name] > j.limits->upper + 1e-9))
      throw UrdfError("--joint-values: " + name + " is outside its limits");
  }
  for (const auto& [name, j] : model.joints_)
    if (j->mimic)
      q[name] = j->mimic->offset +
                (j->mimic->joint_name == moving_name ? 0.0 : j->mimic->multiplier * q[j->mimic->joint_name]);
  return q;
}

// Link poses in the root frame, walking down from the root; the moving subtree apart: each
// link's mesh goes to the object's base or moving part, and the moving joint's axis and point
// (root frame) to its joint.
void add_links(const urdf::ModelInterface& model, const std::string& moving_name,
               const std::map<std::string, double>& q, const std::string& urdf_dir, ArticulatedObject* object) {
  GeometryReader reader{fs::path(urdf_dir), {}, {}};
  std::vector<std::pair<urdf::LinkConstSharedPtr, std::pair<RigidPose, bool>>> stack = {
      {model.getRoot(), {RigidPose(), false}}};
  while (!stack.empty()) {
    const auto [link, state] = stack.back();
    stack.pop_back();
    const auto& [T_root_link, in_moving] = state;
    append(in_moving ? object->moving : object->base, transformed(reader.link_mesh(*link), T_root_link));
    for (const auto& j : link->child_joints) {
      const RigidPose T_root_joint = compose(T_root_link, pose_of(j->parent_to_joint_origin_transform));
      const bool is_moving = j->name == moving_name;
      if (is_moving) {
        object->joint.axis = T_root_joint.R * Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z);
        object->joint.point = T_root_joint.t;
      }
      const double value = is_moving ? 0.0 : (q.count(j->name) ? q.at(j->name) : 0.0);
      const urdf::LinkConstSharedPtr child = model.getLink(j->child_link_name);
      if (child) stack.push_back({child, {compose(T_root_joint, joint_motion(*j, value)), in_moving || is_moving}});
    }
  }
}

// The joint's type and range, and the range scans are planned over (a quarter turn of a
// continuous joint).
void set_joint_range(const urdf::Joint& moving, ArticulatedObject* object) {
  object->joint.type = angular(moving) ? JointType::revolute : JointType::prismatic;
  if (moving.type == urdf::Joint::CONTINUOUS || !moving.limits) {
    object->joint.min_value = angular(moving) ? -M_PI : -1.0;
    object->joint.max_value = -object->joint.min_value;
  } else {
    object->joint.min_value = moving.limits->lower;
    object->joint.max_value = moving.limits->upper;
  }
  object->scan_min = std::max(object->joint.min_value, moving.type == urdf::Joint::CONTINUOUS ? 0.0 : -1e300);
  object->scan_max = std::min(object->joint.max_value, moving.type == urdf::Joint::CONTINUOUS ? M_PI / 2 : 1e300);
}

// Default view: from the side the moving part is on (seen from the base's centre), turned
// a little sideways and looking down, so that the moving part faces the sensor.
void set_default_view(ArticulatedObject* object) {
  if (object->moving.empty() || object->base.empty()) return;
  const auto [lo, hi] = bounding_box(object->base);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& v : object->moving.vertices) centroid += v;
  centroid /= static_cast<double>(object->moving.vertices.size());
  Eigen::Vector3d out = centroid - 0.5 * (lo + hi);
  out.z() = 0.0;
  if (out.norm() > 1e-9) {
    out.normalize();
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    object->view_direction = (out + 0.5 * up.cross(out) + 0.7 * up).normalized();
  }
}

ArticulatedObject parse_model(const std::string& text, const std::string& path, const std::string& urdf_dir,
                              const UrdfSelection& selection) {
  ArticulatedObject object;
  try {
    const urdf::ModelInterfaceSharedPtr model = parse_checked(text);
    const std::string moving_name = moving_joint_name(*model, selection);
    const urdf::Joint& moving = *model->joints_.at(moving_name);
    const std::map<std::string, double> q = joint_values(*model, selection, moving_name);
    add_links(*model, moving_name, q, urdf_dir, &object);
    object.name = model->getName() + ":" + moving_name;
    object.units = "m";
    set_joint_range(moving, &object);
    set_default_view(&object);
  } catch (const UrdfError& e) {
    throw InputError(located(path, 0, e.what()));
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(located(path, 0, std::string("invalid URDF: ") + e.what()));
  }
  validate_object(object, path);
  return object;
}

}  // namespace

ArticulatedObject load_urdf_object(const std::string& path, const UrdfSelection& selection) {
  const std::string text = read_input_text(path, "a URDF file", kMaxUrdfBytes);
  return parse_urdf_object(text, path, fs::path(path).parent_path().string(), selection);
}

ArticulatedObject parse_urdf_object(const std::string& text, const std::string& path, const std::string& urdf_dir,
                                    const UrdfSelection& selection) {
  return read_with_memory_errors_as_input_errors(path, [&] { return parse_model(text, path, urdf_dir, selection); });
}

}  // namespace jointscan::sim
