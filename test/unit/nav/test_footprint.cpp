// Footprints: both robots' from their URDFs, costmap_2d's string form, radii, cost checks.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "whereami/nav/footprint.hpp"
#include "whereami/sim/robot_model.hpp"

namespace nav = whereami::nav;

namespace {

nav::Footprint fromUrdf(const std::string& robot) {
  const std::string path = std::string(WHEREAMI_SOURCE_DIR) + "/urdf/" + robot + ".urdf";
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return nav::footprintFromModel(whereami::sim::parseRobotModel(s.str(), path));
}

void bounds(const nav::Footprint& f, double* min_x, double* max_x, double* max_abs_y) {
  *min_x = 1e9;
  *max_x = -1e9;
  *max_abs_y = 0.0;
  for (const auto& p : f) {
    *min_x = std::min(*min_x, p.x);
    *max_x = std::max(*max_x, p.x);
    *max_abs_y = std::max(*max_abs_y, std::fabs(p.y));
  }
}

}  // namespace

// Benchmark: chassis 0.4 x 0.2 centred on the axle; wheels r 0.1, 0.05 wide at y = +-0.13.
TEST(Footprint, BenchmarkRobotFromItsUrdf) {
  const nav::Footprint f = fromUrdf("benchmark");
  double min_x, max_x, max_y;
  bounds(f, &min_x, &max_x, &max_y);
  EXPECT_NEAR(min_x, -0.2, 1e-6);
  EXPECT_NEAR(max_x, 0.25, 1e-6);   // the camera cube on the front
  EXPECT_NEAR(max_y, 0.155, 1e-6);  // the wheels' outer faces
  EXPECT_NEAR(nav::inscribedRadius(f), 0.155, 1e-3);
  EXPECT_NEAR(nav::circumscribedRadius(f), std::hypot(0.25, 0.025), 1e-6);
  // Chassis corners, wheel corners, camera corners: no run of near-collinear points.
  EXPECT_LE(f.size(), 12u) << nav::toString(f);
}

// Alternative: the axle 0.15 m behind the chassis centre, so the chassis reaches 0.35 m ahead
// of base_footprint (its camera cube 0.4 m) and 0.05 m behind it; the wheels (r 0.1) reach
// 0.1 m behind.
TEST(Footprint, AlternativeRobotIsOffCentre) {
  const nav::Footprint f = fromUrdf("alternative");
  double min_x, max_x, max_y;
  bounds(f, &min_x, &max_x, &max_y);
  EXPECT_NEAR(max_x, 0.4, 1e-6);
  EXPECT_NEAR(min_x, -0.1, 1e-3);
  EXPECT_NEAR(max_y, 0.155, 1e-6);
  EXPECT_NEAR(nav::inscribedRadius(f), 0.1, 2e-3);
  EXPECT_NEAR(nav::circumscribedRadius(f), std::hypot(0.4, 0.025), 1e-6);
}

TEST(Footprint, WidthIsTheNarrowestGapItPasses) {
  // a 0.4 x 0.3 box anywhere about its origin, turned or not: 0.3
  EXPECT_NEAR(nav::footprintWidth({{-0.1, -0.15}, {0.3, -0.15}, {0.3, 0.15}, {-0.1, 0.15}}), 0.3,
              1e-12);
  EXPECT_NEAR(nav::footprintWidth(nav::transformed(
                  {{-0.1, -0.15}, {0.3, -0.15}, {0.3, 0.15}, {-0.1, 0.15}}, {0.5, -2.0, 0.7})),
              0.3, 1e-12);
  // a right triangle with legs 3 and 4: its height over the hypotenuse, 2.4
  EXPECT_NEAR(nav::footprintWidth({{0.0, 0.0}, {4.0, 0.0}, {0.0, 3.0}}), 2.4, 1e-12);
  // a circle's polygon: its diameter, within the polygon's flattening
  EXPECT_NEAR(nav::footprintWidth(nav::circleFootprint(0.2)), 0.4, 0.01);
  EXPECT_EQ(nav::footprintWidth({{0.0, 0.0}, {1.0, 0.0}}), 0.0);
  // both robots pass what their wheels' outer faces (and the padding) pass
  EXPECT_NEAR(nav::footprintWidth(fromUrdf("benchmark")), 0.31, 1e-3);
  EXPECT_NEAR(nav::footprintWidth(fromUrdf("alternative")), 0.31, 1e-3);
}

