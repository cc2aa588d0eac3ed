// What the simulator needs to know about a differential-drive robot, read from its URDF with
// urdfdom: wheel radius, separation and placement, collision geometry, sensor mounts, mass and
// wheel limits. Nothing here is configured twice: the URDF is the one source of dimensions.
#pragma once

#include <Eigen/Geometry>
#include <stdexcept>
#include <string>
#include <vector>

namespace whereami::sim {

/// A URDF that cannot be used. what() is one line: "<source>: <problem>".
class RobotModelError : public std::runtime_error {
 public:
  RobotModelError(const std::string& source, const std::string& problem)
      : std::runtime_error(source + ": " + problem) {}
};

/// Frame and joint names the model is read with; the defaults match urdf/*.urdf.
struct RobotModelNames {
  std::string base_frame = "base_footprint";  ///< on the ground, under the rotation centre
  std::string left_wheel_joint = "left_wheel_joint";
  std::string right_wheel_joint = "right_wheel_joint";
  std::string laser_frame = "laser_link";
  std::string camera_frame = "camera_optical_frame";  ///< z forward, x right, y down
};

struct CollisionPart {
  enum class Type { kBox, kCylinder, kSphere } type = Type::kBox;
  /// Box: full extents. Cylinder: (2 r, 2 r, length), axis z of `pose_in_base`. Sphere: (2 r, ...).
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Isometry3d pose_in_base = Eigen::Isometry3d::Identity();
  std::string link;
};

struct RobotModel {
  std::string name;
  double wheel_radius = 0.0;      ///< m
  double wheel_separation = 0.0;  ///< m, between the two wheels' centres
  /// Midpoint of the wheel axle in the base frame (x, y); the point the robot turns about.
  Eigen::Vector2d axle_centre_in_base = Eigen::Vector2d::Zero();
  double max_wheel_speed = 20.0;         ///< rad/s, the wheel joints' velocity limit
  double max_wheel_torque = 5.0;         ///< N m, the wheel joints' effort limit
  double mass = 0.0;                     ///< kg, all links
  double yaw_inertia = 0.0;              ///< kg m^2 about the base frame's z axis (approximate)
  std::vector<CollisionPart> collision;  ///< every link's collision geometry, in the base frame
  Eigen::Isometry3d laser_in_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d camera_in_base = Eigen::Isometry3d::Identity();
  std::string left_wheel_joint, right_wheel_joint;
  std::string laser_frame, camera_frame, base_frame;
};

/// Parse `urdf_xml`; `source` names it in errors (a file name or "robot_description").
/// Throws RobotModelError when the XML does not parse or a named frame/joint is missing or
/// unusable (wheels that are not continuous joints with cylinder collisions, wheels not on a
/// common axis, ...).
RobotModel parseRobotModel(const std::string& urdf_xml, const std::string& source,
                           const RobotModelNames& names = {});

}  // namespace whereami::sim
