// A*: optimal against brute-force Dijkstra on random small grids, goals in obstacles, closed
// rooms, smoothing that never runs into walls.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <queue>
#include <random>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/layers.hpp"

namespace nav = whereami::nav;

namespace {

// Dijkstra over the same passability and step costs, for comparison.
double dijkstra(const nav::AStarPlanner& a, const nav::Costmap& c, int start, int goal) {
  const int w = c.width(), h = c.height();
  std::vector<double> d(c.cells().size(), std::numeric_limits<double>::infinity());
  using E = std::pair<double, int>;
  std::priority_queue<E, std::vector<E>, std::greater<E>> q;
  d[start] = 0;
  q.emplace(0.0, start);
  while (!q.empty()) {
    auto [dc, u] = q.top();
    q.pop();
    if (dc > d[u]) continue;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int x = u % w + dx, y = u / w + dy;
        if (x < 0 || y < 0 || x >= w || y >= h) continue;
        const int v = y * w + x;
        if (c.cells()[v] >= a.params().lethal_cost) continue;
        const double nd = dc + (dx && dy ? std::sqrt(2.0) : 1.0) * a.cellWeight(c.cells()[v]);
        if (nd < d[v]) {
          d[v] = nd;
          q.emplace(nd, v);
        }
      }
    }
  }
  return d[goal];
}

nav::Footprint smallBox() { return {{-0.1, -0.1}, {0.1, -0.1}, {0.1, 0.1}, {-0.1, 0.1}}; }

}  // namespace

TEST(AStar, CostEqualsDijkstraOnRandomGrids) {
  std::mt19937 rng(7);
  nav::AStarPlanner astar;
  astar.setNarrowFrom(200);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int w = 5 + static_cast<int>(rng() % 20), h = 5 + static_cast<int>(rng() % 20);
    nav::Costmap c(w, h, 0.05, 0.0, 0.0);
    std::uniform_int_distribution<int> cost(0, 252);
    for (auto& v : c.cells()) {
      const int r = static_cast<int>(rng() % 10);
      v = r < 2 ? nav::kLethal : r < 4 ? static_cast<std::uint8_t>(cost(rng)) : 0;
    }
    const int start = static_cast<int>(rng() % c.cells().size());
    const int goal = static_cast<int>(rng() % c.cells().size());
    c.cells()[start] = 0;
    c.cells()[goal] = 0;
    double cost_a = -1.0;
    const auto path = astar.search(c, start, goal, 0.0, &cost_a);
    const double cost_d = dijkstra(astar, c, start, goal);
    if (!std::isfinite(cost_d)) {
      EXPECT_TRUE(path.empty()) << "trial " << trial;
      continue;
    }
    ASSERT_FALSE(path.empty()) << "trial " << trial;
    EXPECT_NEAR(cost_a, cost_d, 1e-3 * cost_d + 1e-3) << "trial " << trial;
    EXPECT_EQ(path.front(), start);
    EXPECT_EQ(path.back(), goal);
    for (std::size_t i = 1; i < path.size(); ++i) {
      EXPECT_LE(std::abs(path[i] % w - path[i - 1] % w), 1);
      EXPECT_LE(std::abs(path[i] / w - path[i - 1] / w), 1);
      EXPECT_LT(c.cells()[path[i]], 253);
    }
    ++compared;
  }
  EXPECT_GT(compared, 100);
}

namespace {

// 6 x 4 m room at 0.05 m with a wall across the middle and a 1 m door at its top.
nav::Costmap room(const nav::Footprint& fp, bool closed = false) {
  nav::Costmap c(120, 80, 0.05, 0.0, 0.0, nav::kFreeSpace);
  for (int x = 0; x < 120; ++x) c.at(x, 0) = c.at(x, 79) = nav::kLethal;
  for (int y = 0; y < 80; ++y) c.at(0, y) = c.at(119, y) = nav::kLethal;
  for (int y = 0; y < (closed ? 80 : 50); ++y) c.at(60, y) = nav::kLethal;
  nav::inflate(c, nav::inscribedRadius(fp), {0.3, 10.0});
  return c;
}

}  // namespace

