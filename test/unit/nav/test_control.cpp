// The DWA controller and the shared arrival logic, in closed loop with a perfect unicycle on
// hand-built costmaps: it follows A*'s plan to the goal, never touches a lethal cell, never
// exceeds its limits, and stops before an obstacle across its path.
#include <gtest/gtest.h>

#include <cmath>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/dwa.hpp"
#include "whereami/nav/layers.hpp"

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

namespace {

// Inflated to at least the circumscribed radius, as the node's global costmap is.
nav::Costmap room(const nav::Footprint& fp) {
  nav::Costmap c(120, 80, 0.05, 0.0, 0.0, nav::kFreeSpace);
  for (int x = 0; x < 120; ++x) c.at(x, 0) = c.at(x, 79) = nav::kLethal;
  for (int y = 0; y < 80; ++y) c.at(0, y) = c.at(119, y) = nav::kLethal;
  for (int y = 0; y < 50; ++y) c.at(60, y) = nav::kLethal;
  nav::inflate(c, nav::inscribedRadius(fp), {nav::planningInflationRadius(fp, 0.05, 0.3), 10.0});
  return c;
}

Pose2 integrate(const Pose2& p, const nav::Twist2& u, double dt) {
  Pose2 q = p;
  q.x += u.v * dt * std::cos(p.yaw + 0.5 * u.w * dt);
  q.y += u.v * dt * std::sin(p.yaw + 0.5 * u.w * dt);
  q.yaw = whereami::geometry::normalizeAngle(p.yaw + u.w * dt);
  return q;
}

const nav::Footprint kBenchmark = {{-0.2, -0.155}, {0.2, -0.155}, {0.2, 0.155}, {-0.2, 0.155}};
const nav::Footprint kAlternative = {{-0.1, -0.155}, {0.35, -0.155}, {0.35, 0.155}, {-0.1, 0.155}};

}  // namespace

class DwaClosedLoop : public ::testing::TestWithParam<int> {};

TEST_P(DwaClosedLoop, FollowsThePlanToTheGoalWithinLimits) {
  const nav::Footprint fp = GetParam() == 0 ? kBenchmark : kAlternative;
  const nav::Costmap c = room(fp);
  const Pose2 goal{5.0, 1.0, -M_PI / 2};
  Pose2 robot{1.0, 1.0, M_PI / 2};
  nav::AStarParams ap;
  ap.inflation_radius = nav::planningInflationRadius(fp, 0.05, 0.3);
  const auto plan = nav::AStarPlanner(ap).plan(c, fp, robot, goal);
  ASSERT_TRUE(plan.ok) << plan.reason;
  nav::DwaParams p;
  nav::DwaController dwa(p);
  nav::GoalApproach approach;
  nav::Twist2 vel;
  const double dt = 0.1;
  bool arrived = false;
  for (int k = 0; k < 1200 && !arrived; ++k) {
    nav::Twist2 cmd;
    if (approach.positionReached(robot, goal)) {
      if (approach.yawReached(robot, goal)) {
        arrived = true;
        break;
      }
      cmd = approach.rotateCommand(robot, goal, vel, p.limits, dt);
    } else {
      nav::ControlInput in;
      in.costmap = &c;
      in.footprint = fp;
      in.pose = robot;
      in.velocity = vel;
      in.path = nav::prunePath(plan.path, robot);
      in.goal = goal;
      in.dt = dt;
      const auto r = dwa.computeVelocity(in);
      ASSERT_TRUE(r.ok) << "step " << k << ": " << r.reason;
      cmd = r.cmd;
    }
    ASSERT_LE(cmd.v, p.limits.max_vel_x + 1e-9);
    ASSERT_GE(cmd.v, p.limits.min_vel_x - 1e-9);
    ASSERT_LE(std::fabs(cmd.w), p.limits.max_vel_theta + 1e-9);
    ASSERT_LE(std::fabs(cmd.v - vel.v), p.limits.acc_lim_x * dt + 1e-9);
    ASSERT_LE(std::fabs(cmd.w - vel.w), p.limits.acc_lim_theta * dt + 1e-9);
    vel = cmd;
    robot = integrate(robot, cmd, dt);
    ASSERT_LT(nav::footprintCost(c, fp, robot), nav::kLethal)
        << "collided at step " << k << " (" << robot.x << ", " << robot.y << ")";
  }
  ASSERT_TRUE(arrived);
  EXPECT_LT(std::hypot(robot.x - goal.x, robot.y - goal.y), 0.05);
  EXPECT_LT(std::fabs(whereami::geometry::normalizeAngle(robot.yaw - goal.yaw)), 0.05);
}

