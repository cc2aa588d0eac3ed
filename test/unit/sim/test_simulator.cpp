// The simulation loop: odometry vs ground truth, repeatability, teleport, collisions, laser.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "sim_fixtures.hpp"
#include "whereami/sim/simulator.hpp"
#include "whereami/sim/world.hpp"

using namespace whereami::sim;
using whereami::geometry::Pose2;
using whereami::sim::testing::box;
using whereami::sim::testing::shippedRobot;
using whereami::sim::testing::wallAtTwo;

namespace {

SimulatorParams quiet() {
  SimulatorParams p;
  p.laser.noise_stddev = 0.0;
  p.odometry = OdometryErrors{};
  return p;
}

/// A scripted drive: (until time, v, w) segments.
struct Segment {
  double until, v, w;
};
const std::vector<Segment> kScript = {
    {2.0, 0.3, 0.0}, {4.0, 0.3, 0.6}, {5.0, 0.0, -1.0}, {8.0, 0.25, -0.3}, {10.0, 0.4, 0.2}};

void drive(Simulator* sim, const std::vector<Segment>& script,
           std::vector<Pose2>* truth = nullptr) {
  for (const auto& seg : script) {
    while (sim->time() < seg.until - 1e-9) {
      sim->command(seg.v, seg.w);
      sim->step();
      if (truth) truth->push_back(sim->truePose());
    }
  }
}

Scene openSpace() {
  Scene s;
  s.solids.push_back(box("far", 50.0, 0.0, 1.0, 1.0, 1.0));
  return s;
}

}  // namespace

TEST(Simulator, NoiseFreeOdometryEqualsGroundTruth) {
  for (const std::string robot : {"benchmark", "alternative"}) {
    SCOPED_TRACE(robot);
    const Pose2 spawn{1.0, -2.0, 0.7};
    Simulator sim(openSpace(), shippedRobot(robot), quiet(), spawn);
    drive(&sim, kScript);
    const Pose2 truth_in_odom = spawn.inverse().compose(sim.truePose());
    const Pose2& odom = sim.odometry().pose();
    EXPECT_NEAR(odom.x, truth_in_odom.x, 1e-6);
    EXPECT_NEAR(odom.y, truth_in_odom.y, 1e-6);
    EXPECT_NEAR(odom.yaw, truth_in_odom.yaw, 1e-6);
    // and it moved: the script covers a few metres
    EXPECT_GT(std::hypot(truth_in_odom.x, truth_in_odom.y), 1.5);
  }
}

TEST(Simulator, NoisyOdometryDriftsFromGroundTruth) {
  SimulatorParams p = quiet();
  p.odometry.slip_stddev = 0.05;
  p.odometry.left_radius_error = 0.01;
  Simulator sim(openSpace(), shippedRobot("benchmark"), p, Pose2{});
  drive(&sim, kScript);
  const Pose2 t = sim.truePose(), o = sim.odometry().pose();
  EXPECT_GT(std::hypot(t.x - o.x, t.y - o.y), 0.005);
}

TEST(Simulator, SameSeedSameRunDifferentSeedDifferentNoise) {
  SimulatorParams p;  // default noise on
  p.odometry.slip_stddev = 0.02;
  p.seed = 7;
  const auto run = [&](std::uint64_t seed, std::vector<Pose2>* truth, std::vector<float>* scan,
                       Pose2* odom) {
    SimulatorParams q = p;
    q.seed = seed;
    Simulator sim(wallAtTwo(), shippedRobot("benchmark"), q, Pose2{-1.0, 0.0, 0.0});
    drive(&sim, kScript, truth);
    sim.scan(scan);
    *odom = sim.odometry().pose();
  };
  std::vector<Pose2> t1, t2, t3;
  std::vector<float> s1, s2, s3;
  Pose2 o1, o2, o3;
  run(7, &t1, &s1, &o1);
  run(7, &t2, &s2, &o2);
  run(8, &t3, &s3, &o3);
  ASSERT_EQ(t1.size(), t2.size());
  for (std::size_t i = 0; i < t1.size(); ++i) {
    ASSERT_EQ(t1[i].x, t2[i].x) << i;
    ASSERT_EQ(t1[i].y, t2[i].y) << i;
    ASSERT_EQ(t1[i].yaw, t2[i].yaw) << i;
  }
  ASSERT_EQ(s1.size(), s2.size());
  for (std::size_t i = 0; i < s1.size(); ++i) {
    if (!std::isnan(s1[i])) {
      ASSERT_EQ(s1[i], s2[i]) << i;
    }
  }
  EXPECT_EQ(o1.x, o2.x);
  EXPECT_NE(o1.x, o3.x);  // another seed, other noise
}

