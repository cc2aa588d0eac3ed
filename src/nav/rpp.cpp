#include "whereami/nav/rpp.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace whereami::nav {
namespace {

/// The robot is at the goal (zero command) once the goal is no longer ahead of its axle and
/// nearer than this (m): a few mm of lateral error left, below any goal tolerance.
constexpr double kGoalReached = 0.02;
/// m between the local plan's poses; rad between the footprint checks of a turn.
constexpr double kPlanStep = 0.05;
constexpr double kAngularStep = 0.05;
/// rad: a blocked arc whose carrot is farther off the heading than this turns on the spot
/// towards it instead (if that is clear).
constexpr double kMinTurn = 0.1;
/// Linear speeds (m/s) below this count as standing still for the simulations.
constexpr double kStill = 1e-3;

template <typename... Args>
std::string fmt(const char* format, Args... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, args...);
  return buf;
}

/// The distance (m) from a cell to the nearest obstacle given its inflated cost:
/// costmap_2d's 252 exp(-k (d - inscribed)) inverted. Free space lies beyond the inflation
/// (infinite here); inscribed and lethal give their upper bounds.
double distanceFromCost(std::uint8_t cost, double inscribed, double k) {
  if (cost == kFreeSpace) return INFINITY;
  if (cost >= kLethal) return 0.0;
  if (cost == kInscribed) return inscribed;
  return inscribed - std::log(cost / static_cast<double>(kInscribed - 1)) / k;
}

/// The pose reached from `p` after t s of the constant command `c` (exact arc).
geometry::Pose2 arcPose(const geometry::Pose2& p, const Twist2& c, double t) {
  geometry::Pose2 out;
  const double th = c.w * t;
  if (std::fabs(c.w) < 1e-6) {
    out.x = p.x + c.v * t * std::cos(p.yaw);
    out.y = p.y + c.v * t * std::sin(p.yaw);
  } else {
    const double r = c.v / c.w;
    out.x = p.x + r * (std::sin(p.yaw + th) - std::sin(p.yaw));
    out.y = p.y - r * (std::cos(p.yaw + th) - std::cos(p.yaw));
  }
  out.yaw = geometry::normalizeAngle(p.yaw + th);
  return out;
}

/// Arc length (m) of the pure-pursuit arc from the base origin, tangent to its heading, to
/// (x, y) in the base frame: the arc turns by twice the carrot's bearing.
double arcLengthTo(double x, double y) {
  const double chord = std::hypot(x, y);
  if (chord < 1e-9) return 0.0;
  if (std::fabs(y) < 1e-9 * chord) return x >= 0.0 ? chord : INFINITY;
  return std::fabs(std::atan2(y, x)) * chord * chord / std::fabs(y);
}

/// What holding a command does: the robot is sent clampToLimits(target) every control period,
/// so it drives `first` (what is sent now) for one period, then closes on `target` within the
/// acceleration limits, period by period. Its footprint is checked every half cell and
/// kAngularStep rad on the way.
struct Rollout {
  Path plan;  ///< poses every kPlanStep m up to s_plan (or the collision)
  bool collides = false;
  double t = 0.0;  ///< s from now to the collision
  geometry::Pose2 at;
};

struct RolloutSpec {
  double t_min = 0.0;        ///< s, simulate at least this long
  double s_min = 0.0;        ///< m, and at least this far
  double s_cap = INFINITY;   ///< m, but never farther (the goal)
  double s_plan = 0.0;       ///< m of it kept as the local plan
  bool until_still = false;  ///< stop once the linear velocity is zero (turning on the spot)
  bool check = true;         ///< look for collisions
};

Rollout rollout(const Costmap& cm, const Footprint& fp, const geometry::Pose2& start,
                const Twist2& first, const Twist2& target, const VelocityLimits& lim, double dt,
                const RolloutSpec& spec) {
  Rollout out;
  out.plan.push_back(start);
  const double step_len = 0.5 * cm.resolution();
  const double t_max = std::max(spec.t_min, 20.0);
  geometry::Pose2 p = start, last = start;  // `last`: the farthest pose within s_plan
  Twist2 cmd = first;
  double t = 0.0, s = 0.0, planned = 0.0, last_s = 0.0;
  auto finish = [&]() -> Rollout& {
    if (last_s > planned) out.plan.push_back(last);
    return out;
  };
  while (true) {
    const double len = std::fabs(cmd.v) * dt, ang = std::fabs(cmd.w) * dt;
    const int n = std::clamp(
        static_cast<int>(std::ceil(std::max(len / step_len, ang / kAngularStep))), 1, 10000);
    for (int i = 1; i <= n; ++i) {
      const double si = s + len * i / n;
      if (si > spec.s_cap + 1e-9) return finish();
      const geometry::Pose2 q = arcPose(p, cmd, dt * i / n);
      if (spec.check && footprintCost(cm, fp, q, kNoInformation) >= kLethal) {
        out.collides = true;
        out.t = t + dt * i / n;
        out.at = q;
        last = q;
        last_s = INFINITY;
        return finish();
      }
      if (si <= spec.s_plan + 1e-9) {
        last = q;
        last_s = si;
        if (si - planned >= kPlanStep) {
          out.plan.push_back(q);
          planned = si;
        }
      }
    }
    p = arcPose(p, cmd, dt);
    s += len;
    t += dt;
    if (spec.until_still ? std::fabs(cmd.v) <= kStill
                         : (t >= spec.t_min - 1e-9 && s >= spec.s_min - 1e-9)) {
      return finish();
    }
    if (t >= t_max) return finish();
    cmd = clampToLimits(target, cmd, lim, dt);
  }
}

