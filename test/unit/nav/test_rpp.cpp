// Regulated pure pursuit on hand-built costmaps, open loop and closed loop (a perfect unicycle
// integrating each command for one control period), for a footprint centred on the axle and
// one whose chassis is ahead of it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/nav/layers.hpp"
#include "whereami/nav/rpp.hpp"

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

namespace {

nav::Footprint centred() { return {{-0.2, -0.155}, {0.2, -0.155}, {0.2, 0.155}, {-0.2, 0.155}}; }
nav::Footprint offCentre() {
  return {{-0.1, -0.155}, {0.35, -0.155}, {0.35, 0.155}, {-0.1, 0.155}};
}
std::vector<std::pair<const char*, nav::Footprint>> footprints() {
  return {{"centred", centred()}, {"off-centre", offCentre()}};
}

/// 10 x 10 m at 5 cm, centred on the origin, free.
nav::Costmap emptyMap() { return nav::Costmap(200, 200, 0.05, -5.0, -5.0); }

void setLethal(nav::Costmap* cm, double x0, double y0, double x1, double y1) {
  for (int cy = 0; cy < cm->height(); ++cy) {
    for (int cx = 0; cx < cm->width(); ++cx) {
      double x, y;
      cm->cellCentre(cx, cy, &x, &y);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) cm->at(cx, cy) = nav::kLethal;
    }
  }
}

/// Poses every `step` m along the polyline through `points`, headings along it.
nav::Path polyline(const std::vector<std::pair<double, double>>& points, double step = 0.05) {
  nav::Path path;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const double dx = points[i].first - points[i - 1].first;
    const double dy = points[i].second - points[i - 1].second;
    const int n = std::max(1, static_cast<int>(std::ceil(std::hypot(dx, dy) / step)));
    for (int k = i == 1 ? 0 : 1; k <= n; ++k) {
      path.push_back({points[i - 1].first + dx * k / n, points[i - 1].second + dy * k / n, 0.0});
    }
  }
  nav::setHeadings(&path, path.size() > 1 ? path.back().yaw : 0.0);
  return path;
}

/// A circle of radius `radius` turning left from the origin (heading +x), `angle` rad of it.
nav::Path arcPath(double radius, double angle, double step = 0.01) {
  nav::Path path;
  const int n = static_cast<int>(std::ceil(radius * angle / step));
  for (int k = 0; k <= n; ++k) {
    const double a = angle * k / n;
    path.push_back({radius * std::sin(a), radius * (1.0 - std::cos(a)), a});
  }
  return path;
}

Pose2 integrate(const Pose2& p, const nav::Twist2& c, double t) {
  Pose2 out = p;
  if (std::fabs(c.w) < 1e-9) {
    out.x += c.v * t * std::cos(p.yaw);
    out.y += c.v * t * std::sin(p.yaw);
  } else {
    const double r = c.v / c.w;
    out.x += r * (std::sin(p.yaw + c.w * t) - std::sin(p.yaw));
    out.y -= r * (std::cos(p.yaw + c.w * t) - std::cos(p.yaw));
  }
  out.yaw = whereami::geometry::normalizeAngle(p.yaw + c.w * t);
  return out;
}

bool touchesLethal(const nav::Costmap& cm, const nav::Footprint& fp, const Pose2& p) {
  for (const auto& [cx, cy] : nav::footprintCells(cm, fp, p)) {
    if (cm.at(cx, cy) >= nav::kLethal) return true;
  }
  return false;
}

/// The closed loop: the controller's command, integrated by a perfect unicycle for dt (its
/// footprint checked at ten points of the way), is the next measured velocity.
struct Loop {
  nav::Costmap cm = emptyMap();
  nav::Footprint fp;
  nav::Path path;
  Pose2 pose;
  nav::Twist2 velocity;
  double dt = 0.1;
  bool touched = false;

  nav::ControlInput input() const {
    nav::ControlInput in;
    in.costmap = &cm;
    in.footprint = fp;
    in.pose = pose;
    in.velocity = velocity;
    in.path = path;
    in.goal = path.back();
    in.dt = dt;
    return in;
  }
  nav::ControlResult step(nav::RppController& controller) {
    path = nav::prunePath(path, pose);  // as the caller does: the plan from the robot onwards
    const nav::ControlResult r = controller.computeVelocity(input());
    for (int k = 1; k <= 10; ++k) {
      if (touchesLethal(cm, fp, integrate(pose, r.cmd, dt * k / 10))) touched = true;
    }
    pose = integrate(pose, r.cmd, dt);
    velocity = r.cmd;
    return r;
  }
};

}  // namespace