TEST(Simulator, SkippedScansDoNotShiftTheNoiseOfLaterOnes) {
  SimulatorParams p;  // laser noise on
  Simulator every(wallAtTwo(), shippedRobot("benchmark"), p, Pose2{});
  Simulator last_only(wallAtTwo(), shippedRobot("benchmark"), p, Pose2{});
  std::vector<float> a, b;
  for (int i = 0; i < 500; ++i) {
    if (every.step() & Simulator::kLaser) every.scan(&a);
    last_only.step();
  }
  last_only.scan(&b);
  ASSERT_EQ(a.size(), b.size());
  int finite = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::isfinite(a[i])) {
      ++finite;
      EXPECT_EQ(a[i], b[i]) << i;
    }
  }
  EXPECT_GT(finite, 10);
  // and the noise is there: a later scan of the same still scene differs
  every.step();
  every.scan(&b);
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i)
    differs = differs || (std::isfinite(a[i]) && a[i] != b[i]);
  EXPECT_TRUE(differs);
}

TEST(Simulator, TeleportMovesGroundTruthNotOdometry) {
  Simulator sim(openSpace(), shippedRobot("benchmark"), quiet(), Pose2{});
  drive(&sim, {{1.0, 0.3, 0.0}});
  const Pose2 odom_before = sim.odometry().pose();
  std::string why = "untouched";
  EXPECT_TRUE(sim.teleport(Pose2{5.0, 3.0, 1.0}, &why));
  EXPECT_EQ(why, "untouched");
  EXPECT_NEAR(sim.truePose().x, 5.0, 1e-12);
  EXPECT_NEAR(sim.truePose().y, 3.0, 1e-12);
  EXPECT_NEAR(sim.truePose().yaw, 1.0, 1e-12);
  EXPECT_EQ(sim.leftWheelSpeed(), 0.0);  // at rest
  EXPECT_EQ(sim.rightWheelSpeed(), 0.0);
  sim.step();
  // Odometry was not told, and the wheels stand still: not a bit of it moves.
  EXPECT_EQ(sim.odometry().pose().x, odom_before.x);
  EXPECT_EQ(sim.odometry().pose().y, odom_before.y);
  EXPECT_EQ(sim.odometry().pose().yaw, odom_before.yaw);
  EXPECT_NEAR(sim.truePose().x, 5.0, 1e-12);
}

TEST(Simulator, DrivingIntoAWallCountsOneCollisionAndStops) {
  Simulator sim(wallAtTwo(), shippedRobot("benchmark"), quiet(), Pose2{});
  drive(&sim, {{10.0, 0.5, 0.0}});
  EXPECT_EQ(sim.collisions(), 1u);
  EXPECT_TRUE(sim.inContact());
  EXPECT_NEAR(sim.truePose().x, 1.75, 0.01);
  // The wheels slipped against the wall: odometry ran ahead of the truth.
  EXPECT_GT(sim.odometry().pose().x, sim.truePose().x + 1.0);
}

TEST(Simulator, CommandTimeoutStopsTheRobot) {
  Simulator sim(openSpace(), shippedRobot("benchmark"), quiet(), Pose2{});
  sim.command(0.3, 0.0);
  while (sim.time() < 3.0) sim.step();  // no command after t = 0
  double v, w;
  sim.trueTwist(&v, &w);
  EXPECT_NEAR(v, 0.0, 1e-12);
  EXPECT_LT(sim.truePose().x, 0.3 * 0.5 + 0.05);  // moved for about cmd_timeout
}

TEST(Simulator, SensorsAreDueAtTheirRates) {
  Simulator sim(openSpace(), shippedRobot("benchmark"), quiet(), Pose2{});
  int odom = 0, laser = 0, camera = 0;
  while (sim.time() < 10.0 - 1e-9) {
    const unsigned due = sim.step();
    odom += (due & Simulator::kOdom) != 0;
    laser += (due & Simulator::kLaser) != 0;
    camera += (due & Simulator::kCamera) != 0;
  }
  EXPECT_EQ(odom, 500);
  EXPECT_EQ(laser, 100);
  EXPECT_EQ(camera, 100);
}

