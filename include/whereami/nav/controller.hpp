// Local controllers: the local costmap, the robot's pose and velocity and the global plan in,
// a velocity command out (Nav2's computeVelocityCommands, without a node). Implementations:
// dwa.hpp (default) and rpp.hpp. Arrival (latching the position, turning on the spot to the
// goal's yaw) is shared: GoalApproach below, used by the supervisor for both.
#pragma once

#include <string>

#include "whereami/geometry/pose2.hpp"
#include "whereami/nav/costmap.hpp"
#include "whereami/nav/footprint.hpp"
#include "whereami/nav/planner.hpp"

namespace whereami::nav {

struct Twist2 {
  double v = 0.0;  ///< m/s, forward
  double w = 0.0;  ///< rad/s, counter-clockwise
};

/// The robot's velocity and acceleration limits (dwa_local_planner's names).
struct VelocityLimits {
  double max_vel_x = 0.6;               ///< m/s
  double min_vel_x = 0.0;               ///< m/s (negative: the controller may reverse)
  double max_vel_theta = 1.5;           ///< rad/s
  double min_in_place_vel_theta = 0.3;  ///< rad/s, slowest useful turn on the spot
  double acc_lim_x = 1.0;               ///< m/s^2
  double acc_lim_theta = 3.0;           ///< rad/s^2
};
/// Throws std::invalid_argument naming the parameter.
void validate(const VelocityLimits& limits);

/// `cmd` clamped into the limits and into what the accelerations allow from `current` in dt.
Twist2 clampToLimits(const Twist2& cmd, const Twist2& current, const VelocityLimits& limits,
                     double dt);

struct ControlInput {
  const Costmap* costmap = nullptr;  ///< the local costmap (its frame: "local")
  Footprint footprint;
  geometry::Pose2 pose;  ///< the robot in the local frame
  Twist2 velocity;       ///< measured (odometry)
  Path path;             ///< the global plan in the local frame, from the robot onwards
  geometry::Pose2 goal;  ///< the goal in the local frame
  double dt = 0.1;       ///< s, the control period
};

struct ControlResult {
  bool ok = false;
  Twist2 cmd;
  Path local_plan;     ///< the trajectory chosen (local frame)
  std::string reason;  ///< why no command (ok false)
};

class LocalController {
 public:
  virtual ~LocalController() = default;
  virtual const char* name() const = 0;
  virtual ControlResult computeVelocity(const ControlInput& in) = 0;
  virtual void reset() {}
};

/// The part of the global plan the controller works on: from the pose nearest the robot
/// onwards. `hint` (if not null) is where the last call found it: the search then starts
/// there and looks at most `search` m further along, so a path that passes the same place
/// twice is followed in order; it is updated.
Path prunePath(const Path& path, const geometry::Pose2& robot, std::size_t* hint = nullptr,
               double search = 3.0);

/// Whether rotating on the spot from `pose` by `angle` (signed) keeps the footprint off lethal
/// cells, checked every `step` rad.
bool rotationClear(const Costmap& costmap, const Footprint& footprint, const geometry::Pose2& pose,
                   double angle, double step = 0.05);

/// Arrival at the goal: once the position is within xy_goal_tolerance (and no longer getting
/// closer, or within half of it) it latches; then the robot turns on the spot to within
/// yaw_goal_tolerance and stops. The turn aims at kYawAimShare of the tolerance, not its edge:
/// a turn stopped at the edge ends outside it by whatever the robot coasts or the localiser's
/// heading settles after the stop.
struct GoalTolerance {
  double xy_goal_tolerance = 0.05;   ///< m
  double yaw_goal_tolerance = 0.05;  ///< rad
  bool latch_xy_goal_tolerance = true;
};

class GoalApproach {
 public:
  explicit GoalApproach(const GoalTolerance& tolerance = {}) : tol_(tolerance) {}
  void reset() {
    latched_ = false;
    last_distance_ = INFINITY;
  }
  /// Update with the robot's pose; true once the position has latched.
  bool positionReached(const geometry::Pose2& robot, const geometry::Pose2& goal);
  bool yawReached(const geometry::Pose2& robot, const geometry::Pose2& goal) const;
  /// Within kYawAimShare of the yaw tolerance: where the turn aims.
  bool yawAimed(const geometry::Pose2& robot, const geometry::Pose2& goal) const;
  /// The command that turns towards the goal's yaw within the limits (zero once aimed).
  Twist2 rotateCommand(const geometry::Pose2& robot, const geometry::Pose2& goal,
                       const Twist2& current, const VelocityLimits& limits, double dt) const;
  const GoalTolerance& tolerance() const { return tol_; }

  static constexpr double kYawAimShare = 0.4;

 private:
  GoalTolerance tol_;
  bool latched_ = false;
  double last_distance_ = INFINITY;
};

}  // namespace whereami::nav
