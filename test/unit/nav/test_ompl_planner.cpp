// The `ompl` planner on hand-built, inflated costmaps: paths whose every pose keeps the footprint
// off lethal cells, room to turn kept where there is room, each planner and motion model, goals
// and starts in obstacles, closed rooms, cancellation. OMPL is seeded (the default seed 1) but
// stops on the clock, so the queries are ones any run solves well within its budget; nothing
// asserts on time.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "whereami/nav/layers.hpp"
#include "whereami/nav/ompl_planner.hpp"

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

namespace {

constexpr double kRes = 0.05;

nav::Footprint rectangle() { return {{-0.2, -0.15}, {0.2, -0.15}, {0.2, 0.15}, {-0.2, 0.15}}; }
// The alternative robot's: the chassis ahead of the axle.
nav::Footprint offCentre() {
  return {{-0.1, -0.155}, {0.35, -0.155}, {0.35, 0.155}, {-0.1, 0.155}};
}

// Lethal cells whose centres are in [x0, x1] x [y0, y1].
void wall(nav::Costmap& c, double x0, double y0, double x1, double y1) {
  for (int y = 0; y < c.height(); ++y) {
    for (int x = 0; x < c.width(); ++x) {
      double cx, cy;
      c.cellCentre(x, y, &cx, &cy);
      if (cx >= x0 && cx <= x1 && cy >= y0 && cy <= y1) c.at(x, y) = nav::kLethal;
    }
  }
}

void inflateFor(nav::Costmap& c, const nav::Footprint& fp) {
  nav::inflate(c, nav::inscribedRadius(fp), nav::InflationParams{0.3, 10.0});
}

// 6 x 3 m, walled, split by a wall at x = 3 with a 0.8 m gap at the top: from the left room to
// the right one the robot goes up, through the gap (a short corridor) and down again.
nav::Costmap corridorMap(const nav::Footprint& fp) {
  nav::Costmap c(120, 60, kRes, 0.0, 0.0);
  wall(c, 0.0, 0.0, 6.0, 0.05);
  wall(c, 0.0, 2.95, 6.0, 3.0);
  wall(c, 0.0, 0.0, 0.05, 3.0);
  wall(c, 5.95, 0.0, 6.0, 3.0);
  wall(c, 2.8, 0.0, 3.2, 2.1);
  inflateFor(c, fp);
  return c;
}

// 4 x 4 m, walled, a 1 m box in the middle: the straight line from left to right is blocked.
nav::Costmap roomWithBox(const nav::Footprint& fp) {
  nav::Costmap c(80, 80, kRes, -2.0, -2.0);
  wall(c, -2.0, -2.0, 2.0, -1.95);
  wall(c, -2.0, 1.95, 2.0, 2.0);
  wall(c, -2.0, -2.0, -1.95, 2.0);
  wall(c, 1.95, -2.0, 2.0, 2.0);
  wall(c, -0.5, -0.5, 0.5, 0.5);
  inflateFor(c, fp);
  return c;
}

nav::OmplParams quick(const std::string& planner = "rrtstar", const std::string& space = "se2") {
  nav::OmplParams p;
  p.planner = planner;
  p.state_space = space;
  p.turning_radius = 0.3;
  p.time_budget = 0.3;
  return p;
}

// The path is ok, from `start` to `goal` exactly, every pose valid, poses at most two cells
// apart, and its cost its length.
void expectClearPath(const nav::PlanResult& r, const nav::Costmap& c, const nav::Footprint& fp,
                     const Pose2& start, const Pose2& goal, bool tangents = true) {
  ASSERT_TRUE(r.ok) << r.reason;
  ASSERT_GE(r.path.size(), 2u);
  EXPECT_DOUBLE_EQ(r.path.front().x, start.x);
  EXPECT_DOUBLE_EQ(r.path.front().y, start.y);
  EXPECT_DOUBLE_EQ(r.path.back().x, goal.x);
  EXPECT_DOUBLE_EQ(r.path.back().y, goal.y);
  EXPECT_NEAR(std::remainder(r.path.back().yaw - goal.yaw, 2 * M_PI), 0.0, 1e-9);
  for (std::size_t i = 0; i < r.path.size(); ++i) {
    const Pose2& p = r.path[i];
    EXPECT_LT(nav::footprintCost(c, fp, p), nav::kLethal)
        << "pose " << i << " (" << p.x << ", " << p.y << ", " << p.yaw << ")";
    if (i == 0) continue;
    const Pose2& q = r.path[i - 1];
    EXPECT_LE(std::hypot(p.x - q.x, p.y - q.y), 2 * kRes + 1e-9) << "pose " << i;
    if (tangents && i + 1 < r.path.size() && std::hypot(p.x - q.x, p.y - q.y) > 1e-9) {
      const Pose2& n = r.path[i + 1];
      EXPECT_NEAR(p.yaw, std::atan2(n.y - p.y, n.x - p.x), 1e-9) << "pose " << i;
    }
  }
  EXPECT_NEAR(r.cost, nav::pathLength(r.path), 1e-9);
}

}  // namespace

