// Costmap grid, layers and inflation against costmap_2d's formula, on hand-built grids.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "whereami/nav/costmap.hpp"
#include "whereami/nav/layers.hpp"

namespace nav = whereami::nav;

TEST(Costmap, WorldToCellAndBack) {
  nav::Costmap c(10, 5, 0.1, -0.5, -0.25);
  int cx, cy;
  ASSERT_TRUE(c.worldToCell(0.0, 0.0, &cx, &cy));
  EXPECT_EQ(cx, 5);
  EXPECT_EQ(cy, 2);
  EXPECT_FALSE(c.worldToCell(0.6, 0.0, &cx, &cy));
  double x, y;
  c.cellCentre(0, 0, &x, &y);
  EXPECT_NEAR(x, -0.45, 1e-12);
  EXPECT_NEAR(y, -0.2, 1e-12);
}

TEST(Costmap, MoveOriginKeepsWhatStaysInside) {
  nav::Costmap c(4, 4, 1.0, 0.0, 0.0, 0);
  c.at(2, 2) = 7;
  c.moveOrigin(1.0, 1.0, 9);
  EXPECT_DOUBLE_EQ(c.originX(), 1.0);
  EXPECT_EQ(c.at(1, 1), 7);
  EXPECT_EQ(c.at(3, 3), 9);  // new
}

TEST(Costmap, OccupancyValuesAsCostmap2d) {
  EXPECT_EQ(nav::toOccupancyValue(0), 0);
  EXPECT_EQ(nav::toOccupancyValue(253), 99);
  EXPECT_EQ(nav::toOccupancyValue(254), 100);
  EXPECT_EQ(nav::toOccupancyValue(255), -1);
  EXPECT_EQ(nav::toOccupancyValue(1), 1);
  EXPECT_EQ(nav::toOccupancyValue(252), 1 + 97 * 251 / 251);
}

TEST(Inflation, ValuesFollowTheFormula) {
  // One lethal cell in the middle of an 41 x 41 grid at 0.05 m.
  const double res = 0.05, inscribed = 0.12;
  nav::InflationParams p{0.5, 7.0};
  nav::Costmap c(41, 41, res, 0.0, 0.0, nav::kFreeSpace);
  c.at(20, 20) = nav::kLethal;
  nav::inflate(c, inscribed, p);
  for (int y = 0; y < 41; ++y) {
    for (int x = 0; x < 41; ++x) {
      const double d = std::hypot(x - 20, y - 20) * res;
      std::uint8_t want;
      if (d == 0.0) {
        want = nav::kLethal;
      } else if (d <= inscribed) {
        want = nav::kInscribed;
      } else if (d > p.inflation_radius + 1e-9) {
        want = nav::kFreeSpace;
      } else {
        want = static_cast<std::uint8_t>(252.0 * std::exp(-7.0 * (d - inscribed)));
      }
      ASSERT_EQ(c.at(x, y), want) << "cell " << x << ", " << y << " at " << d << " m";
    }
  }
}

TEST(Inflation, UnknownStaysUnknownUnlessInscribed) {
  nav::Costmap c(20, 1, 0.05, 0.0, 0.0, nav::kNoInformation);
  c.at(0, 0) = nav::kLethal;
  nav::inflate(c, 0.1, {0.5, 3.0});
  EXPECT_EQ(c.at(1, 0), nav::kInscribed);  // 0.05 m
  EXPECT_EQ(c.at(2, 0), nav::kInscribed);  // 0.10 m
  EXPECT_EQ(c.at(3, 0), nav::kNoInformation);
}

namespace {

// A laser at (1, 1) of a 4 x 4 m grid at 0.1 m looking along +x.
nav::LaserObservation beamAlongX(double range, bool hit) {
  nav::LaserObservation o;
  o.origin = {1.05, 1.05};
  o.ends.push_back({1.05 + range, 1.05});
  o.hit.push_back(hit);
  return o;
}

}  // namespace

