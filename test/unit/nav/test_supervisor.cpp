// The supervisor's transitions, in closed loop with a perfect unicycle and a simulated laser
// on hand-built maps: a goal reached; goals refused (non-finite, outside, in a wall); a closed
// room aborted at once; a robot boxed in runs its recoveries in order, then aborts with the
// reason; no progress triggers a recovery; pre-emption, cancel; no pose aborts after the
// timeout; a bump backs off and replans. Planning in a thread of its own (AsyncPlanner), with
// a planner that takes half a second: the control step never waits for it, a stale result
// (the goal changed, or was cancelled) is dropped, a planner that never answers ends in a
// recovery with the reason, and shutting down while it plans joins its thread.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <future>
#include <memory>
#include <mutex>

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
    const nav::Twist2 cmd = out.driving ? out.cmd : nav::Twist2{};
    // A robot with `lag`: its speed moves only part of the way to the command each cycle
    // (and it coasts when no longer driven).
    // A cycle that comes `hold` periods late leaves the command on for that long.
    for (int k = 0; k < hold; ++k) {
      vel.v = lag * vel.v + (1.0 - lag) * cmd.v;
      vel.w = lag * vel.w + (1.0 - lag) * cmd.w;
      robot.x += vel.v * dt * std::cos(robot.yaw);
      robot.y += vel.v * dt * std::sin(robot.yaw);
      robot.yaw = whereami::geometry::normalizeAngle(robot.yaw + vel.w * dt);
      t += dt;
    }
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
  double lag = 0.0;  ///< 0: the robot's speed is the command's at once
  int hold = 1;      ///< control periods each command stays on (a loaded machine's late cycles)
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

// A robot that lags its commands overshoots a heading it is told to stop at. The goal is
// declared only once it is at rest, and within the tolerance then: it turns back if it coasted
// out.
TEST(Supervisor, GoalDeclaredOnlyAtRestWithinTheHeadingTolerance) {
  for (const double lag : {0.0, 0.6, 0.8}) {
    Rig rig(roomMap());
    rig.lag = lag;
    std::string why;
    ASSERT_TRUE(rig.sup->setGoal({2.0, 1.0, M_PI / 2}, 0.0, &why)) << why;
    ASSERT_TRUE(rig.runUntilDone(60.0)) << "lag " << lag << "\n" << rig.eventLog();
    EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << rig.sup->reason() << rig.eventLog();
    // At the moment it is declared, the robot is (nearly) still ...
    EXPECT_LE(std::fabs(rig.vel.w), 0.02 * 1.01) << "lag " << lag;
    EXPECT_LE(std::fabs(rig.vel.v), 0.01 * 1.01) << "lag " << lag;
    // ... and where it then comes to rest is within the tolerances.
    for (int i = 0; i < 50; ++i) rig.step();
    const double tol = rig.sup->params().tolerance.yaw_goal_tolerance;
    EXPECT_LE(std::fabs(whereami::geometry::normalizeAngle(rig.robot.yaw - M_PI / 2)), tol)
        << "lag " << lag << "\n"
        << rig.eventLog();
    EXPECT_LT(std::hypot(rig.robot.x - 2.0, rig.robot.y - 1.0),
              rig.sup->params().tolerance.xy_goal_tolerance)
        << "lag " << lag;
  }
}

namespace {

/// A planner that holds every plan until the test opens its gate (or, when it heeds the
/// cancel checker, until the plan is cancelled), then answers as `inner` does (a straight line
/// when null). Tests wait on its counters, never on the clock.
class GatedPlanner : public nav::GlobalPlanner {
 public:
  explicit GatedPlanner(nav::GlobalPlanner* inner = nullptr, bool heeds_cancel = true)
      : inner_(inner), heeds_cancel_(heeds_cancel) {}
  const char* name() const override { return "gated"; }
  nav::PlanResult plan(const nav::Costmap& costmap, const nav::Footprint& footprint,
                       const Pose2& start, const Pose2& goal,
                       const nav::CancelChecker& cancel) override {
    std::unique_lock<std::mutex> lock(mutex_);
    ++calls_;
    changed_.notify_all();
    while (!open_) {
      if (heeds_cancel_ && cancel && cancel()) {
        ++cancelled_;
        changed_.notify_all();
        nav::PlanResult r;
        r.reason = "cancelled";
        return r;
      }
      changed_.wait_for(lock, std::chrono::milliseconds(1));  // to poll the cancel checker
    }
    ++finished_;
    changed_.notify_all();
    lock.unlock();
    if (inner_) return inner_->plan(costmap, footprint, start, goal, cancel);
    nav::PlanResult r;
    r.ok = true;
    r.path = {start, goal};
    r.goal_used = goal;
    return r;
  }
  void setOpen(bool open) {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = open;
    changed_.notify_all();
  }
  /// Wait until calls, cancellations and finished plans reach at least these counts; false if
  /// they did not within 30 s (a hung planner thread).
  bool waitFor(int calls, int cancelled = 0, int finished = 0) {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(30), [&] {
      return calls_ >= calls && cancelled_ >= cancelled && finished_ >= finished;
    });
  }
  int calls() const { return get(calls_); }
  int cancelled() const { return get(cancelled_); }
  int finished() const { return get(finished_); }