TEST(Footprint, ParsesCostmap2dStrings) {
  const nav::Footprint f =
      nav::parseFootprint("[[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]");
  ASSERT_EQ(f.size(), 4u);
  EXPECT_NEAR(nav::inscribedRadius(f), 0.1, 1e-12);
  EXPECT_THROW(nav::parseFootprint("[[0, 0], [1, 1]]"), std::invalid_argument);
  EXPECT_THROW(nav::parseFootprint("[[0, 0], [1, 1], [2, 2]]"), std::invalid_argument);  // no area
  EXPECT_THROW(nav::parseFootprint("[[0, 0], [1, x], [2, 0]]"), std::invalid_argument);
  EXPECT_THROW(nav::parseFootprint("not a list"), std::invalid_argument);
  EXPECT_THROW(nav::circleFootprint(0.0), std::invalid_argument);
  const nav::Footprint c = nav::circleFootprint(0.25);
  EXPECT_GE(nav::inscribedRadius(c), 0.25 - 1e-9);
  EXPECT_LT(nav::circumscribedRadius(c), 0.27);
}

TEST(Footprint, CostUnderTheOutlineAndCellsUnderTheWhole) {
  const nav::Footprint box = {{-0.2, -0.1}, {0.2, -0.1}, {0.2, 0.1}, {-0.2, 0.1}};
  nav::Costmap c(40, 40, 0.05, -1.0, -1.0, 0);
  EXPECT_EQ(nav::footprintCost(c, box, {0.0, 0.0, 0.0}), 0);
  int cx, cy;
  ASSERT_TRUE(c.worldToCell(0.3, 0.0, &cx, &cy));
  c.at(cx, cy) = nav::kLethal;
  EXPECT_EQ(nav::footprintCost(c, box, {0.0, 0.0, 0.0}), 0) << "0.1 m beyond the front";
  EXPECT_EQ(nav::footprintCost(c, box, {0.1, 0.0, 0.0}), nav::kLethal) << "touching the front";
  EXPECT_EQ(nav::footprintCost(c, box, {0.0, 0.0, M_PI / 2}), 0) << "turned, the side is 0.1 m";
  // Beyond the grid: `outside`.
  EXPECT_EQ(nav::footprintCost(c, box, {0.95, 0.0, 0.0}, nav::kNoInformation), nav::kNoInformation);
  // 0.4 x 0.2 m at 0.05 m whose edges lie on cell boundaries: the 8 x 4 cells inside, and at
  // most the ring of cells its outline touches.
  const auto cells = nav::footprintCells(c, box, {0.01, 0.01, 0.0});
  EXPECT_GE(cells.size(), 8u * 4u);
  EXPECT_LE(cells.size(), 9u * 5u);
  for (const auto& [x, y] : cells) {
    double px, py;
    c.cellCentre(x, y, &px, &py);
    EXPECT_LE(std::fabs(px - 0.01), 0.2 + 0.05);
    EXPECT_LE(std::fabs(py - 0.01), 0.1 + 0.05);
  }
}

// A robot pressed into an obstacle, as when the odometry slips on against something only the
// bumper felt and the robot's costmap pose runs on over the bumper's mark: backing straight
// out must take it out step by step. Counted on the outline, a mark lying inside the
// footprint is crossed by its sides only, and backing brings the whole front edge onto it: the
// count rose, and the robot was held where it was.
TEST(Footprint, LethalDepthFallsAsARobotBacksOutOfAnObstacle) {
  const nav::Footprint box = {{-0.3, -0.15}, {0.3, -0.15}, {0.3, 0.15}, {-0.3, 0.15}};
  nav::Costmap c(80, 80, 0.05, -2.0, -2.0, 0);
  for (int y = 0; y < c.height(); ++y) {
    for (int x = 0; x < c.width(); ++x) {
      double px, py;
      c.cellCentre(x, y, &px, &py);
      // a strip 0.1 m deep, wider than the robot, inside its front half
      if (px >= 0.1 && px <= 0.2 && std::fabs(py) <= 0.3) c.at(x, y) = nav::kLethal;
    }
  }
  const double x0 = 0.013;  // off the cell boundaries
  int previous = nav::footprintLethalCells(c, box, {x0, 0.0, 0.0});
  EXPECT_GE(previous, 2 * 6) << "the strip under the front half";
  for (double back = 0.02; back <= 0.3 + 1e-9; back += 0.02) {
    const int depth = nav::footprintLethalCells(c, box, {x0 - back, 0.0, 0.0});
    EXPECT_LE(depth, previous) << "backed " << back << " m";
    previous = depth;
  }
  EXPECT_EQ(nav::footprintLethalCells(c, box, {x0 - 0.3, 0.0, 0.0}), 0) << "out";
  // Unknown cells count as deep as lethal ones.
  nav::Costmap u(40, 40, 0.05, -1.0, -1.0, nav::kNoInformation);
  EXPECT_GT(nav::footprintLethalCells(u, box, {0.0, 0.0, 0.0}), 0);
}
