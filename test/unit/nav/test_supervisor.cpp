// The supervisor's transitions, in closed loop with a perfect unicycle and a simulated laser
// on hand-built maps: a goal reached; goals refused (non-finite, outside, in a wall); a closed
// room aborted at once; a robot boxed in runs its recoveries in order, then aborts with the
// reason; no progress triggers a recovery; pre-emption, cancel; no pose aborts after the
// timeout; a bump backs off and replans. Planning in a thread of its own (AsyncPlanner), with
// a planner that takes half a second: the control step never waits for it, a stale result
// (the goal changed, or was cancelled) is dropped, a planner that never answers ends in a
// recovery with the reason, and shutting down while it plans joins its thread.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/dwa.hpp"
#include "whereami/nav/supervisor.hpp"

namespace nav = whereami::nav;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;

namespace {

const nav::Footprint kBox = {{-0.2, -0.155}, {0.2, -0.155}, {0.2, 0.155}, {-0.2, 0.155}};

// 6 x 4 m walled room at 0.05 m; `closed`: a wall splits it in two; else it has a door.
OccupancyGrid roomMap(bool closed = false) {
  OccupancyGrid m(120, 80, 0.05, {0.0, 0.0, 0.0}, 0);
  for (int x = 0; x < 120; ++x) m.at(x, 0) = m.at(x, 79) = 100;
  for (int y = 0; y < 80; ++y) m.at(0, y) = m.at(119, y) = 100;
  for (int y = 0; y < (closed ? 80 : 50); ++y) m.at(60, y) = 100;
  return m;
}

/// Everything the node would own, and a perfect robot (odom == map). `planner`: A* unless
/// given; `threaded`: the supervisor plans in a thread of its own, as in the node.
struct Rig {
  explicit Rig(const OccupancyGrid& map, nav::SupervisorParams sp = {},
               nav::LocalController* ctrl = nullptr, nav::GlobalPlanner* planner = nullptr,
               bool threaded = false) {
    nav::InflationParams inf{0.3, 10.0};
    global = std::make_unique<nav::LayeredCostmap>(
        nav::Costmap(map.width(), map.height(), map.resolution(), 0.0, 0.0), inf, kBox, false);
    global->addLayer(std::make_unique<nav::StaticLayer>(map, true));
    global->addLayer(std::make_unique<nav::ObstacleLayer>(nav::ObstacleParams{8.0, 10.0}));
    global->addLayer(std::make_unique<nav::BumperLayer>(nav::BumperParams{}));
    local = std::make_unique<nav::LayeredCostmap>(nav::Costmap(80, 80, 0.05, -2.0, -2.0), inf, kBox,
                                                  true);
    local->addLayer(std::make_unique<nav::StaticLayer>(map, false));
    local->addLayer(std::make_unique<nav::ObstacleLayer>(nav::ObstacleParams{8.0, 10.0}));
    local->addLayer(std::make_unique<nav::BumperLayer>(nav::BumperParams{}));
    static_map = nav::Costmap(map.width(), map.height(), map.resolution(), 0.0, 0.0);
    nav::StaticLayer(map, true).updateCosts(static_map, 0.0);
    nav::inflate(static_map, nav::inscribedRadius(kBox), inf);
    global->update(0.0);
    dwa = std::make_unique<nav::DwaController>(nav::DwaParams{});
    sup = std::make_unique<nav::Supervisor>(sp, planner ? planner : &astar, ctrl ? ctrl : dwa.get(),
                                            global.get(), local.get(), &static_map, threaded);
  }

  /// One cycle: costmaps, the supervisor, the robot moves by the command.
  nav::CycleOutput step(bool pose_ok = true) {
    nav::CycleInput in;
    in.now = t;
    in.pose_ok = pose_ok;
    if (!pose_ok) in.problem = "no robot pose: tf has no map <- base_footprint";
    in.robot_global = in.robot_local = robot;
    in.velocity = vel;
    for (const auto& o : obstacles) {
      for (auto* c : {global.get(), local.get()}) {
        c->layer<nav::ObstacleLayer>()->addObservation(o);
      }
    }
    local->centreOn(robot.x, robot.y);
    local->update(t);
    global->update(t);
    const auto out = sup->step(in);
    for (auto& e : sup->takeEvents()) events.push_back(e);
    vel = out.driving ? out.cmd : nav::Twist2{};
    robot.x += vel.v * dt * std::cos(robot.yaw);
    robot.y += vel.v * dt * std::sin(robot.yaw);
    robot.yaw = whereami::geometry::normalizeAngle(robot.yaw + vel.w * dt);
    t += dt;
    return out;
  }