void requirePositive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string(name) + " must be > 0");
}

}  // namespace

void validate(const RppParams& p) {
  validate(p.limits);
  requirePositive(p.desired_linear_vel, "desired_linear_vel");
  requirePositive(p.lookahead_dist, "lookahead_dist");
  requirePositive(p.lookahead_time, "lookahead_time");
  requirePositive(p.min_lookahead_dist, "min_lookahead_dist");
  requirePositive(p.max_lookahead_dist, "max_lookahead_dist");
  if (p.max_lookahead_dist < p.min_lookahead_dist) {
    throw std::invalid_argument("max_lookahead_dist must be >= min_lookahead_dist");
  }
  if (!(p.rotate_to_heading_min_angle > 0.0 && p.rotate_to_heading_min_angle <= M_PI)) {
    throw std::invalid_argument("rotate_to_heading_min_angle must be in (0, pi]");
  }
  requirePositive(p.regulated_linear_scaling_min_radius, "regulated_linear_scaling_min_radius");
  requirePositive(p.cost_scaling_dist, "cost_scaling_dist");
  requirePositive(p.cost_scaling_gain, "cost_scaling_gain");
  requirePositive(p.inflation_cost_scaling_factor, "inflation_cost_scaling_factor");
  requirePositive(p.regulated_linear_scaling_min_speed, "regulated_linear_scaling_min_speed");
  if (p.regulated_linear_scaling_min_speed > p.desired_linear_vel) {
    throw std::invalid_argument("regulated_linear_scaling_min_speed must be <= desired_linear_vel");
  }
  if (!(p.approach_velocity_scaling_dist >= 0.0) ||
      !std::isfinite(p.approach_velocity_scaling_dist)) {
    throw std::invalid_argument("approach_velocity_scaling_dist must be finite and >= 0");
  }
  requirePositive(p.min_approach_linear_velocity, "min_approach_linear_velocity");
  requirePositive(p.max_allowed_time_to_collision_up_to_carrot,
                  "max_allowed_time_to_collision_up_to_carrot");
}

RppController::RppController(const RppParams& params) : params_(params) { validate(params_); }

double RppController::lookaheadDistance(double v) const {
  if (!params_.use_velocity_scaled_lookahead_dist) return params_.lookahead_dist;
  return std::clamp(std::fabs(v) * params_.lookahead_time, params_.min_lookahead_dist,
                    params_.max_lookahead_dist);
}

double RppController::obstacleDistance(const ControlInput& in) const {
  const Costmap& cm = *in.costmap;
  const double inscribed = inscribedRadius(in.footprint);
  const double k = params_.inflation_cost_scaling_factor;
  int cx, cy;
  cm.worldToCellUnbounded(in.pose.x, in.pose.y, &cx, &cy);
  const std::uint8_t centre = cm.get(cx, cy, kNoInformation);
  const double from_centre =
      centre == kNoInformation ? INFINITY : distanceFromCost(centre, inscribed, k);
  // The outline's clearance: its costliest cell's distance to the obstacle. Within the
  // inscribed band the cost no longer tells; the centre's reading does, for what lies beside it.
  const std::uint8_t outline = footprintCost(cm, in.footprint, in.pose, kNoInformation);
  double clearance;
  if (outline < kInscribed) {
    clearance = distanceFromCost(outline, inscribed, k);
  } else if (outline == kLethal) {
    clearance = 0.0;
  } else {
    clearance = std::clamp(from_centre - inscribed, 0.0, inscribed);
  }
  return std::min(from_centre, inscribed + clearance);
}