INSTANTIATE_TEST_SUITE_P(BothRobots, DwaClosedLoop, ::testing::Values(0, 1));

TEST(Dwa, StopsBeforeAnObstacleAcrossThePath) {
  const nav::Footprint fp = kBenchmark;
  nav::Costmap c(80, 40, 0.05, 0.0, 0.0, nav::kFreeSpace);
  for (int y = 0; y < 40; ++y) c.at(50, y) = nav::kLethal;  // a wall across at x = 2.5
  nav::inflate(c, nav::inscribedRadius(fp), {0.3, 10.0});
  nav::Path path;
  for (int i = 0; i <= 70; ++i) path.push_back({0.3 + 0.05 * i, 1.0, 0.0});
  nav::DwaController dwa({});
  Pose2 robot{0.3, 1.0, 0.0};
  nav::Twist2 vel;
  int refused = 0;
  for (int k = 0; k < 300; ++k) {
    nav::ControlInput in;
    in.costmap = &c;
    in.footprint = fp;
    in.pose = robot;
    in.velocity = vel;
    in.path = nav::prunePath(path, robot);
    in.goal = path.back();
    const auto r = dwa.computeVelocity(in);
    nav::Twist2 cmd = r.ok ? r.cmd : nav::Twist2{};
    if (!r.ok) {
      ++refused;
      // No valid command: the caller stops, braking within the limits.
      cmd = nav::clampToLimits({}, vel, nav::VelocityLimits{}, 0.1);
    }
    vel = cmd;
    robot = integrate(robot, cmd, 0.1);
    ASSERT_LT(nav::footprintCost(c, fp, robot), nav::kLethal) << "step " << k;
  }
  EXPECT_LT(robot.x + 0.2, 2.5);
  EXPECT_LT(std::fabs(vel.v), 0.05) << "it came to rest";
}

TEST(Controller, ClampRespectsLimitsAndNeverNaN) {
  nav::VelocityLimits l;
  const auto c = nav::clampToLimits({10.0, -10.0}, {0.0, 0.0}, l, 0.1);
  EXPECT_NEAR(c.v, l.acc_lim_x * 0.1, 1e-12);
  EXPECT_NEAR(c.w, -l.acc_lim_theta * 0.1, 1e-12);
  const auto n = nav::clampToLimits({NAN, NAN}, {0.0, 0.0}, l, 0.1);
  EXPECT_TRUE(std::isfinite(n.v));
  EXPECT_TRUE(std::isfinite(n.w));
  nav::VelocityLimits bad;
  bad.max_vel_x = -1.0;
  EXPECT_THROW(nav::validate(bad), std::invalid_argument);
}

TEST(GoalApproach, LatchesThenTurns) {
  nav::GoalApproach a({0.05, 0.05, true});
  const Pose2 goal{1.0, 0.0, M_PI / 2};
  EXPECT_FALSE(a.positionReached({0.9, 0.0, 0.0}, goal));
  EXPECT_FALSE(a.positionReached({0.96, 0.0, 0.0}, goal)) << "within tolerance, still closing";
  EXPECT_TRUE(a.positionReached({0.98, 0.0, 0.0}, goal)) << "within half the tolerance";
  EXPECT_TRUE(a.positionReached({0.9, 0.0, 0.0}, goal)) << "latched";
  const auto cmd = a.rotateCommand({1.0, 0.0, 0.0}, goal, {}, nav::VelocityLimits{}, 0.1);
  EXPECT_EQ(cmd.v, 0.0);
  EXPECT_GT(cmd.w, 0.0);
  EXPECT_TRUE(a.yawReached({1.0, 0.0, M_PI / 2 - 0.04}, goal));
  // Within the tolerance but short of the aim (0.4 of it): it still turns, and stops there.
  EXPECT_FALSE(a.yawAimed({1.0, 0.0, M_PI / 2 - 0.04}, goal));
  EXPECT_GT(a.rotateCommand({1.0, 0.0, M_PI / 2 - 0.04}, goal, {}, nav::VelocityLimits{}, 0.1).w,
            0.0);
  EXPECT_TRUE(a.yawAimed({1.0, 0.0, M_PI / 2 - 0.015}, goal));
  EXPECT_EQ(a.rotateCommand({1.0, 0.0, M_PI / 2 - 0.015}, goal, {}, nav::VelocityLimits{}, 0.1).w,
            0.0);
}
