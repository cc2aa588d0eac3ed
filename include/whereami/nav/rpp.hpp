// Regulated pure pursuit (Macenski, Singh, Martin, Gines, "Regulated Pure Pursuit for Robot Path
// Tracking", Autonomous Robots 2023; Nav2's RegulatedPurePursuitController, with its parameter
// names). The carrot is the point where the plan leaves a circle of the lookahead distance
// about the robot (interpolated between plan poses; the goal once the plan ends inside it);
// the robot drives the arc through it, curvature k = 2 y / (x^2 + y^2) with (x, y) the carrot in
// the base frame, at a linear velocity regulated down:
//  - by curvature: v * r / regulated_linear_scaling_min_radius when the arc's radius r is
//    tighter than that;
//  - by proximity: v * cost_scaling_gain * d / cost_scaling_dist when d, the distance from the
//    robot's centre to the nearest obstacle (as Nav2: the inflated cost read back through
//    costmap_2d's formula), is below cost_scaling_dist; for a footprint that is not a circle
//    about the axle d is inscribed radius + the clearance of the footprint's outline, so the
//    nose of a robot whose chassis is ahead of its axle slows it too;
//  - both floored at regulated_linear_scaling_min_speed; then, over the last
//    approach_velocity_scaling_dist m of the plan, by the distance left (not below
//    min_approach_linear_velocity), never faster than it can brake to the goal
//    (sqrt(2 acc_lim_x d)) nor past the goal in one control period;
//  - and where v k would exceed max_vel_theta, v is lowered so the arc stays the same.
// When the carrot is more than rotate_to_heading_min_angle off the heading the robot first
// turns on the spot towards it (if nav::rotationClear says the turn is clear; otherwise it
// drives the arc, or stops with a reason when the carrot is behind: it does not reverse).
// Collision look-ahead: the command is simulated on the local costmap with the footprint as the
// robot will drive it (what is sent now, clamped into the limits from the measured velocity,
// for one period, then closing on the regulated arc within the accelerations), for
// max_allowed_time_to_collision_up_to_carrot s and at least up to the carrot, never past the
// goal. A lethal or unknown cell under the footprint stops the robot (ok false, zero command)
// with a reason saying where, for the caller to recover; unless the carrot is off the heading
// and turning on the spot towards it is clear (a chassis ahead of the axle round a tight
// corner), when it turns first.
// The robot stops (ok true, braking to zero) once the goal is no longer ahead of its axle and
// within 2 cm: the caller turns it to the goal's heading.
#pragma once

#include "whereami/nav/controller.hpp"

namespace whereami::nav {

struct RppParams {
  VelocityLimits limits;  ///< m/s, rad/s, m/s^2, rad/s^2: the robot's (dwa_local_planner names)
  double desired_linear_vel = 0.4;  ///< m/s, the cruising speed (capped at limits.max_vel_x)
  double lookahead_dist = 0.6;      ///< m, the carrot's distance when not velocity-scaled
  bool use_velocity_scaled_lookahead_dist = true;  ///< lookahead = |v| lookahead_time, clamped
  double lookahead_time = 1.5;                 ///< s, the lookahead gain (Adaptive Pure Pursuit)
  double min_lookahead_dist = 0.3;             ///< m, the velocity-scaled lookahead's lower bound
  double max_lookahead_dist = 0.9;             ///< m, its upper bound
  bool use_rotate_to_heading = true;           ///< turn on the spot when the carrot is far off
  double rotate_to_heading_min_angle = 0.785;  ///< rad, the carrot's bearing that triggers it
  bool use_regulated_linear_velocity_scaling = true;       ///< slow down on tight curvature
  double regulated_linear_scaling_min_radius = 0.9;        ///< m, arcs tighter than this slow down
  bool use_cost_regulated_linear_velocity_scaling = true;  ///< slow down near obstacles
  double cost_scaling_dist = 0.3;  ///< m, distance from obstacles below which it slows down
  double cost_scaling_gain = 1.0;  ///< (unitless) v scale at distance d: gain d / cost_scaling_dist
  double inflation_cost_scaling_factor = 10.0;       ///< 1/m, = the inflation's cost_scaling_factor
  double regulated_linear_scaling_min_speed = 0.05;  ///< m/s, floor of both regulations
  double approach_velocity_scaling_dist = 0.6;       ///< m of plan left where the approach slows
  double min_approach_linear_velocity = 0.05;        ///< m/s, approach floor (but the last mm)
  bool use_collision_detection = true;  ///< forward-simulate the command on the costmap
  double max_allowed_time_to_collision_up_to_carrot = 1.0;  ///< s, that simulation's horizon
};
/// Throws std::invalid_argument naming the parameter.
void validate(const RppParams& params);

class RppController : public LocalController {
 public:
  explicit RppController(const RppParams& params);
  const char* name() const override { return "rpp"; }
  ControlResult computeVelocity(const ControlInput& in) override;
  const RppParams& params() const { return params_; }

  /// The lookahead distance (m) at measured linear velocity v.
  double lookaheadDistance(double v) const;

  /// The distance (m) from the robot's centre to the nearest obstacle, as the proximity
  /// regulation reads it from the inflated costs (infinite beyond the inflation).
  double obstacleDistance(const ControlInput& in) const;

 private:
  RppParams params_;
};

}  // namespace whereami::nav