TEST(Simulator, LaserSeesTheWallAndLowObstaclesDependOnMountHeight) {
  Scene s = wallAtTwo();
  s.solids.push_back(box("low", 1.0, -0.8, 0.3, 0.3, 0.25));  // below the alternative's laser
  for (const std::string robot : {"benchmark", "alternative"}) {
    SCOPED_TRACE(robot);
    SimulatorParams p = quiet();
    Simulator sim(s, shippedRobot(robot), p, Pose2{0.0, 0.0, 0.0});
    std::vector<float> r;
    sim.scan(&r);
    ASSERT_EQ(r.size(), 360u);
    const Eigen::Vector3d laser = sim.laserInMap().translation();
    // The beam closest to straight ahead.
    const double inc = p.laser.increment();
    const int ahead = static_cast<int>(std::lround((0.0 - p.laser.angle_min) / inc));
    const double a = p.laser.angle_min + ahead * inc;
    EXPECT_NEAR(r[ahead], (2.0 - laser.x()) / std::cos(a), 2e-3);
    // Beam towards the low box's near face centre (x = 0.85, y = -0.8).
    const double bearing = std::atan2(-0.8 - laser.y(), 0.85 - laser.x());
    const int k = static_cast<int>(std::lround((bearing - p.laser.angle_min) / inc));
    const bool sees_low = r[k] < 1.5;
    EXPECT_EQ(sees_low, robot == "benchmark") << r[k];
    // Straight behind is outside a 180 degree scan; to the side there is nothing: +inf.
    EXPECT_TRUE(std::isinf(r[0]) && r[0] > 0) << r[0];
  }
}

TEST(Simulator, DropoutsAreNaN) {
  SimulatorParams p = quiet();
  p.laser.dropout_probability = 1.0;
  Simulator sim(wallAtTwo(), shippedRobot("benchmark"), p, Pose2{});
  std::vector<float> r;
  sim.scan(&r);
  for (float v : r) EXPECT_TRUE(std::isnan(v));
}

TEST(Simulator, ResetReturnsToSpawnAndRestartsTheNoise) {
  SimulatorParams p;
  p.odometry.slip_stddev = 0.05;
  Simulator sim(openSpace(), shippedRobot("benchmark"), p, Pose2{1.0, 1.0, 0.0});
  drive(&sim, {{2.0, 0.3, 0.2}});
  std::vector<float> first;
  sim.scan(&first);
  sim.reset();
  EXPECT_NEAR(sim.truePose().x, 1.0, 1e-12);
  EXPECT_NEAR(sim.odometry().pose().x, 0.0, 1e-12);
  EXPECT_EQ(sim.collisions(), 0u);
  EXPECT_GT(sim.time(), 1.9);  // time keeps running forward
}

