// Bullet physics: rays hit what reaches their height, walls stop the robot.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "sim_fixtures.hpp"
#include "whereami/sim/physics.hpp"
#include "whereami/sim/world.hpp"

using namespace whereami::sim;
using whereami::geometry::Pose2;
using whereami::sim::testing::box;
using whereami::sim::testing::shippedRobot;
using whereami::sim::testing::wallAtTwo;

TEST(Physics, RayHitsTheWallFaceAtItsDistance) {
  Physics p(wallAtTwo(), shippedRobot("benchmark"));
  const double f = p.rayCast({0, 0, 0.5}, {10, 0, 0.5});
  EXPECT_NEAR(f * 10.0, 2.0, 1e-3);
  // Slanted ray: the face is hit at x = 2, so the distance is 2 / cos(a).
  const double a = 0.5;
  const double g = p.rayCast({0, 0, 0.5}, {10 * std::cos(a), 10 * std::sin(a), 0.5});
  EXPECT_NEAR(g * 10.0, 2.0 / std::cos(a), 1e-3);
  EXPECT_GT(p.rayCast({0, 0, 0.5}, {-10, 0, 0.5}), 1.0);  // nothing behind
}

TEST(Physics, RayPassesOverALowSolidAndNeverHitsTheRobot) {
  Scene s = wallAtTwo();
  s.solids.push_back(box("low", 1.0, 0.0, 0.2, 0.6, 0.25));
  Physics p(s, shippedRobot("benchmark"));
  p.setPose(Pose2{0.0, 0.0, 0.0});
  EXPECT_NEAR(p.rayCast({0, 0, 0.2}, {10, 0, 0.2}) * 10, 0.9, 1e-3);  // below 0.25: hits it
  EXPECT_NEAR(p.rayCast({0, 0, 0.3}, {10, 0, 0.3}) * 10, 2.0, 1e-3);  // above: over it
  // From inside the robot's own body outwards: the robot is not an obstacle to its sensors.
  EXPECT_NEAR(p.rayCast({-0.3, 0, 0.1}, {9.7, 0, 0.1}) * 10, 1.2, 1e-3);
}

TEST(Physics, ExactRayTestsAgreeWithBulletsOnTheShippedWorlds) {
  // 20,000 seeded rays at laser heights through both shipped worlds (map walls, boxes,
  // rotated boxes, cylinders, a low bench): the same hits, at the same distances.
  for (const char* file : {"worlds/arena.yaml", "worlds/office.yaml"}) {
    const World world = loadWorld(std::string(WHEREAMI_SOURCE_DIR) + "/" + file);
    const Scene scene = buildScene(world);
    const Physics p(scene, shippedRobot("benchmark"), PhysicsParams{});
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int hits = 0;
    for (int i = 0; i < 10000; ++i) {
      const Eigen::Vector3d from(world.spawn.x + 8.0 * (u(rng) - 0.5),
                                 world.spawn.y + 8.0 * (u(rng) - 0.5), 0.05 + 0.4 * u(rng));
      const double a = 2.0 * M_PI * u(rng);
      const Eigen::Vector3d to = from + 30.0 * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
      const double exact = p.rayCast(from, to), bullet = p.rayCastBullet(from, to);
      SCOPED_TRACE(std::string(file) + " ray " + std::to_string(i));
      if (bullet > 1.0) {
        EXPECT_GT(exact, 1.0);
      } else {
        ++hits;
        EXPECT_NEAR(exact * 30.0, bullet * 30.0, 1e-3);
      }
    }
    EXPECT_GT(hits, 5000) << file;
  }
}

TEST(Physics, DrivesStraightWithoutObstacles) {
  Physics p(wallAtTwo(), shippedRobot("benchmark"));
  p.setPose(Pose2{-3.0, 0.0, M_PI});
  for (int i = 0; i < 500; ++i) p.step(0.4, 0.0, 0.002);
  const Pose2 q = p.pose();
  EXPECT_NEAR(q.x, -3.4, 1e-9);
  EXPECT_NEAR(q.y, 0.0, 1e-9);
  EXPECT_FALSE(p.inContact());
}

TEST(Physics, ArcFollowsTheCircle) {
  Physics p(Scene{}, shippedRobot("benchmark"));
  p.setPose(Pose2{0.0, 0.0, 0.0});
  // v = 0.5 m/s, w = 0.5 rad/s: a circle of radius 1 about (0, 1); after pi seconds, a
  // quarter turn, at (1, 1) heading +y.
  const int n = 1000;
  for (int i = 0; i < n; ++i) p.step(0.5, 0.5, M_PI / n);
  const Pose2 q = p.pose();
  EXPECT_NEAR(q.x, 1.0, 1e-5);
  EXPECT_NEAR(q.y, 1.0, 1e-5);
  EXPECT_NEAR(q.yaw, M_PI / 2, 1e-9);
}

TEST(Physics, WallStopsTheRobot) {
  const RobotModel robot = shippedRobot("benchmark");
  Physics p(wallAtTwo(), robot);
  p.setPose(Pose2{0.0, 0.0, 0.0});
  bool touched = false;
  for (int i = 0; i < 5000; ++i) {  // 10 s at 0.5 m/s would be 5 m
    p.step(0.5, 0.0, 0.002);
    touched = touched || p.inContact();
  }
  EXPECT_TRUE(touched);
  EXPECT_TRUE(p.inContact());
  EXPECT_EQ(p.contactWith(), "wall");
  // Front-most point of the benchmark robot: the camera cube, 0.25 m ahead of the axle.
  double front = 0.0;
  for (const auto& part : robot.collision)
    front = std::max(front, part.pose_in_base.translation().x() + part.size.x() / 2);
  EXPECT_NEAR(p.pose().x, 2.0 - front, 0.01);
  EXPECT_NEAR(p.pose().y, 0.0, 0.01);
}

TEST(Physics, RejectsASubStepTravelOutsideItsRange) {
  for (const double travel : {0.0, -0.001, 0.02, std::nan("")}) {
    PhysicsParams params;
    params.max_step_travel = travel;
    try {
      Physics p(wallAtTwo(), shippedRobot("benchmark"), params);
      ADD_FAILURE() << "accepted max_step_travel " << travel;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("max_step_travel"), std::string::npos) << e.what();
    }
  }
  PhysicsParams params;
  params.max_step_travel = 0.01;  // the upper end is allowed
  EXPECT_NO_THROW(Physics(wallAtTwo(), shippedRobot("benchmark"), params));
}