TEST(Rpp, ValidateNamesTheParameter) {
  EXPECT_NO_THROW(nav::validate(nav::RppParams{}));
  auto message = [](const nav::RppParams& p) {
    try {
      nav::validate(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  nav::RppParams p;
  p.desired_linear_vel = 0.0;
  EXPECT_NE(message(p).find("desired_linear_vel"), std::string::npos);
  p = {};
  p.max_lookahead_dist = 0.2;
  EXPECT_NE(message(p).find("max_lookahead_dist"), std::string::npos);
  p = {};
  p.cost_scaling_dist = -1.0;
  EXPECT_NE(message(p).find("cost_scaling_dist"), std::string::npos);
  p = {};
  p.max_allowed_time_to_collision_up_to_carrot = NAN;
  EXPECT_NE(message(p).find("max_allowed_time_to_collision_up_to_carrot"), std::string::npos);
  p = {};
  p.rotate_to_heading_min_angle = 4.0;
  EXPECT_NE(message(p).find("rotate_to_heading_min_angle"), std::string::npos);
  p = {};
  p.min_approach_linear_velocity = 0.0;
  EXPECT_NE(message(p).find("min_approach_linear_velocity"), std::string::npos);
  p = {};
  p.limits.acc_lim_x = 0.0;
  EXPECT_NE(message(p).find("acc_lim_x"), std::string::npos);
  EXPECT_THROW(nav::RppController{p}, std::invalid_argument);
}

TEST(Rpp, ReasonsWithoutACommand) {
  nav::RppController rpp(nav::RppParams{});
  EXPECT_STREQ(rpp.name(), "rpp");
  nav::Costmap cm = emptyMap();
  nav::ControlInput in;
  in.footprint = centred();
  nav::ControlResult r = rpp.computeVelocity(in);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("costmap"), std::string::npos);
  in.costmap = &cm;
  r = rpp.computeVelocity(in);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("no plan"), std::string::npos);
  in.path = polyline({{0.0, 0.0}, {2.0, 0.0}});
  in.goal = in.path.back();
  in.velocity.v = NAN;
  r = rpp.computeVelocity(in);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.cmd.v, 0.0);
  EXPECT_EQ(r.cmd.w, 0.0);
}

TEST(Rpp, FollowsAStraightPathAtTheDesiredSpeed) {
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::RppParams params;
    nav::RppController rpp(params);
    Loop loop;
    loop.fp = fp;
    loop.path = polyline({{0.0, 0.0}, {4.5, 0.0}});
    loop.pose = {0.0, 0.1, 0.0};  // 10 cm off the path, at rest
    nav::ControlResult r;
    for (int k = 0; k < 60; ++k) {
      r = loop.step(rpp);
      ASSERT_TRUE(r.ok) << r.reason;
      ASSERT_FALSE(r.local_plan.empty());
    }
    EXPECT_NEAR(r.cmd.v, params.desired_linear_vel, 1e-9);
    EXPECT_NEAR(r.cmd.w, 0.0, 0.01);
    EXPECT_NEAR(loop.pose.y, 0.0, 0.005);
    EXPECT_NEAR(loop.pose.yaw, 0.0, 0.01);
    // The local plan is the arc up to the carrot, lookahead_time * v ahead.
    EXPECT_NEAR(r.local_plan.back().x - loop.pose.x + r.cmd.v * loop.dt,
                params.lookahead_time * params.desired_linear_vel, 0.05);
    EXPECT_FALSE(loop.touched);
  }
}

TEST(Rpp, SlowsOnACurvePerTheCurvatureRule) {
  nav::RppParams params;
  nav::RppController rpp(params);
  nav::Costmap cm = emptyMap();
  for (const double radius : {0.45, 0.6, 2.0}) {
    SCOPED_TRACE(radius);
    // Expected: desired * r / regulated_linear_scaling_min_radius when tighter than it.
    const double v = params.desired_linear_vel *
                     std::min(1.0, radius / params.regulated_linear_scaling_min_radius);
    nav::ControlInput in;
    in.costmap = &cm;
    in.footprint = centred();
    in.path = arcPath(radius, 2.5);
    in.goal = in.path.back();
    in.velocity = {v, v / radius};  // already on the arc at that speed
    const nav::ControlResult r = rpp.computeVelocity(in);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_NEAR(r.cmd.v, v, 0.002);
    EXPECT_NEAR(r.cmd.w, v / radius, 0.005);
    // The local plan stays on the arc.
    for (const Pose2& p : r.local_plan) {
      EXPECT_NEAR(std::hypot(p.x, p.y - radius), radius, 1e-3);
    }
  }
  // Without the curvature rule, the same tight arc at full speed.
  params.use_regulated_linear_velocity_scaling = false;
  nav::RppController plain(params);
  nav::ControlInput in;
  in.costmap = &cm;
  in.footprint = centred();
  in.path = arcPath(0.45, 2.5);
  in.goal = in.path.back();
  in.velocity = {0.4, 0.4 / 0.45};
  const nav::ControlResult r = plain.computeVelocity(in);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.cmd.v, 0.4, 1e-6);
}