ControlResult RppController::computeVelocity(const ControlInput& in) {
  ControlResult r;
  const VelocityLimits& lim = params_.limits;
  if (in.costmap == nullptr || in.costmap->empty()) {
    r.reason = "no local costmap";
    return r;
  }
  if (in.path.empty()) {
    r.reason = "no plan to follow";
    return r;
  }
  if (!std::isfinite(in.pose.x) || !std::isfinite(in.pose.y) || !std::isfinite(in.pose.yaw) ||
      !std::isfinite(in.velocity.v) || !std::isfinite(in.velocity.w) || !std::isfinite(in.goal.x) ||
      !std::isfinite(in.goal.y) || !(in.dt > 0.0) || !std::isfinite(in.dt)) {
    r.reason = "the pose, velocity, goal or control period is not finite";
    return r;
  }
  const Costmap& cm = *in.costmap;
  const geometry::Pose2 local_in_base = in.pose.inverse();
  const double T = params_.max_allowed_time_to_collision_up_to_carrot;

  // The carrot: where the plan leaves the lookahead circle; the goal once it ends inside.
  const double lookahead = lookaheadDistance(in.velocity.v);
  const Path& path = in.path;
  auto distance = [&](const geometry::Pose2& p) {
    return std::hypot(p.x - in.pose.x, p.y - in.pose.y);
  };
  std::size_t i = 0;
  while (i < path.size() && !(distance(path[i]) >= lookahead)) ++i;
  const bool final_stretch = i == path.size();
  double carrot_x = in.goal.x, carrot_y = in.goal.y;  // local frame
  if (!final_stretch) {
    carrot_x = path[i].x;
    carrot_y = path[i].y;
    if (i > 0) {  // the segment's crossing of the circle: |a + t (b - a) - robot| = lookahead
      const double ax = path[i - 1].x - in.pose.x, ay = path[i - 1].y - in.pose.y;
      const double dx = path[i].x - path[i - 1].x, dy = path[i].y - path[i - 1].y;
      const double qa = dx * dx + dy * dy, qb = 2.0 * (ax * dx + ay * dy),
                   qc = ax * ax + ay * ay - lookahead * lookahead;
      const double disc = qb * qb - 4.0 * qa * qc;
      if (qa > 1e-12 && disc >= 0.0) {
        const double t = std::clamp((-qb + std::sqrt(disc)) / (2.0 * qa), 0.0, 1.0);
        carrot_x = path[i - 1].x + t * dx;
        carrot_y = path[i - 1].y + t * dy;
      }
    }
  }
  double cx, cy;  // the carrot in the base frame
  local_in_base.transformPoint(carrot_x, carrot_y, &cx, &cy);
  if (!std::isfinite(cx) || !std::isfinite(cy)) {
    r.reason = "the plan has a pose that is not finite";
    return r;
  }
  double gx, gy;  // the goal in the base frame
  local_in_base.transformPoint(in.goal.x, in.goal.y, &gx, &gy);
  const double to_goal = std::hypot(gx, gy);
  double remaining = distance(path.front()) + pathLength(path);
  if (final_stretch) remaining = std::min(remaining, to_goal);

  if (final_stretch && gx <= 1e-3 && to_goal < kGoalReached) {
    r.ok = true;  // at the goal: stop (the caller turns to its heading)
    r.cmd = clampToLimits(Twist2{}, in.velocity, lim, in.dt);
    r.local_plan = {in.pose};
    return r;
  }

  const double chord = std::hypot(cx, cy);
  const double bearing = std::atan2(cy, cx);
  const bool behind = cx <= 0.0;

  // Turning on the spot towards the carrot, as fast as still lets it stop facing it with half
  // the deceleration (while it brakes, where it rolls is checked too).
  auto turnTowardsCarrot = [&]() {
    ControlResult t;
    const double w =
        std::max(lim.min_in_place_vel_theta,
                 std::min(lim.max_vel_theta, std::sqrt(lim.acc_lim_theta * std::fabs(bearing))));
    t.cmd = clampToLimits(Twist2{0.0, std::copysign(w, bearing)}, in.velocity, lim, in.dt);
    if (params_.use_collision_detection && std::fabs(t.cmd.v) > kStill) {
      RolloutSpec spec;
      spec.until_still = true;
      const Rollout c =
          rollout(cm, in.footprint, in.pose, t.cmd, Twist2{0.0, t.cmd.w}, lim, in.dt, spec);
      if (c.collides) {
        t.local_plan = c.plan;
        t.cmd = Twist2{};
        t.reason = fmt("collision ahead in %.1f s at (%.2f, %.2f) while turning towards the plan",
                       c.t, c.at.x, c.at.y);
        return t;
      }
    }
    const int n = std::max(1, static_cast<int>(std::ceil(std::fabs(bearing) / 0.1)));
    for (int j = 0; j <= n; ++j) {
      geometry::Pose2 p = in.pose;
      p.yaw = geometry::normalizeAngle(in.pose.yaw + bearing * j / n);
      t.local_plan.push_back(p);
    }
    t.ok = true;
    return t;
  };

  // Turn on the spot towards the carrot first.
  const bool wants_turn =
      params_.use_rotate_to_heading && std::fabs(bearing) > params_.rotate_to_heading_min_angle;
  if (wants_turn && rotationClear(cm, in.footprint, in.pose, bearing)) return turnTowardsCarrot();
  if (behind) {
    const char* why = wants_turn ? "turning on the spot towards it is blocked"
                      : !params_.use_rotate_to_heading
                          ? "use_rotate_to_heading is off"
                          : "rotate_to_heading_min_angle is above that";
    r.reason = fmt(
        "the plan is behind the robot (carrot %.2f rad off its heading, at (%.2f, %.2f)) and %s; "
        "reversing is not supported",
        bearing, carrot_x, carrot_y, why);
    return r;
  }

  // The arc through the carrot, at the regulated speed.
  const double curvature = chord > 1e-9 ? 2.0 * cy / (chord * chord) : 0.0;
  const double v_max = std::min(params_.desired_linear_vel, lim.max_vel_x);
  double v = v_max;
  if (params_.use_regulated_linear_velocity_scaling ||
      params_.use_cost_regulated_linear_velocity_scaling) {
    double v_curvature = v_max, v_cost = v_max;
    const double radius = std::fabs(curvature) > 1e-9 ? 1.0 / std::fabs(curvature) : INFINITY;
    if (params_.use_regulated_linear_velocity_scaling &&
        radius < params_.regulated_linear_scaling_min_radius) {
      v_curvature = v_max * radius / params_.regulated_linear_scaling_min_radius;
    }
    if (params_.use_cost_regulated_linear_velocity_scaling) {
      const double d = obstacleDistance(in);
      if (d < params_.cost_scaling_dist) {
        v_cost = v_max * params_.cost_scaling_gain * d / params_.cost_scaling_dist;
      }
    }
    v = std::max(std::min({v_max, v_curvature, v_cost}),
                 std::min(params_.regulated_linear_scaling_min_speed, v_max));
  }
  // The approach: slower over the last approach_velocity_scaling_dist, able to brake in time,
  // and never past the goal in one period.
  if (remaining < params_.approach_velocity_scaling_dist) {
    const double scaled = v * remaining / params_.approach_velocity_scaling_dist;
    v = std::min(v, std::max(scaled, params_.min_approach_linear_velocity));
  }
  v = std::min(v, std::sqrt(2.0 * lim.acc_lim_x * remaining));
  if (final_stretch) v = std::min(v, std::max(0.0, gx) / in.dt);
  double w = v * curvature;
  if (std::fabs(w) > lim.max_vel_theta) {  // too tight for the turn rate: slower, same arc
    v = lim.max_vel_theta / std::fabs(curvature);
    w = std::copysign(lim.max_vel_theta, curvature);
  }
  r.cmd = clampToLimits(Twist2{v, w}, in.velocity, lim, in.dt);

  // What the command does, simulated for T s and at least up to the carrot (the farther with
  // lookahead_time > T), never past the goal.
  const double s_carrot = std::min(arcLengthTo(cx, cy), 0.5 * M_PI * chord + 1e-9);
  const double s_cap = final_stretch ? s_carrot : std::max(s_carrot, remaining);
  RolloutSpec spec;
  spec.t_min = T;
  spec.s_min = s_carrot;
  spec.s_cap = s_cap;
  spec.s_plan = s_carrot;
  spec.check = params_.use_collision_detection;
  const Rollout ahead = rollout(cm, in.footprint, in.pose, r.cmd, Twist2{v, w}, lim, in.dt, spec);
  r.local_plan = ahead.plan;
  if (ahead.collides) {
    // The arc is blocked, but facing the carrot first makes the next one straighter (a chassis
    // ahead of the axle round a tight corner): turn if that is clear, else stop.
    if (params_.use_rotate_to_heading && std::fabs(bearing) > kMinTurn &&
        rotationClear(cm, in.footprint, in.pose, bearing)) {
      ControlResult t = turnTowardsCarrot();
      if (t.ok) return t;
    }
    r.cmd = Twist2{};
    r.reason = fmt("collision ahead in %.1f s at (%.2f, %.2f)", ahead.t, ahead.at.x, ahead.at.y);
    return r;
  }
  r.ok = true;
  return r;
}

}  // namespace whereami::nav