 private:
  int get(const int& counter) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return counter;
  }
  nav::GlobalPlanner* inner_;
  bool heeds_cancel_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  bool open_ = false;
  int calls_ = 0, cancelled_ = 0, finished_ = 0;
};

nav::AsyncPlanner::Request request(double goal_x) {
  nav::AsyncPlanner::Request r;
  r.costmap = std::make_shared<const nav::Costmap>(40, 40, 0.05, 0.0, 0.0);
  r.footprint = kBox;
  r.start = {0.5, 0.5, 0.0};
  r.goal = {goal_x, 1.0, 0.0};
  return r;
}

/// Cycle the supervisor, the robot's clock stopped (so no patience runs out meanwhile), until
/// it leaves `state`: a plan made in the planner's thread is taken at the first cycle after it
/// is handed in. At most 30 s of wall time (a hung planner thread).
void stepWhile(Rig* rig, nav::NavState state) {
  const double dt = rig->dt;
  rig->dt = 0.0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (rig->sup->state() == state && std::chrono::steady_clock::now() < deadline) rig->step();
  rig->dt = dt;
}

}  // namespace

TEST(AsyncPlanner, TheResultComesLaterAndOnce) {
  GatedPlanner gated;
  nav::AsyncPlanner planner(&gated, true);
  planner.request(request(1.5));
  ASSERT_TRUE(gated.waitFor(1));
  nav::PlanResult r;
  EXPECT_FALSE(planner.take(&r));  // held at the gate: not yet
  EXPECT_TRUE(planner.planning());
  gated.setOpen(true);
  ASSERT_TRUE(planner.take(&r, 30.0));
  EXPECT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.path.back().x, 1.5, 1e-12);
  EXPECT_FALSE(planner.planning());
  EXPECT_FALSE(planner.take(&r, 30.0));  // once only (and nothing pending: no wait)
}

TEST(AsyncPlanner, ANewRequestCancelsTheOldAndOnlyItsResultComes) {
  GatedPlanner gated;
  nav::AsyncPlanner planner(&gated, true);
  planner.request(request(1.5));
  ASSERT_TRUE(gated.waitFor(1));
  planner.request(request(1.8));
  ASSERT_TRUE(gated.waitFor(2, 1));  // the first cancelled, the second being planned
  gated.setOpen(true);
  nav::PlanResult r;
  ASSERT_TRUE(planner.take(&r, 30.0));
  EXPECT_NEAR(r.path.back().x, 1.8, 1e-12);
  EXPECT_FALSE(planner.take(&r, 30.0));
  EXPECT_EQ(gated.calls(), 2);
  EXPECT_EQ(gated.cancelled(), 1);
}

TEST(AsyncPlanner, CancelDropsTheResult) {
  GatedPlanner stubborn(nullptr, false);  // finishes its plan regardless
  nav::AsyncPlanner planner(&stubborn, true);
  planner.request(request(1.5));
  ASSERT_TRUE(stubborn.waitFor(1));
  planner.cancel();
  EXPECT_FALSE(planner.planning());
  stubborn.setOpen(true);
  ASSERT_TRUE(stubborn.waitFor(1, 0, 1));
  planner.shutdown();  // the thread has handed in (and dropped) what it made
  nav::PlanResult r;
  EXPECT_FALSE(planner.take(&r));
}