TEST(Rpp, RotatesInPlaceWhenThePathIsBehind) {
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::RppController rpp(nav::RppParams{});
    Loop loop;
    loop.fp = fp;
    loop.path = polyline({{0.0, 0.0}, {-0.3, 0.1}, {-3.0, 0.1}});
    nav::ControlResult r = loop.step(rpp);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_EQ(r.cmd.v, 0.0);
    EXPECT_GT(r.cmd.w, 0.0);  // the carrot is behind on the left: turn left
    // It turns on the spot until the plan is within rotate_to_heading_min_angle, then drives.
    int turning = 1;
    while (r.cmd.v == 0.0) {
      r = loop.step(rpp);
      ASSERT_TRUE(r.ok) << r.reason;
      ASSERT_LT(++turning, 40);
    }
    EXPECT_GT(turning, 3);
    const Pose2 before = integrate(loop.pose, r.cmd, -loop.dt);  // where it started driving
    EXPECT_NEAR(std::hypot(before.x, before.y), 0.0, 1e-12);
    EXPECT_GT(before.yaw, 1.5);
    for (int k = 0; k < 50; ++k) {
      r = loop.step(rpp);
      ASSERT_TRUE(r.ok) << r.reason;
    }
    EXPECT_LT(loop.pose.x, -1.5);
    EXPECT_NEAR(loop.pose.y, 0.1, 0.03);
    EXPECT_NEAR(whereami::geometry::normalizeAngle(loop.pose.yaw - M_PI), 0.0, 0.1);
    EXPECT_FALSE(loop.touched);
  }
}

TEST(Rpp, SaysSoWhenThePathIsBehindAndTheTurnIsBlocked) {
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::RppController rpp(nav::RppParams{});
    Loop loop;
    loop.fp = fp;
    // Walls 0.2 m either side: the robot fits between them, its corners do not turn there.
    setLethal(&loop.cm, -1.0, 0.2, 1.0, 0.3);
    setLethal(&loop.cm, -1.0, -0.3, 1.0, -0.2);
    ASSERT_FALSE(touchesLethal(loop.cm, fp, loop.pose));
    loop.path = polyline({{0.0, 0.0}, {-3.0, 0.0}});
    const nav::ControlResult r = loop.step(rpp);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.reason.find("behind"), std::string::npos) << r.reason;
    EXPECT_NE(r.reason.find("blocked"), std::string::npos) << r.reason;
    EXPECT_EQ(r.cmd.v, 0.0);
    EXPECT_EQ(r.cmd.w, 0.0);
  }
}

TEST(Rpp, StopsBeforeAnObstacleAcrossThePath) {
  for (const bool inflated : {false, true}) {
    for (const auto& [name, fp] : footprints()) {
      SCOPED_TRACE(std::string(name) + (inflated ? ", inflated" : ""));
      nav::RppController rpp(nav::RppParams{});
      Loop loop;
      loop.fp = fp;
      loop.path = polyline({{0.0, 0.0}, {4.0, 0.0}});
      setLethal(&loop.cm, 2.0, -1.0, 2.1, 1.0);  // a stale plan runs through a new wall
      if (inflated) nav::inflate(loop.cm, nav::inscribedRadius(fp), nav::InflationParams{});
      int stopped = 0;  // cycles in a row
      nav::ControlResult r;
      for (int k = 0; k < 100; ++k) {
        r = loop.step(rpp);
        stopped = r.ok ? 0 : stopped + 1;
        if (!r.ok) {
          EXPECT_NE(r.reason.find("collision ahead in "), std::string::npos) << r.reason;
          EXPECT_EQ(r.cmd.v, 0.0);
          EXPECT_EQ(r.cmd.w, 0.0);
        }
      }
      // It may creep closer at a slower speed (a shorter lookahead), but it ends at rest.
      EXPECT_GT(stopped, 20);
      EXPECT_FALSE(loop.touched);
      EXPECT_GT(loop.pose.x, 1.0);  // it did drive up to it
      EXPECT_LT(loop.pose.x + fp[1].x, 2.0);
      // The reason says where: a point ahead of the robot, short of the wall.
      double t, x, y;
      ASSERT_EQ(std::sscanf(r.reason.c_str(), "collision ahead in %lf s at (%lf, %lf)", &t, &x, &y),
                3)
          << r.reason;
      EXPECT_GT(t, 0.0);
      EXPECT_GT(x, loop.pose.x);
      EXPECT_LT(x, 2.0);
      EXPECT_NEAR(y, 0.0, 0.05);
    }
  }
}

