// Bullet rigid-body physics for one differential-drive robot among static solids.
// The robot is a planar rigid body (x, y, yaw free; z, roll, pitch locked) whose velocity is
// set every step from its wheels (no-slip rolling) and then corrected by Bullet's contact
// solver, so it cannot pass through a wall. Static solids are the scene's walls and extras.
// Bullet's contacts are discrete and its CCD does not act on a compound body like the robot,
// so near a solid a step is cut into sub-steps in which no point of the robot moves more than
// max_step_travel: that bounds how deep it can sink into a solid before the contact is seen,
// whatever the speed and step, and nothing is tunnelled through.
// Built on Bullet's double-precision libraries (BT_USE_DOUBLE_PRECISION).
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>

#include "whereami/geometry/pose2.hpp"
#include "whereami/sim/robot_model.hpp"
#include "whereami/sim/scene.hpp"

namespace whereami::sim {

struct PhysicsParams {
  double collision_margin = 0.002;  ///< m, Bullet's shape margin
  double contact_distance = 0.002;  ///< m, a contact closer than this counts as touching
  double wall_friction = 0.8;       ///< friction coefficient robot-obstacle contacts
  /// m, the farthest any point of the robot moves in one Bullet sub-step near a solid: the
  /// deepest it can get into a solid before the contact solver pushes it back. In (0, 0.01].
  double max_step_travel = 0.001;
};

/// Validate; throws std::invalid_argument naming the offending parameter.
void validate(const PhysicsParams& params);

class Physics {
 public:
  Physics(const Scene& scene, const RobotModel& robot, const PhysicsParams& params = {});
  ~Physics();
  Physics(const Physics&) = delete;
  Physics& operator=(const Physics&) = delete;

  /// Place the robot (its base frame) at `base_in_map`, at rest.
  void setPose(const geometry::Pose2& base_in_map);
  geometry::Pose2 pose() const;
  /// Velocity of the base frame's origin in the map frame (x, y) and yaw rate, after the last step.
  Eigen::Vector3d velocity() const;

  /// Advance `dt` seconds with the wheels rolling at body speed `v` (m/s, at the axle centre)
  /// and yaw rate `w` (rad/s); contacts are resolved by Bullet (in sub-steps near a solid).
  void step(double v, double w, double dt);

  /// The name of a static solid the robot's collision geometry would overlap (by more than
  /// max_step_travel, the depth the physics itself may leave it at) with its base frame at
  /// `base_in_map`; nothing when that pose is clear. The robot is not moved.
  std::optional<std::string> overlap(const geometry::Pose2& base_in_map) const;

  /// Move the scene's moving solids (people) `dt` seconds along their loops. One that would
  /// come within kPersonalSpace of the robot's bounding box waits where it is instead.
  void moveSolids(double dt);
  std::size_t movingSolids() const;
  static constexpr double kPersonalSpace = 0.05;  ///< m

  /// Distance along the segment from `from` to `to` to the first static solid hit, as a
  /// fraction in [0, 1]; a value > 1 when nothing is hit. The robot itself is never hit.
  double rayCast(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const;
  /// The same through Bullet's general convex ray test (slower; the reference rayCast's
  /// exact box and cylinder tests are held to).
  double rayCastBullet(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const;

  /// Whether the robot touched a static solid in the last step (in any of its sub-steps), and
  /// which (its name).
  bool inContact() const { return in_contact_; }
  const std::string& contactWith() const { return contact_with_; }

 private:
  struct Impl;
  void subStep(double v, double w, double dt);
  void updateContact();

  std::unique_ptr<Impl> impl_;
  Eigen::Vector2d axle_in_base_;
  double reach_ = 0.0;  ///< m, farthest point of the robot's geometry from the base origin
  PhysicsParams params_;
  bool in_contact_ = false;
  std::string contact_with_;
};

}  // namespace whereami::sim