TEST(OmplPlanner, SeedsOmplOncePerProcess) {
  nav::OmplPlanner first;  // the default seed, 1
  EXPECT_EQ(nav::OmplPlanner::processSeed(), 1u);
  EXPECT_TRUE(first.seedApplied());
  nav::OmplParams other;
  other.seed = 7;
  EXPECT_FALSE(nav::OmplPlanner(other).seedApplied());
  EXPECT_EQ(nav::OmplPlanner::processSeed(), 1u);
  EXPECT_TRUE(nav::OmplPlanner().seedApplied());
}

TEST(OmplPlanner, ValidateNamesTheBadValue) {
  EXPECT_NO_THROW(nav::validate(nav::OmplParams{}));
  auto message = [](const nav::OmplParams& p) {
    try {
      nav::validate(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no exception)");
  };
  nav::OmplParams p;
  p.planner = "rrt_connect";
  EXPECT_NE(message(p).find("'rrt_connect'"), std::string::npos) << message(p);
  EXPECT_THROW(nav::OmplPlanner{p}, std::invalid_argument);
  p = {};
  p.state_space = "holonomic";
  EXPECT_NE(message(p).find("'holonomic'"), std::string::npos) << message(p);
  p = {};
  p.state_space = "dubins";
  p.turning_radius = 0.0;
  EXPECT_NE(message(p).find("turning_radius"), std::string::npos) << message(p);
  p.state_space = "se2";  // the radius is not used
  EXPECT_NO_THROW(nav::validate(p));
  p = {};
  p.time_budget = 0.0;
  EXPECT_NE(message(p).find("time_budget"), std::string::npos) << message(p);
  p = {};
  p.lethal_cost = 300;
  EXPECT_NE(message(p).find("lethal_cost"), std::string::npos) << message(p);
  p = {};
  p.default_tolerance = -1.0;
  EXPECT_NE(message(p).find("default_tolerance"), std::string::npos) << message(p);
}

TEST(OmplPlanner, ValidityIsTheOutlineAndTheCentre) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = corridorMap(fp);
  nav::OmplPlanner planner;
  EXPECT_TRUE(planner.isValid(c, fp, {1.0, 1.0, 0.0}));
  // The front edge over the dividing wall (x = 2.8).
  EXPECT_FALSE(planner.isValid(c, fp, {2.65, 1.0, 0.0}));
  // Turned side-on the same centre clears it.
  EXPECT_TRUE(planner.isValid(c, fp, {2.6, 1.0, M_PI / 2}));
  // Beyond the map.
  EXPECT_FALSE(planner.isValid(c, fp, {-1.0, 1.0, 0.0}));
  // A centre in an inscribed cell (here an obstacle inside the outline, which the outline alone
  // would miss).
  nav::Costmap dot(40, 40, kRes, 0.0, 0.0);
  dot.at(20, 20) = nav::kLethal;
  inflateFor(dot, fp);
  EXPECT_FALSE(planner.isValid(dot, fp, {1.025, 1.025, 0.0}));
  EXPECT_TRUE(planner.isValid(dot, fp, {1.025, 0.6, 0.0}));
}