TEST(Rpp, TurnsATightCornerOfACorridor) {
  // An L of corridors 0.8 m wide (inflated walls), the plan along their centre lines, a right
  // angle at (2, 0): the off-centre robot's nose would hit the far wall on the arc, so it turns
  // towards the carrot on the spot first.
  const double half = 0.4;
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::RppController rpp(nav::RppParams{});
    Loop loop;
    loop.fp = fp;
    loop.cm.fill(nav::kLethal);
    for (int cy = 0; cy < loop.cm.height(); ++cy) {
      for (int cx = 0; cx < loop.cm.width(); ++cx) {
        double x, y;
        loop.cm.cellCentre(cx, cy, &x, &y);
        if ((x > -1.5 && x < 2.0 + half && std::fabs(y) < half) ||
            (std::fabs(x - 2.0) < half && y > -half && y < 3.0)) {
          loop.cm.at(cx, cy) = nav::kFreeSpace;
        }
      }
    }
    nav::inflate(loop.cm, nav::inscribedRadius(fp), nav::InflationParams{});
    loop.path = polyline({{-1.0, 0.0}, {2.0, 0.0}, {2.0, 2.5}});
    loop.pose = {-1.0, 0.0, 0.0};
    nav::ControlResult r;
    for (int k = 0; k < 300 && loop.path.size() > 1; ++k) {
      r = loop.step(rpp);
      ASSERT_TRUE(r.ok) << r.reason;
    }
    EXPECT_FALSE(loop.touched);
    EXPECT_NEAR(loop.pose.x, 2.0, 0.05);
    EXPECT_GT(loop.pose.y, 2.4);
  }
}

TEST(Rpp, ApproachesTheGoalAndComesToRest) {
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::RppParams params;
    nav::RppController rpp(params);
    Loop loop;
    loop.fp = fp;
    loop.path = polyline({{0.0, 0.0}, {0.8, 0.0}, {1.6, 0.4}});
    const Pose2 goal = loop.path.back();
    auto toGoal = [&] { return std::hypot(goal.x - loop.pose.x, goal.y - loop.pose.y); };
    nav::ControlResult r;
    double fastest = 0.0;
    for (int k = 0; k < 100; ++k) {
      const double d = toGoal();
      r = loop.step(rpp);
      ASSERT_TRUE(r.ok) << r.reason;
      fastest = std::max(fastest, r.cmd.v);
      // Slow over the last approach_velocity_scaling_dist, but not creeping until the end.
      if (d < params.approach_velocity_scaling_dist - 0.05) {
        EXPECT_LT(r.cmd.v, params.desired_linear_vel * d / params.approach_velocity_scaling_dist +
                               params.limits.acc_lim_x * loop.dt + 1e-9);
      }
      if (d > 0.03 && d < 0.3) {
        EXPECT_GE(r.cmd.v, params.min_approach_linear_velocity - 1e-9) << "at " << d << " m";
      }
    }
    EXPECT_GT(fastest, 0.35);
    EXPECT_LT(toGoal(), 0.05);
    EXPECT_EQ(r.cmd.v, 0.0);
    EXPECT_NEAR(r.cmd.w, 0.0, 1e-9);
    EXPECT_FALSE(loop.touched);
  }
}

