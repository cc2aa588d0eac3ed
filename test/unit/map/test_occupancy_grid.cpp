#include <gtest/gtest.h>

#include <cmath>

#include "whereami/map/occupancy_grid.hpp"

using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;

TEST(OccupancyGrid, IndexingIsRowMajorFromTheOrigin) {
  OccupancyGrid g(4, 3, 0.5, Pose2{}, OccupancyGrid::kFree);
  g.at(3, 2) = OccupancyGrid::kOccupied;
  EXPECT_EQ(g.data()[2 * 4 + 3], OccupancyGrid::kOccupied);
  EXPECT_EQ(g.count(OccupancyGrid::kOccupied), 1u);
  EXPECT_EQ(g.count(OccupancyGrid::kFree), 11u);
}

TEST(OccupancyGrid, WorldToCellWithoutRotation) {
  OccupancyGrid g(4, 3, 0.5, Pose2{-1.0, -1.0, 0.0});
  int cx = -1, cy = -1;
  ASSERT_TRUE(g.worldToCell(-1.0, -1.0, &cx, &cy));
  EXPECT_EQ(cx, 0);
  EXPECT_EQ(cy, 0);
  ASSERT_TRUE(g.worldToCell(0.99, 0.49, &cx, &cy));
  EXPECT_EQ(cx, 3);
  EXPECT_EQ(cy, 2);
  EXPECT_FALSE(g.worldToCell(1.0, 0.0, &cx, &cy));  // right edge is outside
  EXPECT_FALSE(g.worldToCell(0.0, 0.5, &cx, &cy));  // top edge is outside
  EXPECT_FALSE(g.worldToCell(-1.01, 0.0, &cx, &cy));
  EXPECT_FALSE(g.worldToCell(NAN, 0.0, &cx, &cy));
}

TEST(OccupancyGrid, CellCentreRoundTripsWithRotation) {
  OccupancyGrid g(10, 7, 0.2, Pose2{3.0, -2.0, M_PI / 2});
  for (int y = 0; y < g.height(); ++y) {
    for (int x = 0; x < g.width(); ++x) {
      double wx, wy;
      g.cellCentre(x, y, &wx, &wy);
      int cx, cy;
      ASSERT_TRUE(g.worldToCell(wx, wy, &cx, &cy));
      EXPECT_EQ(cx, x);
      EXPECT_EQ(cy, y);
    }
  }
  // Rotated a quarter turn, the grid's x axis points along the map's y axis.
  double wx, wy;
  g.cellCentre(0, 0, &wx, &wy);
  EXPECT_NEAR(wx, 3.0 - 0.1, 1e-12);
  EXPECT_NEAR(wy, -2.0 + 0.1, 1e-12);
}

TEST(Pose2, ComposeWithInverseIsIdentity) {
  const Pose2 a{1.0, -2.0, 2.5};
  const Pose2 id = a.compose(a.inverse());
  EXPECT_NEAR(id.x, 0.0, 1e-12);
  EXPECT_NEAR(id.y, 0.0, 1e-12);
  EXPECT_NEAR(id.yaw, 0.0, 1e-12);
}

TEST(Pose2, NormalizeAngle) {
  EXPECT_NEAR(whereami::geometry::normalizeAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(whereami::geometry::normalizeAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(whereami::geometry::normalizeAngle(-3.0), -3.0, 1e-12);
  EXPECT_NEAR(whereami::geometry::normalizeAngle(7.0), 7.0 - 2 * M_PI, 1e-12);
}