TEST(OmplPlanner, CorridorRectangle) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = corridorMap(fp);
  nav::OmplPlanner planner(quick());
  const Pose2 start{1.0, 1.0, 0.0}, goal{5.0, 1.0, -M_PI / 2};
  const nav::PlanResult r = planner.plan(c, fp, start, goal);
  expectClearPath(r, c, fp, start, goal);
  // Up and over the wall: through the gap.
  double top = 0.0;
  for (const auto& p : r.path) top = std::max(top, p.y);
  EXPECT_GT(top, 2.1);
  EXPECT_GT(r.cost, 2 * std::hypot(2.0, 2.1 + 0.15 - 1.0));  // through the gap's bottom corner
}

TEST(OmplPlanner, CorridorOffCentreFootprint) {
  const nav::Footprint fp = offCentre();
  const nav::Costmap c = corridorMap(fp);
  for (const char* name : {"rrtstar", "informed_rrtstar", "prmstar"}) {
    SCOPED_TRACE(name);
    nav::OmplPlanner planner(quick(name));
    const Pose2 start{1.0, 1.0, M_PI}, goal{5.0, 0.8, 0.0};
    expectClearPath(planner.plan(c, fp, start, goal), c, fp, start, goal);
  }
}

// Where there is room, the path keeps the robot's centre narrowDistance from every lethal cell
// (it can turn on the spot anywhere along it, and a controller cutting a corner stays clear),
// but for the start's and the goal's surroundings: round the box, where the plain rule would
// let the off-centre robot's outline graze it. Where there is no such room (the corridor's gap
// is narrower than that) it squeezes through all the same.
TEST(OmplPlanner, KeepsRoomToTurnWhereThereIsRoom) {
  const nav::Footprint fp = offCentre();
  const double room = nav::narrowDistance(fp, kRes);
  const double relaxed = room + 2.0 * kRes;
  const double half_gap = 0.5 * (2.95 - 2.1);  // the corridor's, between lethal cells' centres
  ASSERT_LT(half_gap, room);
  for (const bool gap : {false, true}) {
    SCOPED_TRACE(gap ? "through the corridor's gap" : "round the box");
    const nav::Costmap c = gap ? corridorMap(fp) : roomWithBox(fp);
    const Pose2 start = gap ? Pose2{1.0, 1.0, 0.0} : Pose2{-1.3, 0.0, 0.0};
    const Pose2 goal = gap ? Pose2{5.0, 1.0, -M_PI / 2} : Pose2{1.3, 0.1, 0.0};
    nav::OmplPlanner planner(quick());
    const nav::PlanResult r = planner.plan(c, fp, start, goal);
    expectClearPath(r, c, fp, start, goal);
    double nearest = INFINITY;  // from a path pose away from the ends to a lethal cell
    for (const Pose2& p : r.path) {
      if (std::hypot(p.x - start.x, p.y - start.y) <= relaxed ||
          std::hypot(p.x - goal.x, p.y - goal.y) <= relaxed) {
        continue;
      }
      for (int y = 0; y < c.height(); ++y) {
        for (int x = 0; x < c.width(); ++x) {
          if (c.at(x, y) < nav::kLethal) continue;
          double cx, cy;
          c.cellCentre(x, y, &cx, &cy);
          nearest = std::min(nearest, std::hypot(cx - p.x, cy - p.y));
        }
      }
    }
    if (gap) {
      EXPECT_LT(nearest, room);
    } else {
      EXPECT_GE(nearest, room - 0.5 * std::sqrt(2.0) * kRes);  // the centre's cell is roomy
    }
  }
}

