// URDF (urdfdom) -> RobotModel: walks each link's chain of joints up to the base frame.
#include "whereami/sim/robot_model.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace whereami::sim {
namespace {

// Collects urdfdom's console_bridge errors while parsing, so the reason ends up in our one-line
// error instead of on stderr.
class CapturedErrors : public console_bridge::OutputHandler {
 public:
  CapturedErrors() { console_bridge::useOutputHandler(this); }
  ~CapturedErrors() override { console_bridge::restorePreviousOutputHandler(); }
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_.empty()) first_ = text;
  }
  const std::string& first() const { return first_; }

 private:
  std::string first_;
};

std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

Eigen::Isometry3d toEigen(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  t.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return t;
}

class Tree {
 public:
  Tree(const urdf::ModelInterfaceSharedPtr& model, const std::string& base,
       const std::string& source)
      : model_(model), base_(base), source_(source) {
    if (!model_->getLink(base_)) throw RobotModelError(source_, "no link named '" + base_ + "'");
  }

  /// Pose of `link` in the base frame, walking up the tree. Throws if base is not an ancestor.
  Eigen::Isometry3d linkInBase(const std::string& link) const {
    auto l = model_->getLink(link);
    if (!l) throw RobotModelError(source_, "no link named '" + link + "'");
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    while (l->name != base_) {
      const auto joint = l->parent_joint;
      if (!joint) {
        throw RobotModelError(source_, "link '" + link + "' is not below '" + base_ + "'");
      }
      t = toEigen(joint->parent_to_joint_origin_transform) * t;
      l = model_->getLink(joint->parent_link_name);
    }
    return t;
  }

 private:
  urdf::ModelInterfaceSharedPtr model_;
  std::string base_;
  std::string source_;
};

}  // namespace

namespace {

/// The line (from 1) of the first '%' outside XML comments; 0 when there is none.
int percentLine(const std::string& xml) {
  int line = 1;
  for (std::size_t i = 0; i < xml.size(); ++i) {
    if (xml.compare(i, 4, "<!--") == 0) {
      const std::size_t end = xml.find("-->", i + 4);
      const std::size_t stop = end == std::string::npos ? xml.size() : end + 3;
      line += static_cast<int>(std::count(xml.begin() + static_cast<std::ptrdiff_t>(i),
                                          xml.begin() + static_cast<std::ptrdiff_t>(stop), '\n'));
      i = stop - 1;
      continue;
    }
    if (xml[i] == '\n') ++line;
    if (xml[i] == '%') return line;
  }
  return 0;
}

/// The line (from 1) of the first byte that is not part of a well-formed UTF-8 sequence; 0
/// when the text is valid UTF-8 (ASCII is).
int invalidUtf8Line(const std::string& text) {
  int line = 1;
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') ++line;
    std::size_t len = 0;
    if (c < 0x80) {
      len = 1;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
    } else {
      return line;
    }
    if (i + len > n) return line;
    for (std::size_t k = 1; k < len; ++k) {
      if ((static_cast<unsigned char>(text[i + k]) & 0xC0) != 0x80) return line;
    }
    i += len;
  }
  return 0;
}

}  // namespace