TEST(ObstacleLayer, MarksHitsAndClearsAlongTheBeam) {
  nav::ObstacleLayer layer({8.0, 10.0});
  nav::Costmap master(40, 40, 0.1, 0.0, 0.0);
  layer.matchGeometry(master);
  layer.addObservation(beamAlongX(2.0, true));
  int cx, cy;
  ASSERT_TRUE(master.worldToCell(3.05, 1.05, &cx, &cy));
  EXPECT_EQ(layer.marks().at(cx, cy), nav::kLethal);
  // The person walks away: the next beam passes through to the wall behind.
  layer.addObservation(beamAlongX(2.6, true));
  EXPECT_EQ(layer.marks().at(cx, cy), nav::kFreeSpace) << "a ghost stayed behind";
  ASSERT_TRUE(master.worldToCell(3.65, 1.05, &cx, &cy));
  EXPECT_EQ(layer.marks().at(cx, cy), nav::kLethal);
  // A beam with no return clears without marking.
  layer.addObservation(beamAlongX(10.0, false));
  EXPECT_EQ(layer.marks().at(cx, cy), nav::kFreeSpace);
  for (auto v : layer.marks().cells()) EXPECT_NE(v, nav::kLethal);
}

TEST(ObstacleLayer, RangesLimitMarkingAndClearing) {
  nav::ObstacleLayer layer({1.0, 1.5});
  nav::Costmap master(40, 40, 0.1, 0.0, 0.0);
  layer.matchGeometry(master);
  layer.addObservation(beamAlongX(1.2, true));  // beyond obstacle_range: no mark
  for (auto v : layer.marks().cells()) EXPECT_NE(v, nav::kLethal);
  layer.addObservation(beamAlongX(0.5, true));
  int cx, cy;
  ASSERT_TRUE(master.worldToCell(1.55, 1.05, &cx, &cy));
  EXPECT_EQ(layer.marks().at(cx, cy), nav::kLethal);
  // A mark at 2.5 m is beyond raytrace_range of a beam passing through it: it stays.
  nav::Costmap far(40, 40, 0.1, 0.0, 0.0);
  nav::ObstacleLayer l2({8.0, 1.5});
  l2.matchGeometry(far);
  l2.addObservation(beamAlongX(2.5, true));
  l2.addObservation(beamAlongX(3.5, true));
  ASSERT_TRUE(far.worldToCell(3.55, 1.05, &cx, &cy));
  EXPECT_EQ(l2.marks().at(cx, cy), nav::kLethal);
}

TEST(ObstacleLayer, ScanObservationGeometry) {
  // Three beams: -90, 0, +90 degrees; a NaN, a hit, an inf.
  const std::vector<float> ranges = {std::numeric_limits<float>::quiet_NaN(), 2.0f,
                                     std::numeric_limits<float>::infinity()};
  const whereami::geometry::Pose2 laser{1.0, 2.0, M_PI / 2};
  const auto o =
      nav::observationFromScan(ranges, -M_PI / 2, M_PI / 2, 0.1, 30.0, laser, false, 5.0);
  ASSERT_EQ(o.ends.size(), 2u);
  EXPECT_TRUE(o.hit[0]);
  EXPECT_NEAR(o.ends[0].x, 1.0, 1e-9);
  EXPECT_NEAR(o.ends[0].y, 4.0, 1e-9);
  EXPECT_FALSE(o.hit[1]);
  EXPECT_NEAR(o.ends[1].x, -4.0, 1e-9);  // +90 deg of a laser facing +y: -x, clear to 5 m
  EXPECT_NEAR(o.ends[1].y, 2.0, 1e-9);
  // Upside down, angles mirror.
  const auto f = nav::observationFromScan(ranges, -M_PI / 2, M_PI / 2, 0.1, 30.0, laser, true, 5.0);
  EXPECT_NEAR(f.ends[1].x, 6.0, 1e-9);
}