// A wall across a 10 x 4 m room with a narrow door (0.6 m) low down and a wide one (0.95 m) at
// the top: from far either side the roomy way through the wide door is little longer, and taken;
// from just either side of the narrow door it is more than half as long again, and the plain
// rule takes the robot through the narrow one.
TEST(OmplPlanner, ARoomyWayOnlyWhenItIsNotMuchLonger) {
  const nav::Footprint fp = rectangle();
  nav::Costmap c(200, 80, kRes, 0.0, 0.0);
  wall(c, 0.0, 0.0, 10.0, 0.05);
  wall(c, 0.0, 3.95, 10.0, 4.0);
  wall(c, 0.0, 0.0, 0.05, 4.0);
  wall(c, 9.95, 0.0, 10.0, 4.0);
  wall(c, 4.9, 0.0, 5.1, 0.7);
  wall(c, 4.9, 1.3, 5.1, 3.0);
  inflateFor(c, fp);
  for (const bool far : {true, false}) {
    SCOPED_TRACE(far ? "from far" : "from near the narrow door");
    nav::OmplPlanner planner(quick());
    const Pose2 start{far ? 1.0 : 4.0, 1.0, 0.0}, goal{far ? 9.0 : 6.0, 1.0, 0.0};
    const nav::PlanResult r = planner.plan(c, fp, start, goal);
    expectClearPath(r, c, fp, start, goal);
    double top = 0.0;
    for (const auto& p : r.path) top = std::max(top, p.y);
    if (far) {
      EXPECT_GT(top, 3.0);
    } else {
      EXPECT_LT(top, 1.5);
    }
  }
}

TEST(OmplPlanner, EachPlannerAroundABox) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  const Pose2 start{-1.3, 0.0, 0.0}, goal{1.3, 0.1, 0.0};
  for (const char* name : {"rrtstar", "informed_rrtstar", "prmstar"}) {
    SCOPED_TRACE(name);
    nav::OmplPlanner planner(quick(name));
    const nav::PlanResult r = planner.plan(c, fp, start, goal);
    expectClearPath(r, c, fp, start, goal);
    EXPECT_GT(r.cost, 2.6);
    EXPECT_LT(r.cost, 2 * 2.6);  // around the box, not around the room
  }
}

TEST(OmplPlanner, CarLikeSpacesAroundABox) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  const Pose2 start{-1.3, 0.0, M_PI / 2}, goal{1.3, 0.0, -M_PI / 2};
  for (const char* space : {"dubins", "reeds_shepp"}) {
    SCOPED_TRACE(space);
    nav::OmplPlanner planner(quick("rrtstar", space));
    const nav::PlanResult r = planner.plan(c, fp, start, goal);
    expectClearPath(r, c, fp, start, goal, false);
    ASSERT_TRUE(r.ok);
    // The curves' own headings: the start's yaw is kept.
    EXPECT_NEAR(r.path.front().yaw, start.yaw, 1e-9);
  }
}

TEST(OmplPlanner, ClearStraightLineNeedsNoSampling) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  nav::OmplParams p = quick();
  p.time_budget = 60.0;  // it would take a minute if it sampled
  nav::OmplPlanner planner(p);
  const Pose2 start{-1.3, -1.2, 0.0}, goal{1.3, -1.2, M_PI / 2};
  const nav::PlanResult r = planner.plan(c, fp, start, goal);
  expectClearPath(r, c, fp, start, goal);
  EXPECT_NEAR(r.cost, 2.6, 1e-9);
}

TEST(OmplPlanner, InterpolationSetsTheSpacing) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  nav::OmplParams p = quick();
  p.interpolation = 0.02;
  nav::OmplPlanner planner(p);
  const nav::PlanResult r = planner.plan(c, fp, {-1.3, -1.2, 0.0}, {1.3, -1.2, 0.0});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_EQ(r.path.size(), 131u);  // 2.6 m in 130 steps of 0.02 m
}

TEST(OmplPlanner, GoalInAClosedBoxFails) {
  const nav::Footprint fp = rectangle();
  nav::Costmap c = roomWithBox(fp);
  // A closed room inside the room: 1.2 m square, walls all round.
  wall(c, 0.6, 0.6, 1.9, 0.65);
  wall(c, 0.6, 1.85, 1.9, 1.9);
  wall(c, 0.6, 0.6, 0.65, 1.9);
  wall(c, 1.85, 0.6, 1.9, 1.9);
  inflateFor(c, fp);
  nav::OmplParams p = quick();
  p.time_budget = 0.2;
  for (const char* name : {"rrtstar", "prmstar"}) {
    SCOPED_TRACE(name);
    p.planner = name;
    nav::OmplPlanner planner(p);
    ASSERT_TRUE(planner.isValid(c, fp, {1.25, 1.25, 0.0}));
    const nav::PlanResult r = planner.plan(c, fp, {-1.3, 0.0, 0.0}, {1.25, 1.25, 0.0});
    EXPECT_FALSE(r.ok);
    EXPECT_TRUE(r.path.empty());
    EXPECT_EQ(r.reason, "no path found within 0.20 s");
  }
}