TEST(AStar, PlansThroughTheDoorAndKeepsTheFootprintOffWalls) {
  const nav::Footprint fp = smallBox();
  const nav::Costmap c = room(fp);
  nav::AStarPlanner astar;
  const auto r = astar.plan(c, fp, {1.0, 1.0, 0.0}, {5.0, 1.0, 1.0});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.path.front().x, 1.0, 1e-9);
  EXPECT_NEAR(r.path.back().x, 5.0, 1e-9);
  EXPECT_NEAR(r.path.back().yaw, 1.0, 1e-9);
  bool through_door = false;
  for (std::size_t i = 0; i < r.path.size(); ++i) {
    EXPECT_LT(nav::footprintCost(c, fp, r.path[i]), nav::kLethal) << "pose " << i;
    if (std::fabs(r.path[i].x - 3.0) < 0.05) through_door = r.path[i].y > 2.5;
    if (i > 0) {
      EXPECT_LT(std::hypot(r.path[i].x - r.path[i - 1].x, r.path[i].y - r.path[i - 1].y), 0.08);
    }
  }
  EXPECT_TRUE(through_door);
  // Smoothing shortened it, and never made it costlier than the grid path's length allows.
  nav::AStarParams raw;
  raw.smooth = false;
  const auto r2 = nav::AStarPlanner(raw).plan(c, fp, {1.0, 1.0, 0.0}, {5.0, 1.0, 1.0});
  ASSERT_TRUE(r2.ok);
  EXPECT_LT(nav::pathLength(r.path), nav::pathLength(r2.path));
}

TEST(AStar, GoalInAnObstacleMovesWithinTolerance) {
  const nav::Footprint fp = smallBox();
  const nav::Costmap c = room(fp);
  nav::AStarParams p;
  p.default_tolerance = 0.3;
  nav::AStarPlanner astar(p);
  // On the dividing wall, near its free side.
  const auto r = astar.plan(c, fp, {1.0, 1.0, 0.0}, {3.025, 1.0, 0.0});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_LE(std::hypot(r.goal_used.x - 3.025, r.goal_used.y - 1.0), 0.3);
  p.default_tolerance = 0.05;
  const auto r2 = nav::AStarPlanner(p).plan(c, fp, {1.0, 1.0, 0.0}, {3.025, 1.0, 0.0});
  EXPECT_FALSE(r2.ok);
  EXPECT_NE(r2.reason.find("obstacle"), std::string::npos) << r2.reason;
}

TEST(AStar, ClosedRoomAndOutsideTheMapFailWithReasons) {
  const nav::Footprint fp = smallBox();
  const nav::Costmap c = room(fp, true);
  nav::AStarPlanner astar;
  const auto r = astar.plan(c, fp, {1.0, 1.0, 0.0}, {5.0, 1.0, 0.0});
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason, "no path to the goal");
  const auto r2 = astar.plan(c, fp, {1.0, 1.0, 0.0}, {50.0, 1.0, 0.0});
  EXPECT_FALSE(r2.ok);
  EXPECT_NE(r2.reason.find("outside"), std::string::npos);
}

TEST(AStar, StartNextToAWallStillGetsOut) {
  const nav::Footprint fp = smallBox();
  const nav::Costmap c = room(fp);
  nav::AStarPlanner astar;
  // 0.08 m from the west wall's face: inscribed cells around the start.
  const auto r = astar.plan(c, fp, {0.05 + 0.08 + 0.025, 2.0, 0.0}, {2.0, 2.0, 0.0});
  ASSERT_TRUE(r.ok) << r.reason;
}

TEST(AStar, CancelStops) {
  const nav::Footprint fp = smallBox();
  const nav::Costmap c = room(fp);
  nav::AStarPlanner astar;
  const auto r = astar.plan(c, fp, {1.0, 1.0, 0.0}, {5.0, 1.0, 0.0}, [] { return true; });
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason, "cancelled");
}

TEST(AStar, ClearanceCostIsTheInflationAtTheHalfWidth) {
  EXPECT_EQ(nav::clearanceCost(0.1, 0.15, 0.3, 10.0), nav::kInscribed);
  EXPECT_EQ(nav::clearanceCost(0.155, 0.1, 0.3, 10.0),
            static_cast<std::uint8_t>(252 * std::exp(-10.0 * 0.055)));
  EXPECT_EQ(nav::clearanceCost(0.5, 0.1, 0.3, 10.0), 1);
}