  bool runUntilDone(double max_time) {
    while (t < max_time) {
      step();
      if (!sup->active()) return true;
    }
    return false;
  }

  std::string eventLog() const {
    std::string s;
    for (const auto& e : events) s += e + "\n";
    return s;
  }

  std::unique_ptr<nav::LayeredCostmap> global, local;
  nav::Costmap static_map;
  nav::AStarPlanner astar;
  std::unique_ptr<nav::DwaController> dwa;
  std::unique_ptr<nav::Supervisor> sup;
  std::vector<nav::LaserObservation> obstacles;  // what the laser sees every cycle
  std::vector<std::string> events;
  Pose2 robot{1.0, 1.0, 0.0};
  nav::Twist2 vel;
  double t = 0.0, dt = 0.1;
};

/// A ring of hits of radius r about (x, y), as a laser at its centre would see it.
nav::LaserObservation ring(double x, double y, double r) {
  nav::LaserObservation o;
  o.origin = {x, y};
  for (int i = 0; i < 360; ++i) {
    const double a = i * M_PI / 180.0;
    o.ends.push_back({x + r * std::cos(a), y + r * std::sin(a)});
    o.hit.push_back(true);
  }
  return o;
}

}  // namespace

TEST(Supervisor, ReachesAGoalThroughTheDoor) {
  Rig rig(roomMap());
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({5.0, 1.0, M_PI}, 0.0, &why)) << why;
  ASSERT_TRUE(rig.runUntilDone(120.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << rig.sup->reason() << rig.eventLog();
  EXPECT_LT(std::hypot(rig.robot.x - 5.0, rig.robot.y - 1.0), 0.05);
  EXPECT_EQ(rig.sup->recoveriesRun(), 0) << rig.eventLog();
}

TEST(Supervisor, RefusesBadGoalsWithReasons) {
  Rig rig(roomMap());
  std::string why;
  EXPECT_FALSE(rig.sup->setGoal({NAN, 1.0, 0.0}, 0.0, &why));
  EXPECT_NE(why.find("not finite"), std::string::npos) << why;
  EXPECT_FALSE(rig.sup->setGoal({1.0, 1.0, INFINITY}, 0.0, &why));
  EXPECT_FALSE(rig.sup->setGoal({50.0, 1.0, 0.0}, 0.0, &why));
  EXPECT_NE(why.find("outside the map"), std::string::npos) << why;
  EXPECT_FALSE(rig.sup->setGoal({3.025, 1.0, 0.0}, 0.0, &why));  // in the dividing wall
  EXPECT_NE(why.find("obstacle"), std::string::npos) << why;
  EXPECT_EQ(rig.sup->state(), nav::NavState::kIdle);
}

TEST(Supervisor, ClosedRoomAbortsAtOnce) {
  Rig rig(roomMap(true));
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({5.0, 1.0, 0.0}, 0.0, &why)) << why;
  rig.step();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kAborted);
  EXPECT_NE(rig.sup->reason().find("closed off"), std::string::npos) << rig.sup->reason();
  EXPECT_EQ(rig.sup->recoveriesRun(), 0);
}

TEST(Supervisor, BoxedInRunsTheRecoveriesInOrderThenAborts) {
  Rig rig(roomMap());
  rig.robot = {1.5, 2.0, 0.0};
  rig.obstacles.push_back(ring(1.5, 2.0, 0.45));  // a person-made pen the map does not have
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({5.0, 1.0, 0.0}, 0.0, &why)) << why;
  ASSERT_TRUE(rig.runUntilDone(200.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kAborted);
  const std::string log = rig.eventLog();
  const std::vector<std::string> order = {"recovery clear_costmaps", "recovery rotate",
                                          "recovery back_up", "recovery clear_all_costmaps",
                                          "recovery rotate"};
  std::size_t at = 0;
  for (const auto& o : order) {
    at = log.find(o, at);
    ASSERT_NE(at, std::string::npos) << "missing '" << o << "' in order:\n" << log;
    ++at;
  }
  EXPECT_NE(rig.sup->reason().find("giving up"), std::string::npos) << rig.sup->reason();
  EXPECT_NE(rig.sup->reason().find("no plan"), std::string::npos) << rig.sup->reason();
  EXPECT_EQ(rig.sup->recoveriesRun(), 5);
  // Boxed in, it never hit the pen (the pen's inside is 0.45 m: the robot's corners reach 0.25).
  EXPECT_LT(std::hypot(rig.robot.x - 1.5, rig.robot.y - 2.0), 0.2);
}

