// The navigation core in closed loop in the office (nav/nav_rig.hpp), at places where it once
// stalled, and on seeded random goals for both robots: every goal reached, no recovery, no
// long stand. The stalls were found with tools/nav_trials (docs/nav.md).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "whereami/map/map_loader.hpp"
#include "whereami/nav/nav_rig.hpp"

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

namespace {

const whereami::map::OccupancyGrid& office() {
  static const whereami::map::OccupancyGrid map =
      whereami::map::loadMap(std::string(WHEREAMI_SOURCE_DIR) + "/maps/office.yaml");
  return map;
}

std::string eventsOf(const nav::GoalRun& r) {
  std::string s;
  for (const auto& e : r.events) s += "\n  " + e;
  return s;
}

nav::NavRigParams rigFor(bool alternative) {
  nav::NavRigParams p;
  p.footprint = nav::footprintFromUrdfFile(std::string(WHEREAMI_SOURCE_DIR) + "/urdf/" +
                                           (alternative ? "alternative" : "benchmark") + ".urdf");
  return p;
}

}  // namespace

// Leaving the kitchen door southwards at rest, off the plan: each rollout's end was scored by
// the cell it ended in, so the 2 cm a slow start covers scored nothing, and the goal's
// distance was taken round the plan's kink. The alternative robot turned back and forth on the
// spot through every recovery and the goal was aborted.
TEST(NavRig, TheAlternativeRobotLeavesTheKitchenDoorWithoutStanding) {
  nav::NavRig rig(office(), rigFor(true));
  rig.place({23.193, 12.169, -1.207});
  const nav::GoalRun r = rig.drive({17.88, 7.48, -0.65}, 120.0);
  ASSERT_TRUE(r.reached) << r.reason << eventsOf(r);
  EXPECT_EQ(r.recoveries, 0) << eventsOf(r);
  EXPECT_LT(r.longest_stand, 2.0);
  EXPECT_LT(r.off, 0.06);
}

// From the lecture room's north-east corner to room B: the goal's distance ran through the
// 0.15 m gap where the lecture room's north and east walls do not quite meet (the local
// costmap's cells there are beyond the alternative robot's inscribed radius, 0.11 m about
// its rear axle), so a way no robot fits through scored as progress and the robot crept along
// the wall towards it, 0.2 m in 10 s, through the recoveries.
TEST(NavRig, TheAlternativeRobotTakesTheLectureRoomsDoorNotAGapInItsWalls) {
  nav::NavRig rig(office(), rigFor(true));
  rig.place({12.53, 7.72, -2.83});
  const nav::GoalRun r = rig.drive({8.72, 18.38, -1.63}, 150.0);
  ASSERT_TRUE(r.reached) << r.reason << eventsOf(r);
  EXPECT_EQ(r.recoveries, 0) << eventsOf(r);
  EXPECT_LT(r.longest_stand, 2.0);
  EXPECT_LT(r.time, 60.0);
}

class NavRigOffice : public ::testing::TestWithParam<bool> {};

TEST_P(NavRigOffice, SeededRandomGoalsAreReachedWithoutARecovery) {
  nav::NavRig rig(office(), rigFor(GetParam()));
  std::mt19937 rng(7);
  rig.place({3.0, 10.75, 0.0});  // the office world's spawn
  for (int g = 0; g < 5; ++g) {
    const Pose2 goal = rig.randomGoal(&rng, 0.5, 3.0);
    const nav::GoalRun r = rig.drive(goal, 300.0);
    SCOPED_TRACE("goal " + std::to_string(g + 1) + " (" + std::to_string(goal.x) + ", " +
                 std::to_string(goal.y) + ")" + eventsOf(r));
    ASSERT_TRUE(r.reached) << r.reason;
    EXPECT_EQ(r.recoveries, 0);
    EXPECT_LT(r.longest_stand, 5.0);
    EXPECT_LT(r.off, 0.06);
  }
}

INSTANTIATE_TEST_SUITE_P(BothRobots, NavRigOffice, ::testing::Values(false, true),
                         [](const auto& info) {
                           return std::string(info.param ? "alternative" : "benchmark");
                         });

TEST(NavRig, RefusesABadSetUp) {
  nav::NavRigParams p = rigFor(false);
  p.nav.controller = "teb";
  EXPECT_THROW(nav::NavRig(office(), p), std::invalid_argument);
  p = rigFor(false);
  p.nav.planner = "ompl";
  EXPECT_THROW(nav::NavRig(office(), p), std::invalid_argument);
  p = rigFor(false);
  p.nav.dwa.sim_time = -1.0;
  EXPECT_THROW(nav::NavRig(office(), p), std::invalid_argument);
  p = rigFor(false);
  p.lag = 1.0;
  EXPECT_THROW(nav::NavRig(office(), p), std::invalid_argument);
  p.lag = 0.3;
  p.footprint.resize(2);
  EXPECT_THROW(nav::NavRig(office(), p), std::invalid_argument);
}
