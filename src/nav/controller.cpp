#include "whereami/nav/controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace whereami::nav {

void validate(const VelocityLimits& l) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string(name) + " must be > 0");
  };
  positive(l.max_vel_x, "max_vel_x");
  positive(l.max_vel_theta, "max_vel_theta");
  positive(l.acc_lim_x, "acc_lim_x");
  positive(l.acc_lim_theta, "acc_lim_theta");
  if (!(l.min_vel_x <= l.max_vel_x) || !std::isfinite(l.min_vel_x)) {
    throw std::invalid_argument("min_vel_x must be finite and <= max_vel_x");
  }
  if (!(l.min_in_place_vel_theta >= 0.0 && l.min_in_place_vel_theta <= l.max_vel_theta)) {
    throw std::invalid_argument("min_in_place_vel_theta must be in [0, max_vel_theta]");
  }
}

Twist2 clampToLimits(const Twist2& cmd, const Twist2& current, const VelocityLimits& l, double dt) {
  Twist2 out;
  const double dv = l.acc_lim_x * dt, dw = l.acc_lim_theta * dt;
  out.v = std::clamp(cmd.v, current.v - dv, current.v + dv);
  out.v = std::clamp(out.v, l.min_vel_x, l.max_vel_x);
  out.w = std::clamp(cmd.w, current.w - dw, current.w + dw);
  out.w = std::clamp(out.w, -l.max_vel_theta, l.max_vel_theta);
  if (!std::isfinite(out.v)) out.v = 0.0;
  if (!std::isfinite(out.w)) out.w = 0.0;
  return out;
}

Path prunePath(const Path& path, const geometry::Pose2& robot, std::size_t* hint, double search) {
  if (path.empty()) return path;
  const std::size_t from = hint && *hint < path.size() ? *hint : 0;
  std::size_t best = from;
  double best_d = INFINITY, along = 0.0;
  for (std::size_t i = from; i < path.size(); ++i) {
    if (i > from) along += std::hypot(path[i].x - path[i - 1].x, path[i].y - path[i - 1].y);
    if (hint && along > search) break;
    const double d = std::hypot(path[i].x - robot.x, path[i].y - robot.y);
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  if (hint) *hint = best;
  return Path(path.begin() + static_cast<std::ptrdiff_t>(best), path.end());
}

bool rotationClear(const Costmap& costmap, const Footprint& footprint, const geometry::Pose2& pose,
                   double angle, double step) {
  const int n = std::max(1, static_cast<int>(std::ceil(std::fabs(angle) / step)));
  for (int i = 1; i <= n; ++i) {
    geometry::Pose2 p = pose;
    p.yaw = geometry::normalizeAngle(pose.yaw + angle * i / n);
    if (footprintCost(costmap, footprint, p, kNoInformation) >= kLethal) return false;
  }
  return true;
}

bool GoalApproach::positionReached(const geometry::Pose2& robot, const geometry::Pose2& goal) {
  const double d = std::hypot(goal.x - robot.x, goal.y - robot.y);
  if (latched_ && tol_.latch_xy_goal_tolerance) return true;
  bool reached = false;
  if (d <= 0.5 * tol_.xy_goal_tolerance) {
    reached = true;
  } else if (d <= tol_.xy_goal_tolerance && d >= last_distance_ - 1e-4) {
    reached = true;  // within tolerance and no longer getting closer
  }
  last_distance_ = d;
  if (reached) latched_ = true;
  return reached;
}

bool GoalApproach::yawReached(const geometry::Pose2& robot, const geometry::Pose2& goal) const {
  return std::fabs(geometry::normalizeAngle(goal.yaw - robot.yaw)) <= tol_.yaw_goal_tolerance;
}

bool GoalApproach::yawAimed(const geometry::Pose2& robot, const geometry::Pose2& goal) const {
  return std::fabs(geometry::normalizeAngle(goal.yaw - robot.yaw)) <=
         kYawAimShare * tol_.yaw_goal_tolerance;
}

Twist2 GoalApproach::rotateCommand(const geometry::Pose2& robot, const geometry::Pose2& goal,
                                   const Twist2& current, const VelocityLimits& l,
                                   double dt) const {
  const double err = geometry::normalizeAngle(goal.yaw - robot.yaw);
  Twist2 cmd;
  if (std::fabs(err) <= kYawAimShare * tol_.yaw_goal_tolerance) {
    return clampToLimits(cmd, current, l, dt);
  }
  // The fastest turn that can still stop at the goal yaw: w = sqrt(2 a |err|), and no faster
  // than closing the error in one period.
  double w = std::min({l.max_vel_theta, std::sqrt(2.0 * l.acc_lim_theta * 0.5 * std::fabs(err)),
                       std::fabs(err) / std::max(dt, 1e-3)});
  w = std::max(w, std::min(l.min_in_place_vel_theta, std::fabs(err) / std::max(dt, 1e-3)));
  cmd.w = err > 0.0 ? w : -w;
  cmd.v = 0.0;
  return clampToLimits(cmd, current, l, dt);
}

}  // namespace whereami::nav