TEST(StaticLayer, SamplesTheMapIntoAnotherFrame) {
  whereami::map::OccupancyGrid map(20, 20, 0.1, {-1.0, -1.0, 0.0}, 0);
  map.at(15, 10) = 100;  // the cell centred at (0.55, 0.05)
  map.at(0, 0) = -1;
  nav::StaticLayer layer(map, true);
  // A costmap in a frame shifted by (+0.5, 0) (the map at x = -0.5 there).
  nav::Costmap master(20, 20, 0.1, -1.0, -1.0);
  layer.setMapInCostmap({-0.5, 0.0, 0.0});
  layer.updateCosts(master, 0.0);
  int cx, cy;
  ASSERT_TRUE(master.worldToCell(0.05, 0.05, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kLethal);
  ASSERT_TRUE(master.worldToCell(0.95, 0.05, &cx, &cy));  // beyond the map: unknown
  EXPECT_EQ(master.at(cx, cy), nav::kNoInformation);
  // Not tracking unknown space: unknown and beyond read free.
  nav::StaticLayer lax(map, false);
  lax.updateCosts(master, 0.0);
  EXPECT_EQ(master.at(cx, cy), nav::kFreeSpace);
}

TEST(BumperLayer, MarksTheTouchedEdgeForItsKeepTime) {
  const nav::Footprint box = {{-0.2, -0.1}, {0.2, -0.1}, {0.2, 0.1}, {-0.2, 0.1}};
  nav::BumperLayer layer({10.0, 0.4, 0.1});
  nav::Costmap master(60, 60, 0.05, -1.5, -1.5);
  // Robot at the origin facing +y; contact at its front (x = +0.2 in the base frame).
  layer.addContact(box, {0.0, 0.0, M_PI / 2}, {0.2, 0.0}, 0.0);
  layer.updateCosts(master, 1.0);
  int cx, cy;
  ASSERT_TRUE(master.worldToCell(0.0, 0.25, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kLethal) << "in front of the robot";
  ASSERT_TRUE(master.worldToCell(0.15, 0.25, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kLethal) << "the strip is 0.4 m wide";
  ASSERT_TRUE(master.worldToCell(0.0, -0.25, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kFreeSpace) << "behind is untouched";
  EXPECT_EQ(layer.activeMarks(5.0), 1u);
  nav::Costmap later(60, 60, 0.05, -1.5, -1.5);
  layer.updateCosts(later, 11.0);
  for (auto v : later.cells()) EXPECT_EQ(v, nav::kFreeSpace) << "kept longer than keep_time";
}

TEST(BumperLayer, ThePressedTouchFollowsTheRobotAsItsOdometrySlips) {
  const nav::Footprint box = {{-0.2, -0.1}, {0.2, -0.1}, {0.2, 0.1}, {-0.2, 0.1}};
  nav::BumperLayer layer({10.0, 0.4, 0.1});
  layer.addContact(box, {0.0, 0.0, M_PI / 2}, {0.2, 0.0}, 0.0);
  layer.addContact(box, {0.0, 0.0, M_PI / 2}, {-0.2, 0.0}, 0.0);  // then one behind
  // Pressed on, the wheels slip: the odometry says 0.3 m further along +y at t = 8 s. The last
  // mark (behind) moves with the robot and is kept from then; the first stays where it was.
  layer.moveLastContact({0.0, 0.3, M_PI / 2}, 8.0);
  nav::Costmap master(60, 60, 0.05, -1.5, -1.5);
  layer.updateCosts(master, 9.0);
  int cx, cy;
  ASSERT_TRUE(master.worldToCell(0.0, 0.3 - 0.25, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kLethal) << "behind the robot where it is now";
  ASSERT_TRUE(master.worldToCell(0.0, -0.25, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kFreeSpace) << "no longer where it was";
  ASSERT_TRUE(master.worldToCell(0.0, 0.25, &cx, &cy));
  EXPECT_EQ(master.at(cx, cy), nav::kLethal) << "the earlier mark stays";
  EXPECT_EQ(layer.activeMarks(15.0), 1u) << "the moved mark's keep time restarted at 8 s";
  nav::BumperLayer empty({10.0, 0.4, 0.1});
  empty.moveLastContact({0.0, 0.3, 0.0}, 1.0);  // nothing to move
  EXPECT_EQ(empty.activeMarks(1.0), 0u);
}

TEST(LayeredCostmap, RollingWindowFollowsTheRobotAndInflates) {
  const nav::Footprint box = {{-0.2, -0.15}, {0.2, -0.15}, {0.2, 0.15}, {-0.2, 0.15}};
  nav::LayeredCostmap lc(nav::Costmap(40, 40, 0.05, -1.0, -1.0), {0.4, 10.0}, box, true);
  lc.addLayer(std::make_unique<nav::ObstacleLayer>(nav::ObstacleParams{8.0, 10.0}));
  lc.centreOn(5.0, 5.0);
  EXPECT_NEAR(lc.costmap().originX(), 4.0, 1e-9);
  nav::LaserObservation o;
  o.origin = {5.0, 5.0};
  o.ends = {{5.52, 5.02}};
  o.hit = {true};
  lc.layer<nav::ObstacleLayer>()->addObservation(o);
  lc.update(0.0);
  int cx, cy;
  ASSERT_TRUE(lc.costmap().worldToCell(5.52, 5.02, &cx, &cy));
  EXPECT_EQ(lc.costmap().at(cx, cy), nav::kLethal);
  EXPECT_EQ(lc.costmap().at(cx - 2, cy), nav::kInscribed);  // 0.10 m < inscribed 0.15
  EXPECT_GT(lc.costmap().at(cx - 5, cy), nav::kFreeSpace);  // 0.25 m, inflated
  EXPECT_LT(lc.costmap().at(cx - 5, cy), nav::kInscribed);
  EXPECT_NEAR(lc.inscribedRadius(), 0.15, 1e-9);
  // Moving on keeps the mark in the world, not in the window.
  lc.centreOn(5.2, 5.0);
  lc.update(0.0);
  ASSERT_TRUE(lc.costmap().worldToCell(5.52, 5.02, &cx, &cy));
  EXPECT_EQ(lc.costmap().at(cx, cy), nav::kLethal);
}

TEST(StaticLayer, OnItsOwnMapCopiesCellForCellAsTheGeneralPathWould) {
  whereami::map::OccupancyGrid map(30, 20, 0.05, {-1.0, -0.5, 0.0}, 0);
  for (int i = 0; i < 30; ++i) map.at(i, (i * 7) % 20) = (i % 3 == 0) ? -1 : 100;
  nav::StaticLayer layer(map, true);
  nav::Costmap fast(34, 24, 0.05, -1.1, -0.6);  // two cells of margin: beyond reads unknown
  layer.updateCosts(fast, 0.0);
  nav::Costmap general(34, 24, 0.05, -1.1, -0.6);
  layer.setMapInCostmap({0.0, 0.0, 1e-7});  // not aligned: the per-cell transform
  layer.updateCosts(general, 0.0);
  EXPECT_EQ(fast.cells(), general.cells());
  int cx, cy;
  ASSERT_TRUE(fast.worldToCell(-1.0 + 0.025, -0.5 + 0.025, &cx, &cy));
  EXPECT_EQ(fast.at(cx, cy), nav::kNoInformation);  // map cell (0, 0): -1
  EXPECT_EQ(fast.at(0, 0), nav::kNoInformation);    // beyond the map
}

TEST(LayeredCostmap, UpdatesMatterOnlyWhenSomethingChanged) {
  const nav::Footprint box = {{-0.2, -0.15}, {0.2, -0.15}, {0.2, 0.15}, {-0.2, 0.15}};
  nav::LayeredCostmap lc(nav::Costmap(40, 40, 0.05, -1.0, -1.0), {0.4, 10.0}, box, true);
  lc.addLayer(std::make_unique<nav::ObstacleLayer>(nav::ObstacleParams{8.0, 10.0}));
  EXPECT_TRUE(lc.dirty());
  lc.update(0.0);
  EXPECT_FALSE(lc.dirty());
  lc.centreOn(0.0, 0.0);  // where it is already
  EXPECT_FALSE(lc.dirty());
  lc.centreOn(0.3, 0.0);
  EXPECT_TRUE(lc.dirty());
  lc.update(0.0);
  lc.clear();
  EXPECT_TRUE(lc.dirty());
}