namespace {
/// A controller that always answers "stand still": the progress check must catch it.
class Idle : public nav::LocalController {
 public:
  const char* name() const override { return "idle"; }
  nav::ControlResult computeVelocity(const nav::ControlInput&) override {
    nav::ControlResult r;
    r.ok = true;
    return r;
  }
};
}  // namespace

TEST(Supervisor, NoProgressStartsARecoveryAndFinallyAborts) {
  Idle idle;
  nav::SupervisorParams p;
  p.oscillation_timeout = 3.0;
  Rig rig(roomMap(), p, &idle);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.0, 1.0, 0.0}, 0.0, &why));
  ASSERT_TRUE(rig.runUntilDone(300.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kAborted);
  EXPECT_NE(rig.eventLog().find("recovery clear_costmaps: no progress"), std::string::npos)
      << rig.eventLog();
  EXPECT_NE(rig.sup->reason().find("no progress"), std::string::npos) << rig.sup->reason();
}

TEST(Supervisor, PreemptAndCancel) {
  Rig rig(roomMap());
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 3.0, 0.0}, 0.0, &why));
  for (int i = 0; i < 20; ++i) rig.step();
  ASSERT_TRUE(rig.sup->setGoal({1.0, 3.0, 0.0}, rig.t, &why));
  rig.step();
  EXPECT_NE(rig.eventLog().find("pre-empted"), std::string::npos);
  EXPECT_NEAR(rig.sup->goal().x, 1.0, 1e-12);
  for (int i = 0; i < 10; ++i) rig.step();
  rig.sup->cancel();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kIdle);
  const auto out = rig.step();
  EXPECT_FALSE(out.driving);
  EXPECT_EQ(out.cmd.v, 0.0);
  EXPECT_EQ(out.cmd.w, 0.0);
}

TEST(Supervisor, NoPoseStopsThenAborts) {
  Rig rig(roomMap());
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 3.0, 0.0}, 0.0, &why));
  for (int i = 0; i < 10; ++i) rig.step();
  nav::CycleOutput out;
  int cycles = 0;
  while (rig.sup->active() && cycles < 100) {
    out = rig.step(false);
    EXPECT_EQ(out.cmd.v, 0.0);
    ++cycles;
  }
  EXPECT_EQ(rig.sup->state(), nav::NavState::kAborted);
  EXPECT_NEAR(cycles * rig.dt, rig.sup->params().localisation_timeout, 0.25);
  EXPECT_NE(rig.sup->reason().find("tf has no map"), std::string::npos) << rig.sup->reason();
}