TEST(OmplPlanner, GoalOutsideTheMapFails) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  nav::OmplPlanner planner(quick());
  const nav::PlanResult r = planner.plan(c, fp, {-1.3, 0.0, 0.0}, {5.0, 0.0, 0.0});
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason, "the goal is outside the map");
  EXPECT_EQ(planner.plan(c, fp, {-5.0, 0.0, 0.0}, {1.3, 0.0, 0.0}).reason,
            "the robot is outside the costmap");
}

TEST(OmplPlanner, GoalInAnObstacleMovesWithinTolerance) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  nav::OmplPlanner planner(quick());
  // Just off the box's left face (x = -0.5): the footprint's front edge is over it.
  const Pose2 goal{-0.6, 0.0, 0.0};
  ASSERT_FALSE(planner.isValid(c, fp, goal));
  const nav::PlanResult r = planner.plan(c, fp, {-1.3, -1.2, 0.0}, goal);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_LE(std::hypot(r.goal_used.x - goal.x, r.goal_used.y - goal.y), 0.2 + 1e-9);
  EXPECT_TRUE(planner.isValid(c, fp, r.goal_used));
  expectClearPath(r, c, fp, {-1.3, -1.2, 0.0}, r.goal_used);
  // Inside the box, farther than the tolerance from any valid pose.
  const nav::PlanResult inside = planner.plan(c, fp, {-1.3, -1.2, 0.0}, {0.0, 0.0, 0.0});
  EXPECT_FALSE(inside.ok);
  EXPECT_EQ(inside.reason,
            "the goal is in an obstacle (no valid pose within default_tolerance 0.20 m)");
}

TEST(OmplPlanner, GoalInUnknownSpace) {
  const nav::Footprint fp = rectangle();
  nav::Costmap c = roomWithBox(fp);
  // The right third of the room unknown.
  for (int y = 1; y < c.height() - 1; ++y) {
    for (int x = 54; x < c.width() - 1; ++x) c.at(x, y) = nav::kNoInformation;
  }
  const Pose2 start{-1.3, 0.0, 0.0}, goal{1.3, 0.0, 0.0};
  nav::OmplPlanner planner(quick());
  EXPECT_EQ(planner.plan(c, fp, start, goal).reason, "the goal is in unknown space");
  nav::OmplParams p = quick();
  p.allow_unknown = true;
  nav::OmplPlanner open(p);
  const nav::PlanResult r = open.plan(c, fp, start, goal);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_DOUBLE_EQ(r.path.back().x, goal.x);
}

TEST(OmplPlanner, StartTouchingAWallStillPlans) {
  const nav::Footprint fp = offCentre();
  const nav::Costmap c = corridorMap(fp);
  nav::OmplPlanner planner(quick());
  // Its nose 2 cm into the dividing wall's lethal cells.
  const Pose2 start{2.47, 1.0, 0.0}, goal{1.0, 1.0, M_PI};
  ASSERT_FALSE(planner.isValid(c, fp, start));
  const nav::PlanResult r = planner.plan(c, fp, start, goal);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_DOUBLE_EQ(r.path.front().x, start.x);
  EXPECT_DOUBLE_EQ(r.path.front().y, start.y);
  EXPECT_DOUBLE_EQ(r.path.back().x, goal.x);
  // Straight out to a valid pose within the circumscribed radius, and all clear from there.
  std::size_t out = 1;
  while (out < r.path.size() && nav::footprintCost(c, fp, r.path[out]) >= nav::kLethal) ++out;
  ASSERT_LT(out, r.path.size());
  EXPECT_LE(std::hypot(r.path[out].x - start.x, r.path[out].y - start.y),
            nav::circumscribedRadius(fp) + 1e-9);
  for (std::size_t i = 1; i < r.path.size(); ++i) {
    EXPECT_LE(std::hypot(r.path[i].x - r.path[i - 1].x, r.path[i].y - r.path[i - 1].y),
              2 * kRes + 1e-9);
    if (i > out) {
      EXPECT_LT(nav::footprintCost(c, fp, r.path[i]), nav::kLethal) << "pose " << i;
    }
  }
}