RobotModel parseRobotModel(const std::string& urdf_xml, const std::string& source,
                           const RobotModelNames& names) {
  if (urdf_xml.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw RobotModelError(source, "empty robot description");
  }
  // urdfdom 3.0 hands its error messages, which quote names and values from the description,
  // to console_bridge as printf formats: a '%' in one (a joint named "camera_joi%nt") makes it
  // write through a garbage pointer and crash (found by fuzz_urdf). No URDF needs a '%' outside
  // a comment, so it is refused before urdfdom sees it.
  // TinyXML 2.6 (under urdfdom) skips a UTF-8 lead byte's whole sequence length, and one near
  // the end of the text reads past it (found by fuzz_urdf: a heap overflow). Refused first.
  if (const int line = invalidUtf8Line(urdf_xml)) {
    throw RobotModelError(source, "not valid UTF-8 at line " + std::to_string(line) +
                                      " (a URDF is XML text)");
  }
  if (const int line = percentLine(urdf_xml)) {
    throw RobotModelError(source, "a '%' at line " + std::to_string(line) +
                                      ": urdfdom takes it for a printf format in its error "
                                      "messages (and crashes); remove it");
  }
  urdf::ModelInterfaceSharedPtr model;
  {
    CapturedErrors errors;
    try {
      model = urdf::parseURDF(urdf_xml);
    } catch (const std::exception& e) {
      throw RobotModelError(source, std::string("URDF does not parse: ") + oneLine(e.what()));
    }
    if (!model) {
      throw RobotModelError(
          source, "URDF does not parse" +
                      (errors.first().empty() ? std::string() : ": " + oneLine(errors.first())));
    }
  }

  const Tree tree(model, names.base_frame, source);
  RobotModel robot;
  robot.name = model->getName();
  robot.base_frame = names.base_frame;
  robot.left_wheel_joint = names.left_wheel_joint;
  robot.right_wheel_joint = names.right_wheel_joint;
  robot.laser_frame = names.laser_frame;
  robot.camera_frame = names.camera_frame;

  // Wheels: continuous joints whose child link has a cylinder collision.
  Eigen::Vector3d wheel_centre[2];
  double radius[2] = {0.0, 0.0};
  const std::string* joint_names[2] = {&names.left_wheel_joint, &names.right_wheel_joint};
  for (int i = 0; i < 2; ++i) {
    const auto joint = model->getJoint(*joint_names[i]);
    if (!joint) throw RobotModelError(source, "no joint named '" + *joint_names[i] + "'");
    if (joint->type != urdf::Joint::CONTINUOUS && joint->type != urdf::Joint::REVOLUTE) {
      throw RobotModelError(source, "wheel joint '" + *joint_names[i] + "' must be continuous");
    }
    const auto link = model->getLink(joint->child_link_name);
    if (!link || !link->collision || !link->collision->geometry ||
        link->collision->geometry->type != urdf::Geometry::CYLINDER) {
      throw RobotModelError(source, "wheel link '" + joint->child_link_name +
                                        "' needs a cylinder collision geometry");
    }
    radius[i] = static_cast<const urdf::Cylinder&>(*link->collision->geometry).radius;
    wheel_centre[i] = tree.linkInBase(link->name).translation();
    if (joint->limits) {
      if (joint->limits->velocity > 0) robot.max_wheel_speed = joint->limits->velocity;
      if (joint->limits->effort > 0) robot.max_wheel_torque = joint->limits->effort;
    }
  }
  if (!(radius[0] > 0.0) || std::abs(radius[0] - radius[1]) > 1e-9) {
    std::ostringstream msg;
    msg << "wheel radii must be equal and positive, got " << radius[0] << " and " << radius[1];
    throw RobotModelError(source, msg.str());
  }
  robot.wheel_radius = radius[0];
  robot.wheel_separation = (wheel_centre[0] - wheel_centre[1]).head<2>().norm();
  if (!(robot.wheel_separation > 0.0)) {
    throw RobotModelError(source, "the two wheels are at the same place");
  }
  if (std::abs(wheel_centre[0].x() - wheel_centre[1].x()) > 1e-6) {
    throw RobotModelError(source, "the wheels are not on a common axle (different x)");
  }
  robot.axle_centre_in_base = ((wheel_centre[0] + wheel_centre[1]) / 2.0).head<2>();

  // Mass, yaw inertia and collision geometry of every link.
  std::vector<urdf::LinkSharedPtr> links;
  model->getLinks(links);
  for (const auto& link : links) {
    Eigen::Isometry3d link_in_base;
    try {
      link_in_base = tree.linkInBase(link->name);
    } catch (const RobotModelError&) {
      continue;  // links above the base frame (none in our URDFs) carry nothing we simulate
    }
    if (link->inertial) {
      const double m = link->inertial->mass;
      const Eigen::Vector3d c = link_in_base * toEigen(link->inertial->origin).translation();
      robot.mass += m;
      robot.yaw_inertia += link->inertial->izz + m * c.head<2>().squaredNorm();
    }
    for (const auto& col : link->collision_array) {
      if (!col || !col->geometry) continue;
      CollisionPart part;
      part.link = link->name;
      part.pose_in_base = link_in_base * toEigen(col->origin);
      switch (col->geometry->type) {
        case urdf::Geometry::BOX: {
          const auto& b = static_cast<const urdf::Box&>(*col->geometry);
          part.type = CollisionPart::Type::kBox;
          part.size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& c = static_cast<const urdf::Cylinder&>(*col->geometry);
          part.type = CollisionPart::Type::kCylinder;
          part.size = Eigen::Vector3d(2 * c.radius, 2 * c.radius, c.length);
          break;
        }
        case urdf::Geometry::SPHERE: {
          const auto& s = static_cast<const urdf::Sphere&>(*col->geometry);
          part.type = CollisionPart::Type::kSphere;
          part.size = Eigen::Vector3d::Constant(2 * s.radius);
          break;
        }
        default:
          throw RobotModelError(source, "link '" + link->name +
                                            "': only box, cylinder and sphere collisions are "
                                            "supported");
      }
      if (!(part.size.minCoeff() > 0.0)) {
        throw RobotModelError(source, "link '" + link->name + "' has a zero-sized collision");
      }
      robot.collision.push_back(part);
    }
  }
  if (!(robot.mass > 0.0)) throw RobotModelError(source, "the robot has no mass (no <inertial>)");
  if (robot.collision.empty()) throw RobotModelError(source, "the robot has no collision geometry");

  robot.laser_in_base = tree.linkInBase(names.laser_frame);
  robot.camera_in_base = tree.linkInBase(names.camera_frame);
  return robot;
}

}  // namespace whereami::sim