TEST(Supervisor, ABumpBacksOffThenGoesOn) {
  Rig rig(roomMap());
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 1.0, 0.0}, 0.0, &why));
  for (int i = 0; i < 15; ++i) rig.step();
  const Pose2 at = rig.robot;
  // As the node marks it: where the touch began, 0.07 m behind where the odometry (slipping
  // while the robot braked against it) now puts the robot, so its front overlaps the mark.
  Pose2 touched = at;
  touched.x -= 0.07 * std::cos(at.yaw);
  touched.y -= 0.07 * std::sin(at.yaw);
  for (auto* c : {rig.global.get(), rig.local.get()}) {
    c->layer<nav::BumperLayer>()->addContact(kBox, touched, {0.2, 0.0}, rig.t);
  }
  rig.sup->onContact({0.2, 0.0}, rig.t);
  rig.sup->onContact({0.2, 0.0}, rig.t + 0.2);  // the same touch, flickering: one bump
  rig.step();
  EXPECT_EQ(rig.sup->recovery(), "back_off");
  EXPECT_LT(rig.vel.v, 0.0);
  for (int i = 0; i < 40 && rig.sup->recovery() == "back_off"; ++i) rig.step();
  EXPECT_GT(std::hypot(rig.robot.x - at.x, rig.robot.y - at.y), 0.2);
  ASSERT_TRUE(rig.runUntilDone(120.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << rig.sup->reason();
  EXPECT_EQ(rig.sup->bumps(), 1);
}

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// A planner that takes `seconds` of wall time (polling the cancel checker every millisecond,
/// unless `heeds_cancel` is false), then answers as `inner` does (a straight line when null).
class SlowPlanner : public nav::GlobalPlanner {
 public:
  explicit SlowPlanner(double seconds, nav::GlobalPlanner* inner = nullptr,
                       bool heeds_cancel = true)
      : seconds_(seconds), inner_(inner), heeds_cancel_(heeds_cancel) {}
  const char* name() const override { return "slow"; }
  nav::PlanResult plan(const nav::Costmap& costmap, const nav::Footprint& footprint,
                       const Pose2& start, const Pose2& goal,
                       const nav::CancelChecker& cancel) override {
    ++calls;
    const Clock::time_point t0 = Clock::now();
    while (secondsSince(t0) < seconds_) {
      if (heeds_cancel_ && cancel && cancel()) {
        ++cancelled;
        nav::PlanResult r;
        r.reason = "cancelled";
        return r;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ++finished;
    if (inner_) return inner_->plan(costmap, footprint, start, goal, cancel);
    nav::PlanResult r;
    r.ok = true;
    r.path = {start, goal};
    r.goal_used = goal;
    return r;
  }
  std::atomic<int> calls{0}, cancelled{0}, finished{0};

 private:
  double seconds_;
  nav::GlobalPlanner* inner_;
  bool heeds_cancel_;
};

nav::AsyncPlanner::Request request(double goal_x) {
  nav::AsyncPlanner::Request r;
  r.costmap = std::make_shared<const nav::Costmap>(40, 40, 0.05, 0.0, 0.0);
  r.footprint = kBox;
  r.start = {0.5, 0.5, 0.0};
  r.goal = {goal_x, 1.0, 0.0};
  return r;
}

}  // namespace

TEST(AsyncPlanner, TheResultComesLaterAndOnce) {
  SlowPlanner slow(0.3);
  nav::AsyncPlanner planner(&slow, true);
  const Clock::time_point t0 = Clock::now();
  planner.request(request(1.5));
  nav::PlanResult r;
  EXPECT_FALSE(planner.take(&r));
  EXPECT_TRUE(planner.planning());
  EXPECT_LT(secondsSince(t0), 0.05);
  ASSERT_TRUE(planner.take(&r, 2.0));
  EXPECT_GE(secondsSince(t0), 0.3);
  EXPECT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.path.back().x, 1.5, 1e-12);
  EXPECT_FALSE(planner.planning());
  EXPECT_FALSE(planner.take(&r, 0.1));
}

TEST(AsyncPlanner, ANewRequestCancelsTheOldAndOnlyItsResultComes) {
  SlowPlanner slow(0.3);
  nav::AsyncPlanner planner(&slow, true);
  planner.request(request(1.5));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  planner.request(request(1.8));
  nav::PlanResult r;
  ASSERT_TRUE(planner.take(&r, 2.0));
  EXPECT_NEAR(r.path.back().x, 1.8, 1e-12);
  EXPECT_FALSE(planner.take(&r, 0.5));
  EXPECT_EQ(slow.calls, 2);
  EXPECT_EQ(slow.cancelled, 1);
}

TEST(AsyncPlanner, CancelDropsTheResult) {
  SlowPlanner slow(0.2, nullptr, false);  // finishes its plan regardless
  nav::AsyncPlanner planner(&slow, true);
  planner.request(request(1.5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  planner.cancel();
  EXPECT_FALSE(planner.planning());
  nav::PlanResult r;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(slow.finished, 1);
  EXPECT_FALSE(planner.take(&r));
}

TEST(AsyncPlanner, ShutdownWhilePlanningJoins) {
  {
    SlowPlanner slow(5.0);
    auto planner = std::make_unique<nav::AsyncPlanner>(&slow, true);
    planner->request(request(1.5));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const Clock::time_point t0 = Clock::now();
    planner.reset();
    EXPECT_LT(secondsSince(t0), 0.2);  // the plan was cancelled, not waited for
    EXPECT_EQ(slow.cancelled, 1);
  }
  // A planner that does not heed the cancel is waited for: when shutdown() returns, the
  // planner is no longer in use.
  SlowPlanner stubborn(0.3, nullptr, false);
  nav::AsyncPlanner planner(&stubborn, true);
  planner.request(request(1.5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  planner.shutdown();
  EXPECT_EQ(stubborn.finished, 1);
  nav::PlanResult r;
  EXPECT_FALSE(planner.take(&r));
  planner.request(request(1.5));  // after shutdown: answered at once, without a plan
  ASSERT_TRUE(planner.take(&r));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(stubborn.calls, 1);
}

TEST(AsyncPlanner, InTheCallersThreadRequestPlans) {
  SlowPlanner slow(0.0);
  nav::AsyncPlanner planner(&slow, false);
  planner.request(request(1.5));
  EXPECT_FALSE(planner.planning());
  nav::PlanResult r;
  ASSERT_TRUE(planner.take(&r));
  EXPECT_TRUE(r.ok);
  EXPECT_FALSE(planner.take(&r));
}

TEST(Supervisor, TheControlStepNeverWaitsForASlowPlanner) {
  nav::AStarPlanner astar;
  SlowPlanner slow(0.5, &astar);
  Rig rig(roomMap(), {}, nullptr, &slow, true);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 1.0, 0.0}, 0.0, &why)) << why;
  // Planning: the robot stands still, each step returns at once.
  double slowest = 0.0;
  const Clock::time_point t0 = Clock::now();
  while (rig.sup->state() == nav::NavState::kPlanning && secondsSince(t0) < 5.0) {
    const Clock::time_point s0 = Clock::now();
    const nav::CycleOutput out = rig.step();
    slowest = std::max(slowest, secondsSince(s0));
    if (rig.sup->state() == nav::NavState::kPlanning) {
      EXPECT_TRUE(out.driving);
      EXPECT_EQ(out.cmd.v, 0.0);
      EXPECT_EQ(out.cmd.w, 0.0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(rig.sup->state(), nav::NavState::kControlling) << rig.eventLog();
  EXPECT_GE(secondsSince(t0), 0.5);
  // Replanning (planner_frequency 1 Hz): the robot drives on the plan it has meanwhile.
  int driven_while_replanning = 0;
  for (int i = 0; i < 40 && rig.sup->active(); ++i) {
    const Clock::time_point s0 = Clock::now();
    const nav::CycleOutput out = rig.step();
    slowest = std::max(slowest, secondsSince(s0));
    if (rig.sup->planPending() && std::fabs(out.cmd.v) > 0.01) ++driven_while_replanning;
  }
  EXPECT_GT(driven_while_replanning, 5);
  EXPECT_LT(slowest, 0.1) << "a control step waited for the planner";
  ASSERT_TRUE(rig.runUntilDone(120.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << rig.sup->reason() << rig.eventLog();
}

TEST(Supervisor, APlanForAGoalNoLongerWantedIsDropped) {
  nav::AStarPlanner astar;
  SlowPlanner slow(0.3, &astar);
  Rig rig(roomMap(), {}, nullptr, &slow, true);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 3.0, 0.0}, 0.0, &why)) << why;
  rig.step();
  ASSERT_TRUE(rig.sup->planPending());
  // Pre-empted while planning: only the new goal's plan is taken.
  ASSERT_TRUE(rig.sup->setGoal({1.0, 3.0, 0.0}, rig.t, &why)) << why;
  const Clock::time_point t0 = Clock::now();
  while (rig.sup->state() == nav::NavState::kPlanning && secondsSince(t0) < 5.0) {
    rig.step();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(rig.sup->state(), nav::NavState::kControlling) << rig.eventLog();
  ASSERT_FALSE(rig.sup->plan().empty());
  EXPECT_NEAR(rig.sup->plan().back().x, 1.0, 1e-9);
  EXPECT_NEAR(rig.sup->plan().back().y, 3.0, 1e-9);
  EXPECT_EQ(slow.calls, 2);
  EXPECT_EQ(slow.cancelled, 1);
  // Cancelled while planning: the plan that comes is not taken, the robot stays.
  ASSERT_TRUE(rig.sup->setGoal({2.5, 3.0, 0.0}, rig.t, &why)) << why;
  rig.step();
  ASSERT_TRUE(rig.sup->planPending());
  rig.sup->cancel();
  EXPECT_FALSE(rig.sup->planPending());
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const nav::CycleOutput out = rig.step();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kIdle);
  EXPECT_FALSE(out.driving);
  EXPECT_TRUE(rig.sup->plan().empty());
}

TEST(Supervisor, APlannerThatNeverAnswersEndsInARecoveryWithTheReason) {
  SlowPlanner never(60.0);
  Rig rig(roomMap(), {}, nullptr, &never, true);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 1.0, 0.0}, 0.0, &why)) << why;
  // 6 s of the robot's time, at once: past planner_patience.
  std::string reason;
  for (int i = 0; i < 60; ++i) {
    rig.step();
    if (reason.empty()) reason = rig.sup->recoveryReason();
  }
  EXPECT_NE(reason.find("no plan: the planner has not answered for 5."), std::string::npos)
      << reason;
  EXPECT_NE(rig.eventLog().find("recovery clear_costmaps: no plan"), std::string::npos)
      << rig.eventLog();
  // The clearing done, it asks again (the first request dropped).
  EXPECT_EQ(rig.sup->recoveriesRun(), 1);
  EXPECT_EQ(rig.sup->state(), nav::NavState::kPlanning);
  EXPECT_TRUE(rig.sup->planPending());
  const Clock::time_point t0 = Clock::now();
  rig.sup.reset();  // shutting down while it plans: the thread is joined at once
  EXPECT_LT(secondsSince(t0), 0.2);
  EXPECT_EQ(never.finished, 0);
}