TEST(Simulator, InvalidParametersAreRejected) {
  SimulatorParams p;
  p.laser.beams = 0;
  EXPECT_THROW(Simulator(openSpace(), shippedRobot("benchmark"), p, Pose2{}),
               std::invalid_argument);
  p = SimulatorParams{};
  p.laser.range_max = 0.05;
  EXPECT_THROW(validate(p), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Collisions at top speed: no tunnelling, no overshoot, no bounce, no spin.
// ---------------------------------------------------------------------------------------------
namespace {

/// The largest map-frame x any point of the robot's collision geometry reaches at `pose`
/// (boxes and cylinders through their 8 corners, exact for the shipped robots' parts).
double maxX(const RobotModel& robot, const Pose2& pose) {
  const Eigen::Isometry3d base = Eigen::Translation3d(pose.x, pose.y, 0.0) *
                                 Eigen::AngleAxisd(pose.yaw, Eigen::Vector3d::UnitZ());
  double best = -1e9;
  for (const auto& part : robot.collision) {
    const Eigen::Isometry3d t = base * part.pose_in_base;
    const Eigen::Vector3d half = part.size / 2;
    if (part.type == CollisionPart::Type::kSphere) {
      best = std::max(best, t.translation().x() + half.x());
      continue;
    }
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner((k & 1 ? 1 : -1) * half.x(), (k & 2 ? 1 : -1) * half.y(),
                                   (k & 4 ? 1 : -1) * half.z());
      best = std::max(best, (t * corner).x());
    }
  }
  return best;
}

/// A wall one map cell (0.05 m) thick as the map extrusion builds it: near face at x = 2.
Scene mapWallAtTwo() {
  using whereami::map::OccupancyGrid;
  OccupancyGrid grid(200, 80, 0.05, Pose2{-5.0, -2.0, 0.0}, OccupancyGrid::kFree);
  for (int cy = 0; cy < grid.height(); ++cy) grid.at(140, cy) = OccupancyGrid::kOccupied;
  Scene s;
  s.solids = extrudeOccupied(grid, 1.0, Colour{});
  return s;
}

/// A solid plate 1 cm thick: near face at x = 2.
Scene plateAtTwo() {
  Scene s;
  s.solids.push_back(box("plate", 2.005, 0.0, 0.01, 4.0, 1.0));
  return s;
}

constexpr double kFace = 2.0;  // the near face of both

double topSpeed(const RobotModel& robot) { return robot.max_wheel_speed * robot.wheel_radius; }

SimulatorParams atRate(double physics_rate) {
  SimulatorParams p = quiet();
  p.physics_rate = physics_rate;
  return p;
}

struct Impact {
  bool touched = false;
  double speed_at_contact = 0.0;  ///< m/s, true body speed the step before the first contact
  double max_beyond = -1e9;       ///< m, furthest the robot ever got past the face (> 0: beyond)
  double final_gap = 0.0;         ///< m, face - front at the end
  double bounce = 0.0;            ///< m, largest step back from the furthest front after contact
  double max_yaw = 0.0;           ///< rad, largest |yaw| (it started at 0)
  double max_y = 0.0;             ///< m, largest sideways drift (it started at 0)
};

/// Drive the robot at +x, commanding its top speed (the URDF's wheel speed limit), from its
/// front `run_up` m short of the face (3 m: enough to reach top speed at the default 1 m/s^2),
/// and keep pushing for 1.5 s after the first contact.
Impact hitAtTopSpeed(const Scene& scene, const RobotModel& robot, double physics_rate,
                     double run_up) {
  Simulator sim(scene, robot, atRate(physics_rate),
                Pose2{kFace - run_up - maxX(robot, Pose2{}), 0.0, 0.0});
  Impact r;
  double furthest = -1e9, contact_time = -1.0;
  while (sim.time() < 8.0 && (contact_time < 0.0 || sim.time() < contact_time + 1.5)) {
    sim.command(topSpeed(robot), 0.0);
    double v, w;
    sim.trueTwist(&v, &w);
    sim.step();
    const Pose2 q = sim.truePose();
    const double front = maxX(robot, q);
    if (sim.inContact() && !r.touched) {
      r.touched = true;
      r.speed_at_contact = v;
      contact_time = sim.time();
    }
    r.max_beyond = std::max(r.max_beyond, front - kFace);
    if (r.touched) {
      furthest = std::max(furthest, front);
      r.bounce = std::max(r.bounce, furthest - front);
    }
    r.max_yaw = std::max(r.max_yaw, std::abs(q.yaw));
    r.max_y = std::max(r.max_y, std::abs(q.y));
    r.final_gap = kFace - front;
  }
  return r;
}

}  // namespace

// Head-on at top speed into a wall one map cell thick and into a 1 cm plate, at the default
// and at the lowest allowed physics rate. Bullet's contacts are discrete: a robot that moves
// 4 cm per step (2 m/s at 50 Hz) would sink that deep, or put its camera through the plate.
// The run-up is varied over one 50 Hz step so the last step before the face falls anywhere.
TEST(Simulator, TopSpeedIntoThinSolidsStopsAtTheFaceWithoutBounceOrTurn) {
  struct Obstacle {
    std::string what;
    Scene scene;
    double thickness;
  };
  const std::vector<Obstacle> obstacles = {{"map wall", mapWallAtTwo(), 0.05},
                                           {"plate", plateAtTwo(), 0.01}};
  for (const auto& o : obstacles) {  // the obstacles are where and as thick as said
    const Physics probe(o.scene, shippedRobot("benchmark"));
    EXPECT_NEAR(probe.rayCast({0, 0, 0.1}, {10, 0, 0.1}) * 10, kFace, 1e-9) << o.what;
    EXPECT_NEAR(10 - probe.rayCast({10, 0, 0.1}, {0, 0, 0.1}) * 10, kFace + o.thickness, 1e-9)
        << o.what;
  }
  const double travel = PhysicsParams{}.max_step_travel;  // the deepest a contact may start
  for (const std::string name : {"benchmark", "alternative"}) {
    const RobotModel robot = shippedRobot(name);
    for (const auto& o : obstacles) {
      for (const double rate : {SimulatorParams{}.physics_rate, 50.0}) {
        for (int k = 0; k < 8; ++k) {
          SCOPED_TRACE(name + " into the " + o.what + " at " + std::to_string(rate) +
                       " Hz, run-up offset " + std::to_string(k * 5) + " mm");
          const Impact r = hitAtTopSpeed(o.scene, robot, rate, 3.0 + k * 0.005);
          ASSERT_TRUE(r.touched);
          EXPECT_NEAR(r.speed_at_contact, topSpeed(robot), 1e-9) << "not at top speed";
          // (a) it stops at the face: never further past it than one sub-step's travel...
          EXPECT_LE(r.max_beyond, travel + 1e-9) << "got past the face";
          // ... and ends within 1 cm in front of it, pushing.
          EXPECT_LE(r.final_gap, 0.01) << "stopped short";
          EXPECT_GE(r.final_gap, -travel) << "ended past the face";
          // (b) no bounce back, no turn, no sideways drift from a head-on hit.
          EXPECT_LE(r.bounce, 0.01);
          EXPECT_LT(r.max_yaw, 0.01);
          EXPECT_LT(r.max_y, 0.01);
        }
      }
    }
  }
}

// Spinning on the spot at the top yaw rate (both wheels at their limit, opposite ways) with a
// flank 2 cm from the plate: the front sweeps 10+ cm per 50 Hz step, and must not cross it.
TEST(Simulator, TopYawRateNextToAPlateDoesNotPassThroughIt) {
  const double travel = PhysicsParams{}.max_step_travel;
  for (const std::string name : {"benchmark", "alternative"}) {
    const RobotModel robot = shippedRobot(name);
    for (const double rate : {SimulatorParams{}.physics_rate, 50.0}) {
      SCOPED_TRACE(name + " at " + std::to_string(rate) + " Hz");
      const Pose2 flank_on{0.0, 0.0, -M_PI / 2};
      Simulator sim(plateAtTwo(), robot, atRate(rate),
                    Pose2{kFace - 0.02 - maxX(robot, flank_on), 0.0, flank_on.yaw});
      double worst = -1e9;
      bool touched = false;
      while (sim.time() < 3.0) {
        sim.command(0.0, 100.0);  // clamped to the wheel speed limit
        sim.step();
        worst = std::max(worst, maxX(robot, sim.truePose()) - kFace);
        touched = touched || sim.inContact();
      }
      EXPECT_TRUE(sim.lastCommandClamped());
      EXPECT_TRUE(touched);
      EXPECT_LE(worst, travel + 1e-9) << "a corner got past the face";
    }
  }
}

// At top speed into the plate at 30 degrees: the leading corner hits first, the robot slews
// and scrapes along; nothing of it may cross the plate.
TEST(Simulator, TopSpeedAtAnAngleIntoAPlateDoesNotPassThroughIt) {
  const double travel = PhysicsParams{}.max_step_travel;
  for (const std::string name : {"benchmark", "alternative"}) {
    const RobotModel robot = shippedRobot(name);
    for (const double rate : {SimulatorParams{}.physics_rate, 50.0}) {
      SCOPED_TRACE(name + " at " + std::to_string(rate) + " Hz");
      const Pose2 start{0.0, -1.5, M_PI / 6};
      Simulator sim(plateAtTwo(), robot, atRate(rate), start);
      double worst = -1e9;
      bool touched = false;
      while (sim.time() < 5.0) {
        sim.command(topSpeed(robot), 0.0);
        sim.step();
        worst = std::max(worst, maxX(robot, sim.truePose()) - kFace);
        touched = touched || sim.inContact();
      }
      EXPECT_TRUE(touched);
      EXPECT_LE(worst, travel + 1e-9) << "a corner got past the face";
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Teleport into a solid.
// ---------------------------------------------------------------------------------------------

// A pose where the robot would stand in a wall is refused with the reason, and nothing about
// the simulation changes: it goes on bit for bit as a twin that was never asked.
TEST(Simulator, TeleportIntoAWallIsRefusedAndNothingMoves) {
  for (const std::string name : {"benchmark", "alternative"}) {
    SCOPED_TRACE(name);
    const RobotModel robot = shippedRobot(name);
    SimulatorParams p;  // noise on, so a reseeded or shifted stream would show
    p.odometry.slip_stddev = 0.05;
    Simulator sim(wallAtTwo(), robot, p, Pose2{});
    Simulator twin(wallAtTwo(), robot, p, Pose2{});
    drive(&sim, {{1.0, 0.3, 0.2}});
    drive(&twin, {{1.0, 0.3, 0.2}});
    const double front = maxX(robot, Pose2{});
    const double angled_front = maxX(robot, Pose2{0.0, 0.0, 0.5});
    const Pose2 in_the_wall[] = {
        {2.1, 0.0, 0.0},                         // standing in the middle of the wall
        {2.0 - front + 0.05, 0.0, 0.0},          // its front 5 cm deep
        {2.0 - front + 0.002, 0.0, 0.0},         // 2 mm deep: more than physics leaves
        {2.0 - 0.05, 1.0, M_PI / 2},             // sideways, its flank in the wall
        {2.0 - angled_front + 0.02, -1.9, 0.5},  // at an angle, a corner 2 cm deep
    };
    for (const Pose2& pose : in_the_wall) {
      SCOPED_TRACE(pose.x);
      std::string why;
      EXPECT_FALSE(sim.teleport(pose, &why));
      EXPECT_NE(why.find("overlaps solid 'wall'"), std::string::npos) << why;
    }
    std::string why;
    EXPECT_FALSE(sim.teleport(Pose2{std::nan(""), 0.0, 0.0}, &why));
    EXPECT_NE(why.find("finite"), std::string::npos) << why;
    EXPECT_FALSE(sim.teleport(Pose2{2.1, 0.0, 0.0}));  // no reason asked for: still refused

    const Pose2 before = sim.truePose();
    for (int i = 0; i < 300; ++i) {
      ASSERT_EQ(sim.truePose().x, twin.truePose().x) << i;
      ASSERT_EQ(sim.truePose().y, twin.truePose().y) << i;
      ASSERT_EQ(sim.truePose().yaw, twin.truePose().yaw) << i;
      ASSERT_EQ(sim.odometry().pose().x, twin.odometry().pose().x) << i;
      ASSERT_EQ(sim.leftWheelSpeed(), twin.leftWheelSpeed()) << i;
      ASSERT_EQ(sim.rightWheelSpeed(), twin.rightWheelSpeed()) << i;
      sim.command(0.3, 0.2);
      twin.command(0.3, 0.2);
      sim.step();
      twin.step();
    }
    // and it kept driving
    EXPECT_GT(std::hypot(sim.truePose().x - before.x, sim.truePose().y - before.y), 0.15);
  }
}

// Right up to the wall is free space: a pose with the front 0.5 mm short of the face (or as
// deep as the physics leaves a robot pushing the wall) is taken.
TEST(Simulator, TeleportRightUpToAWallIsAccepted) {
  for (const std::string name : {"benchmark", "alternative"}) {
    SCOPED_TRACE(name);
    const RobotModel robot = shippedRobot(name);
    const double front = maxX(robot, Pose2{});
    for (const double gap : {0.0005, -0.0005}) {
      Simulator sim(wallAtTwo(), robot, quiet(), Pose2{});
      std::string why;
      EXPECT_TRUE(sim.teleport(Pose2{2.0 - front - gap, 0.0, 0.0}, &why)) << gap << ": " << why;
      EXPECT_NEAR(sim.truePose().x, 2.0 - front - gap, 1e-12);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Reset: a replay from the start.
// ---------------------------------------------------------------------------------------------
namespace {

/// Everything a run gives out, step by step: what was due, the scans and odometry when due,
/// the true pose and contacts every step.
struct Record {
  std::vector<unsigned> due;
  std::vector<std::vector<float>> scans;
  std::vector<Pose2> odom, truth;
  std::vector<double> wheels;
  std::vector<std::uint64_t> collisions;
};

/// `steps` steps of a drive that runs into the wall and scrapes along it, the commands given
/// by the step count from the call (so the same after a reset as from the start).
Record record(Simulator* sim, int steps) {
  Record r;
  std::vector<float> ranges;
  for (int i = 0; i < steps; ++i) {
    if (i % 25 == 0) sim->command(0.6, i < 900 ? 0.05 : -0.8);  // cmd_vel at 20 Hz
    const unsigned due = sim->step();
    r.due.push_back(due);
    if (due & Simulator::kLaser) {
      sim->scan(&ranges);
      r.scans.push_back(ranges);
    }
    if (due & Simulator::kOdom) r.odom.push_back(sim->odometry().pose());
    r.truth.push_back(sim->truePose());
    r.wheels.push_back(sim->leftWheelAngle());
    r.wheels.push_back(sim->rightWheelAngle());
    r.collisions.push_back(sim->collisions());
  }
  return r;
}

bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

// After a reset the same commands at the same steps since the reset give the very same run as
// from the start, bit for bit: laser noise and dropouts, odometry slip, physics, contacts,
// and which sensors are due. The reset comes at a step that is no multiple of any sensor's
// period, in contact with the wall, with the wheels turning.
TEST(Simulator, ResetReplaysTheRunFromTheStartBitForBit) {
  SimulatorParams p;
  p.laser.noise_stddev = 0.02;
  p.laser.dropout_probability = 0.1;
  p.odometry.slip_stddev = 0.05;
  p.seed = 42;
  const RobotModel robot = shippedRobot("benchmark");
  struct Case {
    const char* what;
    Pose2 spawn;
    int steps;  // none a multiple of 10, 25 or 50
  };
  const Case cases[] = {
      {"0.85 m from the wall, hits it after ~1.5 s and scrapes along it", {0.9, 0.3, 0.1}, 1733},
      // Reset where it spawned, touching the wall (0.3 mm in, as the physics leaves it): Bullet's
      // contact caches from before the reset are still valid there and must not warm-start
      // the replay's contact solution.
      {"spawned touching the wall, pushing it", {2.0 + 0.0003 - maxX(robot, {}), 0.3, 0.0}, 733},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Simulator sim(wallAtTwo(), robot, p, c.spawn);
    const int n = c.steps;
    const Record first = record(&sim, n);
    ASSERT_TRUE(sim.inContact()) << "the reset should come while pushing the wall";
    ASSERT_GT(first.collisions.back(), 0u);
    sim.reset();
    const Record again = record(&sim, n);

    ASSERT_EQ(first.due, again.due);
    ASSERT_EQ(first.scans.size(), again.scans.size());
    int dropped = 0;
    for (std::size_t k = 0; k < first.scans.size(); ++k) {
      ASSERT_EQ(first.scans[k].size(), again.scans[k].size());
      for (std::size_t b = 0; b < first.scans[k].size(); ++b) {
        ASSERT_TRUE(sameBits(first.scans[k][b], again.scans[k][b]))
            << "scan " << k << " beam " << b << ": " << first.scans[k][b] << " vs "
            << again.scans[k][b];
        dropped += std::isnan(first.scans[k][b]);
      }
    }
    EXPECT_GT(dropped, 100);  // the dropouts were there to be replayed
    ASSERT_EQ(first.odom.size(), again.odom.size());
    for (std::size_t k = 0; k < first.odom.size(); ++k) {
      ASSERT_EQ(first.odom[k].x, again.odom[k].x) << k;
      ASSERT_EQ(first.odom[k].y, again.odom[k].y) << k;
      ASSERT_EQ(first.odom[k].yaw, again.odom[k].yaw) << k;
    }
    for (std::size_t k = 0; k < first.truth.size(); ++k) {
      ASSERT_EQ(first.truth[k].x, again.truth[k].x) << k;
      ASSERT_EQ(first.truth[k].y, again.truth[k].y) << k;
      ASSERT_EQ(first.truth[k].yaw, again.truth[k].yaw) << k;
    }
    EXPECT_EQ(first.wheels, again.wheels);
    EXPECT_EQ(first.collisions, again.collisions);
    EXPECT_NEAR(sim.time(), 2 * n * sim.stepSize(), 1e-9);  // time ran on through the reset
  }
}

// ---------------------------------------------------------------------------------------------
// Sensor rates must divide the physics rate.
// ---------------------------------------------------------------------------------------------

TEST(Simulator, SensorRatesThatDoNotDivideThePhysicsRateAreRejected) {
  struct Case {
    const char* name;  // as the message names it
    void (*set)(SimulatorParams*, double);
  };
  const Case cases[] = {
      {"odom_rate", [](SimulatorParams* p, double r) { p->odom_rate = r; }},
      {"laser rate", [](SimulatorParams* p, double r) { p->laser.rate = r; }},
      {"camera_rate", [](SimulatorParams* p, double r) { p->camera_rate = r; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    // 500 / 30 = 16.67 steps: was silently 17 steps, i.e. 29.4 Hz.
    for (const double rate : {30.0, 7.0, 499.0, 1000.0, 0.0, -10.0}) {
      SimulatorParams p;
      c.set(&p, rate);
      try {
        validate(p);
        ADD_FAILURE() << "accepted " << rate << " Hz";
      } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.rfind(std::string(c.name) + " ", 0), 0u) << what;
        if (rate > 0.0) {
          EXPECT_NE(what.find("physics_rate 500 Hz"), std::string::npos) << what;
        }
      }
      EXPECT_THROW(Simulator(openSpace(), shippedRobot("benchmark"), p, Pose2{}),
                   std::invalid_argument);
    }
    // The message says what would do.
    SimulatorParams p;
    c.set(&p, 30.0);
    try {
      validate(p);
      ADD_FAILURE() << "accepted 30 Hz";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("31.25 or 29.4118 Hz"), std::string::npos) << e.what();
    }
    // Rates that divide it are taken: every step, a third of the rate (not a round number of
    // Hz), and at the lowest physics rate.
    for (const auto& [physics, rate] :
         std::vector<std::pair<double, double>>{{500, 500}, {500, 500.0 / 3}, {50, 10}, {50, 50}}) {
      SimulatorParams q;
      q.physics_rate = physics;
      q.odom_rate = q.laser.rate = q.camera_rate = physics / 50;  // the others valid
      c.set(&q, rate);
      EXPECT_NO_THROW(validate(q)) << rate << " Hz at " << physics << " Hz";
    }
  }
  SimulatorParams p;
  p.physics_rate = std::numeric_limits<double>::infinity();
  EXPECT_THROW(validate(p), std::invalid_argument);
}

// The rates config/world.yaml ships (the node's defaults) pass, and are met exactly.
TEST(Simulator, ShippedWorldConfigRatesAreValid) {
  const YAML::Node c = YAML::LoadFile(std::string(WHEREAMI_SOURCE_DIR) + "/config/world.yaml");
  SimulatorParams p;
  p.physics_rate = c["physics_rate"].as<double>();
  p.odom_rate = c["odom_rate"].as<double>();
  p.laser.rate = c["laser"]["rate"].as<double>();
  p.camera_rate = c["camera"]["rate"].as<double>();
  EXPECT_NO_THROW(validate(p));
  Simulator sim(openSpace(), shippedRobot("benchmark"), p, Pose2{});
  int odom = 0, laser = 0, camera = 0;
  while (sim.time() < 10.0 - 1e-9) {
    const unsigned due = sim.step();
    odom += (due & Simulator::kOdom) != 0;
    laser += (due & Simulator::kLaser) != 0;
    camera += (due & Simulator::kCamera) != 0;
  }
  EXPECT_EQ(odom, std::lround(10 * p.odom_rate));
  EXPECT_EQ(laser, std::lround(10 * p.laser.rate));
  EXPECT_EQ(camera, std::lround(10 * p.camera_rate));
}

TEST(Simulator, NoReturnsAndSpuriousReturns) {
  SimulatorParams p = quiet();
  p.laser.no_return_probability = 1.0;
  {
    Simulator sim(wallAtTwo(), shippedRobot("benchmark"), p, Pose2{});
    std::vector<float> r;
    sim.scan(&r);
    for (float v : r) EXPECT_TRUE(std::isinf(v) && v > 0) << "glass everywhere: " << v;
  }
  p.laser.no_return_probability = 0.0;
  p.laser.spurious_probability = 1.0;
  Simulator clean(wallAtTwo(), shippedRobot("benchmark"), quiet(), Pose2{});
  Simulator dusty(wallAtTwo(), shippedRobot("benchmark"), p, Pose2{});
  std::vector<float> a, b;
  clean.scan(&a);
  dusty.scan(&b);
  int shorter = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_TRUE(std::isfinite(b[i])) << i;
    EXPECT_GE(b[i], p.laser.range_min - 1e-6);
    if (std::isfinite(a[i])) {
      EXPECT_LE(b[i], a[i] + 1e-5) << "a spurious return is never beyond the true one";
      shorter += b[i] < a[i] - 0.01;
    }
  }
  EXPECT_GT(shorter, 100);
}

TEST(Simulator, APersonWalksIntoTheScanAndWaitsForTheRobot) {
  // A person walking a loop across the robot's line of sight, 1 m ahead, and back.
  Scene s = wallAtTwo();
  Solid person = box("person", 1.0, -1.5, 0.5, 0.5, 1.7);
  person.shape = SolidShape::kCylinder;
  person.path = {{1.0, -1.5}, {1.0, 1.5}};
  person.speed = 1.0;
  s.solids.push_back(person);
  SimulatorParams p = quiet();
  Simulator sim(s, shippedRobot("benchmark"), p, Pose2{});
  std::vector<float> before, r;
  sim.scan(&before);
  const std::size_t ahead = before.size() / 2;
  EXPECT_GT(before[ahead], 1.5) << "at the start the wall, 2 m off, is what is ahead";
  while (sim.time() < 1.5) sim.step();  // it crosses y = 0 at t = 1.5
  sim.scan(&r);
  EXPECT_NEAR(r[ahead], 1.0 - 0.25 - shippedRobot("benchmark").laser_in_base.translation().x(),
              0.02)
      << "the person stands in front of the laser";
  // Standing in its way: the robot placed on the person's path; it waits short of it.
  Simulator blocked(s, shippedRobot("benchmark"), p, Pose2{1.0, 0.3, 0.0});
  while (blocked.time() < 6.0) blocked.step();
  EXPECT_EQ(blocked.collisions(), 0u) << "the person never walks into the robot";
  const Pose2 truth = blocked.truePose();
  EXPECT_NEAR(truth.x, 1.0, 1e-6) << "nor pushes it";
  EXPECT_NEAR(truth.y, 0.3, 1e-6);
}