TEST(AsyncPlanner, ShutdownWhilePlanningCancelsOrWaits) {
  {
    GatedPlanner gated;  // never opened: only the cancel ends its plan
    auto planner = std::make_unique<nav::AsyncPlanner>(&gated, true);
    planner->request(request(1.5));
    ASSERT_TRUE(gated.waitFor(1));
    planner.reset();  // returns only once the plan was cancelled and the thread joined
    EXPECT_EQ(gated.cancelled(), 1);
    EXPECT_EQ(gated.finished(), 0);
  }
  // A planner that does not heed the cancel is waited for: when shutdown() returns, the
  // planner is no longer in use.
  GatedPlanner stubborn(nullptr, false);
  nav::AsyncPlanner planner(&stubborn, true);
  planner.request(request(1.5));
  ASSERT_TRUE(stubborn.waitFor(1));
  std::future<void> done = std::async(std::launch::async, [&] { planner.shutdown(); });
  // Held at the gate, the plan cannot end, so neither can shutdown (a loaded machine can only
  // make this wait longer, never shorter).
  EXPECT_EQ(done.wait_for(std::chrono::milliseconds(50)), std::future_status::timeout);
  stubborn.setOpen(true);
  done.get();
  EXPECT_EQ(stubborn.finished(), 1);
  nav::PlanResult r;
  EXPECT_FALSE(planner.take(&r));
  planner.request(request(1.5));  // after shutdown: answered at once, without a plan
  ASSERT_TRUE(planner.take(&r));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(stubborn.calls(), 1);
}

TEST(AsyncPlanner, InTheCallersThreadRequestPlans) {
  GatedPlanner gated;
  gated.setOpen(true);
  nav::AsyncPlanner planner(&gated, false);
  planner.request(request(1.5));
  EXPECT_EQ(gated.finished(), 1);  // planned before request() returned
  EXPECT_FALSE(planner.planning());
  nav::PlanResult r;
  ASSERT_TRUE(planner.take(&r));
  EXPECT_TRUE(r.ok);
  EXPECT_FALSE(planner.take(&r));
}

// The control cycle goes on while the planner is held: it stands still without a plan, and
// drives on the plan it has while a new one is being made. (A step that waited for the plan
// would never return here.)
TEST(Supervisor, TheControlStepNeverWaitsForThePlanner) {
  nav::AStarPlanner astar;
  GatedPlanner gated(&astar);
  Rig rig(roomMap(), {}, nullptr, &gated, true);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 1.0, 0.0}, 0.0, &why)) << why;
  for (int i = 0; i < 10; ++i) {
    const nav::CycleOutput out = rig.step();
    ASSERT_EQ(rig.sup->state(), nav::NavState::kPlanning) << rig.eventLog();
    EXPECT_TRUE(out.driving);
    EXPECT_EQ(out.cmd.v, 0.0);
    EXPECT_EQ(out.cmd.w, 0.0);
  }
  gated.setOpen(true);
  ASSERT_TRUE(gated.waitFor(1, 0, 1));
  stepWhile(&rig, nav::NavState::kPlanning);
  ASSERT_EQ(rig.sup->state(), nav::NavState::kControlling) << rig.eventLog();
  // Replanning (planner_frequency 1 Hz), held at the gate: the robot drives on meanwhile.
  gated.setOpen(false);
  int driven_while_replanning = 0;
  for (int i = 0; i < 40 && rig.sup->active(); ++i) {
    const nav::CycleOutput out = rig.step();
    if (rig.sup->planPending() && std::fabs(out.cmd.v) > 0.01) ++driven_while_replanning;
  }
  EXPECT_GT(driven_while_replanning, 5);
  gated.setOpen(true);
  ASSERT_TRUE(rig.runUntilDone(120.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << rig.sup->reason() << rig.eventLog();
}

TEST(Supervisor, APlanForAGoalNoLongerWantedIsDropped) {
  nav::AStarPlanner astar;
  GatedPlanner gated(&astar);
  Rig rig(roomMap(), {}, nullptr, &gated, true);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 3.0, 0.0}, 0.0, &why)) << why;
  rig.step();
  ASSERT_TRUE(rig.sup->planPending());
  ASSERT_TRUE(gated.waitFor(1));
  // Pre-empted while planning: only the new goal's plan is taken.
  ASSERT_TRUE(rig.sup->setGoal({1.0, 3.0, 0.0}, rig.t, &why)) << why;
  rig.step();
  ASSERT_TRUE(gated.waitFor(2, 1));
  gated.setOpen(true);
  ASSERT_TRUE(gated.waitFor(2, 1, 1));
  stepWhile(&rig, nav::NavState::kPlanning);
  ASSERT_EQ(rig.sup->state(), nav::NavState::kControlling) << rig.eventLog();
  ASSERT_FALSE(rig.sup->plan().empty());
  EXPECT_NEAR(rig.sup->plan().back().x, 1.0, 1e-9);
  EXPECT_NEAR(rig.sup->plan().back().y, 3.0, 1e-9);
  EXPECT_EQ(gated.calls(), 2);
  EXPECT_EQ(gated.cancelled(), 1);
  // Cancelled while planning: the plan that comes is not taken, the robot stays.
  gated.setOpen(false);
  ASSERT_TRUE(rig.sup->setGoal({2.5, 3.0, 0.0}, rig.t, &why)) << why;
  const int calls = gated.calls();  // a replan in progress, if any, is cancelled and counted
  rig.step();
  ASSERT_TRUE(rig.sup->planPending());
  ASSERT_TRUE(gated.waitFor(calls + 1));
  const int cancelled = gated.cancelled();
  rig.sup->cancel();
  EXPECT_FALSE(rig.sup->planPending());
  ASSERT_TRUE(gated.waitFor(calls + 1, cancelled + 1));  // the plan in progress was cancelled
  const nav::CycleOutput out = rig.step();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kIdle);
  EXPECT_FALSE(out.driving);
  EXPECT_TRUE(rig.sup->plan().empty());
}