TEST(OmplPlanner, GoalFacingAWallIsDrivenInto) {
  // Its nose a few centimetres off the right room's far wall: it cannot turn there, so it must
  // arrive straight; the sampling planners plan to a pose behind it.
  const nav::Footprint fp = offCentre();
  const nav::Costmap c = corridorMap(fp);
  const Pose2 start{1.0, 1.0, 0.0}, goal{5.57, 1.0, 0.0};
  for (const char* name : {"rrtstar", "prmstar"}) {
    SCOPED_TRACE(name);
    nav::OmplPlanner planner(quick(name));
    ASSERT_TRUE(planner.isValid(c, fp, goal));
    ASSERT_FALSE(planner.isValid(c, fp, {goal.x, goal.y, 0.4}));
    const nav::PlanResult r = planner.plan(c, fp, start, goal);
    expectClearPath(r, c, fp, start, goal);
    ASSERT_GE(r.path.size(), 3u);
    EXPECT_NEAR(r.path[r.path.size() - 2].yaw, 0.0, 1e-9);  // arriving straight
  }
}

TEST(OmplPlanner, StartInASlotDrivesOut) {
  // A slot in the left wall, 0.45 m wide: the robot in it, facing out, cannot turn until it is
  // out.
  const nav::Footprint fp = offCentre();
  nav::Costmap c(80, 60, kRes, 0.0, 0.0);
  wall(c, 0.0, 0.0, 4.0, 0.05);
  wall(c, 0.0, 2.95, 4.0, 3.0);
  wall(c, 0.0, 0.0, 0.05, 3.0);
  wall(c, 3.95, 0.0, 4.0, 3.0);
  wall(c, 0.0, 1.25, 0.6, 1.3);
  wall(c, 0.0, 1.75, 0.6, 1.8);
  wall(c, 0.0, 0.0, 0.25, 3.0);  // the room's wall, the slot's end at x = 0.25
  for (int y = 0; y < c.height(); ++y) {
    for (int x = 5; x < 12; ++x) {
      double cx, cy;
      c.cellCentre(x, y, &cx, &cy);
      if (cy < 1.25 || cy > 1.8) c.at(x, y) = nav::kLethal;
    }
  }
  inflateFor(c, fp);
  const Pose2 start{0.4, 1.525, 0.0}, goal{2.0, 0.6, -M_PI / 2};
  nav::OmplPlanner planner(quick());
  ASSERT_TRUE(planner.isValid(c, fp, start));
  ASSERT_FALSE(planner.isValid(c, fp, {start.x, start.y, 0.6}));
  const nav::PlanResult r = planner.plan(c, fp, start, goal);
  expectClearPath(r, c, fp, start, goal);
}

TEST(OmplPlanner, StartInsideAWallFails) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = roomWithBox(fp);
  nav::OmplPlanner planner(quick());
  const nav::PlanResult r = planner.plan(c, fp, {0.0, 0.0, 0.0}, {1.3, 0.0, 0.0});
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason, "the start is in collision (no valid pose within 0.25 m)");
}

TEST(OmplPlanner, CancelStopsEarly) {
  const nav::Footprint fp = rectangle();
  const nav::Costmap c = corridorMap(fp);
  nav::OmplParams p = quick();
  p.time_budget = 60.0;  // only the cancel ends these
  const Pose2 start{1.0, 1.0, 0.0}, goal{5.0, 1.0, 0.0};
  for (const char* name : {"rrtstar", "prmstar"}) {
    SCOPED_TRACE(name);
    p.planner = name;
    nav::OmplPlanner planner(p);
    EXPECT_EQ(planner.plan(c, fp, start, goal, [] { return true; }).reason, "cancelled");
    int polls = 0;
    const nav::PlanResult r = planner.plan(c, fp, start, goal, [&] { return ++polls > 200; });
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.reason, "cancelled");
    EXPECT_GT(polls, 200);
  }
}