TEST(Rpp, SlowsNearObstacles) {
  nav::RppParams params;
  nav::RppController rpp(params);
  // A wall alongside, 0.25 m from the axle: the proximity rule, d / cost_scaling_dist.
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::Costmap cm = emptyMap();
    setLethal(&cm, -2.0, 0.25, 4.0, 0.4);
    nav::inflate(cm, nav::inscribedRadius(fp), nav::InflationParams{});
    nav::ControlInput in;
    in.costmap = &cm;
    in.footprint = fp;
    in.path = polyline({{0.0, 0.0}, {3.0, 0.0}});
    in.goal = in.path.back();
    const double d = rpp.obstacleDistance(in);
    // The centred robot: its axle's distance; the off-centre one: inscribed radius (0.1 m) +
    // its side's clearance (0.095 m).
    EXPECT_GT(d, 0.15);
    EXPECT_LT(d, 0.28);
    in.velocity = {params.desired_linear_vel * d / params.cost_scaling_dist, 0.0};
    const nav::ControlResult r = rpp.computeVelocity(in);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_NEAR(r.cmd.v, params.desired_linear_vel * d / params.cost_scaling_dist, 1e-9);
  }
  // A post ahead on the left, clear of the path: the off-centre robot's nose passes 0.11 m from
  // it (slow down), the centred robot's front 0.22 m (no need). The axle is far from it.
  for (const auto& [name, fp] : footprints()) {
    SCOPED_TRACE(name);
    nav::Costmap cm = emptyMap();
    setLethal(&cm, 0.4, 0.25, 0.5, 0.35);
    nav::inflate(cm, nav::inscribedRadius(fp), nav::InflationParams{});
    nav::ControlInput in;
    in.costmap = &cm;
    in.footprint = fp;
    in.path = polyline({{0.0, 0.0}, {3.0, 0.0}});
    in.goal = in.path.back();
    in.velocity = {0.4, 0.0};
    const nav::ControlResult r = rpp.computeVelocity(in);
    ASSERT_TRUE(r.ok) << r.reason;
    if (std::string(name) == "centred") {
      EXPECT_NEAR(r.cmd.v, 0.4, 1e-9);
    } else {
      EXPECT_LT(r.cmd.v, 0.38);
      EXPECT_GT(r.cmd.v, 0.3);
    }
  }
}

TEST(Rpp, NeverExceedsALimitOnRandomPaths) {
  for (const auto& [name, fp] : footprints()) {
    for (unsigned seed = 1; seed <= 12; ++seed) {
      SCOPED_TRACE(std::string(name) + ", seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      std::uniform_real_distribution<double> unit(0.0, 1.0);
      nav::RppParams params;
      params.limits.max_vel_x = 0.3 + 0.4 * unit(rng);
      params.desired_linear_vel = params.limits.max_vel_x * (0.6 + 0.6 * unit(rng));
      params.limits.max_vel_theta = 0.8 + 1.5 * unit(rng);
      params.limits.acc_lim_x = 0.5 + 2.0 * unit(rng);
      params.limits.acc_lim_theta = 1.0 + 3.0 * unit(rng);
      params.use_velocity_scaled_lookahead_dist = unit(rng) < 0.7;
      nav::RppController rpp(params);
      const nav::VelocityLimits& lim = params.limits;
      std::vector<std::pair<double, double>> points{{0.0, 0.0}};
      for (int i = 0; i < 4; ++i) {
        const double a = 2.0 * M_PI * unit(rng), len = 0.5 + 2.0 * unit(rng);
        points.push_back({std::clamp(points.back().first + len * std::cos(a), -3.5, 3.5),
                          std::clamp(points.back().second + len * std::sin(a), -3.5, 3.5)});
      }
      Loop loop;
      loop.fp = fp;
      loop.path = polyline(points);
      loop.pose = {0.0, 0.0, 2.0 * M_PI * unit(rng) - M_PI};
      const Pose2 goal = loop.path.back();
      for (int k = 0; k < 600; ++k) {
        const nav::Twist2 before = loop.velocity;
        const nav::ControlResult r = loop.step(rpp);
        ASSERT_TRUE(r.ok) << r.reason;
        ASSERT_TRUE(std::isfinite(r.cmd.v) && std::isfinite(r.cmd.w));
        ASSERT_LE(r.cmd.v, lim.max_vel_x + 1e-12);
        ASSERT_GE(r.cmd.v, lim.min_vel_x - 1e-12);
        ASSERT_LE(std::fabs(r.cmd.w), lim.max_vel_theta + 1e-12);
        ASSERT_LE(std::fabs(r.cmd.v - before.v), lim.acc_lim_x * loop.dt + 1e-9);
        ASSERT_LE(std::fabs(r.cmd.w - before.w), lim.acc_lim_theta * loop.dt + 1e-9);
        for (const Pose2& p : r.local_plan) {
          ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw));
        }
        if (r.cmd.v == 0.0 && r.cmd.w == 0.0 && loop.path.size() == 1) break;
      }
      // And it gets there.
      EXPECT_LT(std::hypot(goal.x - loop.pose.x, goal.y - loop.pose.y), 0.05);
    }
  }
}