TEST(Supervisor, APlannerThatNeverAnswersEndsInARecoveryWithTheReason) {
  GatedPlanner never;  // never opened
  Rig rig(roomMap(), {}, nullptr, &never, true);
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({2.5, 1.0, 0.0}, 0.0, &why)) << why;
  // 6 s of the robot's time: past planner_patience.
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
  rig.sup.reset();  // shutting down while it plans: the plan is cancelled, the thread joined
  EXPECT_EQ(never.finished(), 0);
  EXPECT_GE(never.cancelled(), 1);
}

namespace {

/// The costmap's value at (x, y) after an update.
std::uint8_t costAt(nav::LayeredCostmap& c, double x, double y, double now) {
  c.update(now);
  int cx, cy;
  EXPECT_TRUE(c.costmap().worldToCell(x, y, &cx, &cy));
  return c.costmap().at(cx, cy);
}

nav::CycleInput poses(double now, const Pose2& global, const Pose2& local) {
  nav::CycleInput in;
  in.now = now;
  in.pose_ok = true;
  in.robot_global = global;
  in.robot_local = local;
  return in;
}

}  // namespace

TEST(Supervisor, AJumpOfTheLocaliserForgetsTheMarksMadeUnderTheOldPose) {
  // The CI failure of 2026-12-22: a kidnapped robot's laser marked, under the localiser's
  // wrong pose, phantoms in the global costmap; once it relocalised, one of them closed the
  // short way round a pillar, the plan went the long way, and the controller (seeing no such
  // thing in its own costmap) crept for 30 s.
  Rig rig(roomMap());
  nav::LaserObservation o;
  o.origin = {1.0, 1.0};
  o.ends = {{4.5, 2.0}};
  o.hit = {true};
  for (auto* c : {rig.global.get(), rig.local.get()}) {
    c->layer<nav::ObstacleLayer>()->addObservation(o);
    c->layer<nav::BumperLayer>()->addContact(kBox, {1.0, 1.0, 0.0}, {0.2, 0.0}, 0.0);
  }
  rig.local->centreOn(1.0, 1.0);
  ASSERT_EQ(costAt(*rig.global, 4.5, 2.0, 0.0), nav::kLethal);
  ASSERT_EQ(costAt(*rig.local, 1.25, 1.0, 0.0), nav::kLethal);  // the bumper's mark
  // The first pose sets the reference; corrections of a few centimetres keep every mark.
  EXPECT_FALSE(rig.sup->watchLocalisation(poses(0.0, {1.0, 1.0, 0.0}, {1.0, 1.0, 0.0})));
  EXPECT_FALSE(rig.sup->watchLocalisation(poses(0.1, {1.08, 1.02, 0.05}, {1.0, 1.0, 0.0})));
  EXPECT_FALSE(rig.sup->watchLocalisation(poses(0.2, {1.1, 1.0, 0.3}, {1.0, 1.0, 0.0})));
  EXPECT_EQ(costAt(*rig.global, 4.5, 2.0, 0.2), nav::kLethal);
  EXPECT_TRUE(rig.sup->takeEvents().empty());
  // A relocalisation 1.4 m away: the global marks go, laser's and bumper's; the local
  // costmap keeps its bumper mark (odometry did not jump) but the laser marks again.
  EXPECT_TRUE(rig.sup->watchLocalisation(poses(0.3, {2.5, 1.0, 0.3}, {1.0, 1.0, 0.0})));
  EXPECT_EQ(rig.global->layer<nav::BumperLayer>()->activeMarks(0.3), 0u);
  EXPECT_LT(costAt(*rig.global, 4.5, 2.0, 0.3), nav::kInscribed);
  EXPECT_EQ(rig.local->layer<nav::BumperLayer>()->activeMarks(0.3), 1u);
  const auto events = rig.sup->takeEvents();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_NE(events[0].find("the localiser's pose jumped 1.40 m, 0.00 rad"), std::string::npos)
      << events[0];
  // A turn alone of more than localisation_jump_angle is a jump too.
  EXPECT_TRUE(rig.sup->watchLocalisation(poses(0.4, {2.5, 1.0, 1.2}, {1.0, 1.0, 0.0})));
  // Off (<= 0): never.
  nav::SupervisorParams off;
  off.localisation_jump_distance = 0.0;
  Rig quiet(roomMap(), off);
  EXPECT_FALSE(quiet.sup->watchLocalisation(poses(0.0, {1.0, 1.0, 0.0}, {1.0, 1.0, 0.0})));
  EXPECT_FALSE(quiet.sup->watchLocalisation(poses(0.1, {4.0, 3.0, 2.0}, {1.0, 1.0, 0.0})));
}

TEST(Supervisor, AJumpDuringAGoalPlansAgainFromTheNewPose) {
  Rig rig(roomMap());
  std::string why;
  ASSERT_TRUE(rig.sup->setGoal({5.0, 1.0, 0.0}, 0.0, &why)) << why;
  for (int i = 0; i < 5; ++i) {
    rig.sup->watchLocalisation(poses(rig.t, rig.robot, rig.robot));
    rig.step();
  }
  ASSERT_FALSE(rig.sup->plan().empty()) << rig.eventLog();
  // The localiser now puts the robot 1 m further up the room (the robot itself did not move):
  // the old plan starts where the robot is not.
  const Pose2 relocalised{rig.robot.x, rig.robot.y + 1.0, rig.robot.yaw};
  ASSERT_TRUE(rig.sup->watchLocalisation(poses(rig.t, relocalised, rig.robot)));
  rig.robot = relocalised;  // from here on, the rig's map and odometry agree again
  rig.step();
  ASSERT_FALSE(rig.sup->plan().empty()) << rig.eventLog();
  EXPECT_LT(std::hypot(rig.sup->plan().front().x - relocalised.x,
                       rig.sup->plan().front().y - relocalised.y),
            0.1)
      << rig.eventLog();
  EXPECT_NE(rig.eventLog().find("planning again"), std::string::npos) << rig.eventLog();
  EXPECT_TRUE(rig.runUntilDone(120.0)) << rig.eventLog();
  EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << rig.eventLog();
}

// The CI run of 2026-12-22 (office, alternative robot, two trials at once on two cores):
// straight at its goal at 0.45 m/s, the robot stopped 0.10 m past it. A base that lags its
// commands, or cycles that come late (`hold`), brake at less than acc_lim_x: the controller
// must slow down early enough for them. (With the approach bound of before, sqrt(a d), the
// robot here stopped 0.16 m past the goal at hold 3.)
TEST(Supervisor, ALaggingRobotDrivingStraightAtItsGoalStopsWithinTheTolerance) {
  for (const double lag : {0.0, 0.5, 0.7}) {
    for (const int hold : {1, 2, 3}) {
      Rig rig(roomMap());
      rig.lag = lag;
      rig.hold = hold;
      const Pose2 goal{2.7, 1.0, 0.0};
      std::string why;
      ASSERT_TRUE(rig.sup->setGoal(goal, 0.0, &why)) << why;
      double top_speed = 0.0;
      while (rig.t < 60.0 && rig.sup->active()) {
        rig.step();
        top_speed = std::max(top_speed, rig.vel.v);
      }
      EXPECT_EQ(rig.sup->state(), nav::NavState::kSucceeded) << "lag " << lag << "\n"
                                                             << rig.eventLog();
      EXPECT_GT(top_speed, 0.35) << "lag " << lag;  // it did come in fast
      for (int i = 0; i < 30; ++i) rig.step();      // where it comes to rest
      EXPECT_LT(std::hypot(rig.robot.x - goal.x, rig.robot.y - goal.y),
                rig.sup->params().tolerance.xy_goal_tolerance)
          << "lag " << lag << ": at (" << rig.robot.x << ", " << rig.robot.y << ")\n"
          << rig.eventLog();
    }
  }
}
