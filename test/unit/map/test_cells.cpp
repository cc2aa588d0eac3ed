// map/cells.hpp: cell classes at the thresholds' edges, class masks of a hand-made grid and bad
// thresholds; map::distanceToSurface against hand-computed distances.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "whereami/map/cells.hpp"
#include "whereami/map/distance_transform.hpp"
#include "whereami/map/occupancy_grid.hpp"

using whereami::geometry::Pose2;
using whereami::map::CellClass;
using whereami::map::cellMask;
using whereami::map::CellThresholds;
using whereami::map::classify;
using whereami::map::distanceToSurface;
using whereami::map::OccupancyGrid;

namespace {

// A grid of 0.1 m cells holding, row by row from the origin corner, the values of `rows`.
OccupancyGrid gridOf(const std::vector<std::vector<int>>& rows) {
  OccupancyGrid g(static_cast<int>(rows[0].size()), static_cast<int>(rows.size()), 0.1, Pose2{});
  for (int cy = 0; cy < g.height(); ++cy) {
    for (int cx = 0; cx < g.width(); ++cx) g.at(cx, cy) = static_cast<std::int8_t>(rows[cy][cx]);
  }
  return g;
}

}  // namespace

TEST(Cells, DefaultThresholdsAreMapServers) {
  const CellThresholds t;
  EXPECT_EQ(t.free_below, 20);
  EXPECT_EQ(t.occupied_from, 65);
}

TEST(Cells, ClassifiesAtTheEdges) {
  EXPECT_EQ(classify(-1), CellClass::kUnknown);
  EXPECT_EQ(classify(0), CellClass::kFree);
  EXPECT_EQ(classify(19), CellClass::kFree);
  EXPECT_EQ(classify(20), CellClass::kUnknown);
  EXPECT_EQ(classify(64), CellClass::kUnknown);
  EXPECT_EQ(classify(65), CellClass::kOccupied);
  EXPECT_EQ(classify(100), CellClass::kOccupied);
  // Values no grid should hold: any other negative is unknown, above 100 occupied.
  EXPECT_EQ(classify(-128), CellClass::kUnknown);
  EXPECT_EQ(classify(127), CellClass::kOccupied);
}

TEST(Cells, ClassifiesWithOtherThresholds) {
  const CellThresholds t{50, 50};  // no band between free and occupied: only -1 is unknown
  EXPECT_EQ(classify(-1, t), CellClass::kUnknown);
  EXPECT_EQ(classify(0, t), CellClass::kFree);
  EXPECT_EQ(classify(49, t), CellClass::kFree);
  EXPECT_EQ(classify(50, t), CellClass::kOccupied);
  const CellThresholds nothing_free{0, 101};  // everything but -1 is unknown
  EXPECT_EQ(classify(0, nothing_free), CellClass::kUnknown);
  EXPECT_EQ(classify(100, nothing_free), CellClass::kUnknown);
}

TEST(Cells, MasksAreRowMajorFromTheOrigin) {
  const OccupancyGrid g = gridOf({{0, 19, 20, -1},  //
                                  {64, 65, 100, 0},
                                  {-1, 10, 70, 30}});
  using Mask = std::vector<std::uint8_t>;
  EXPECT_EQ(cellMask(g, CellClass::kFree), (Mask{1, 1, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0}));
  EXPECT_EQ(cellMask(g, CellClass::kUnknown), (Mask{0, 0, 1, 1, 1, 0, 0, 0, 1, 0, 0, 1}));
  EXPECT_EQ(cellMask(g, CellClass::kOccupied), (Mask{0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0}));
  // With thresholds 30 / 60, 20 turns free and 64 occupied; 30 is unknown.
  const CellThresholds t{30, 60};
  EXPECT_EQ(cellMask(g, CellClass::kFree, t), (Mask{1, 1, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0}));
  EXPECT_EQ(cellMask(g, CellClass::kUnknown, t), (Mask{0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1}));
  EXPECT_EQ(cellMask(g, CellClass::kOccupied, t), (Mask{0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 1, 0}));
}

TEST(Cells, MaskOfAnEmptyGridIsEmpty) {
  EXPECT_TRUE(cellMask(OccupancyGrid(), CellClass::kFree).empty());
}

TEST(Cells, FreeBelowAboveOccupiedFromThrows) {
  const OccupancyGrid g = gridOf({{0, 50, 100}});
  EXPECT_THROW(cellMask(g, CellClass::kFree, CellThresholds{66, 65}), std::invalid_argument);
  EXPECT_THROW(cellMask(g, CellClass::kOccupied, CellThresholds{100, 0}), std::invalid_argument);
  EXPECT_NO_THROW(cellMask(g, CellClass::kFree, CellThresholds{65, 65}));
}

TEST(DistanceToSurface, AlongARow) {
  // One region cell in a row of five, 0.1 m cells: centre distances 2, 1, 0, 1, 2 cells less
  // half a cell, never negative.
  const std::vector<float> d = distanceToSurface(5, 1, {0, 0, 1, 0, 0}, 0.1);
  ASSERT_EQ(d.size(), 5u);
  const double expected[] = {0.15, 0.05, 0.0, 0.05, 0.15};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(d[i], expected[i], 1e-7) << "cell " << i;
}

TEST(DistanceToSurface, EuclideanOffTheAxes) {
  // Region: the cell at the origin corner of a 3 x 3 grid of 0.05 m cells.
  const std::vector<float> d = distanceToSurface(3, 3, {1, 0, 0, 0, 0, 0, 0, 0, 0}, 0.05);
  auto at = [&](int cx, int cy) { return d[static_cast<std::size_t>(cy) * 3 + cx]; };
  EXPECT_EQ(at(0, 0), 0.0f);
  EXPECT_NEAR(at(1, 0), 0.5 * 0.05, 1e-7);
  EXPECT_NEAR(at(0, 2), 1.5 * 0.05, 1e-7);
  EXPECT_NEAR(at(1, 1), (std::sqrt(2.0) - 0.5) * 0.05, 1e-6);
  EXPECT_NEAR(at(2, 1), (std::sqrt(5.0) - 0.5) * 0.05, 1e-6);
  EXPECT_NEAR(at(2, 2), (std::sqrt(8.0) - 0.5) * 0.05, 1e-6);
}

TEST(DistanceToSurface, DepthIsTheDistanceToTheComplementsSurface) {
  // A 5 x 5 block in a 7 x 7 grid of 1 m cells: outside it the distance to its surface, inside
  // (the complement's distance) the depth below it; half a cell on either side of a face.
  const int w = 7, h = 7;
  std::vector<std::uint8_t> block(w * h), rest(w * h);
  for (int cy = 0; cy < h; ++cy) {
    for (int cx = 0; cx < w; ++cx) {
      const bool in = cx >= 1 && cx <= 5 && cy >= 1 && cy <= 5;
      block[cy * w + cx] = in;
      rest[cy * w + cx] = !in;
    }
  }
  const std::vector<float> outside = distanceToSurface(w, h, block, 1.0);
  const std::vector<float> depth = distanceToSurface(w, h, rest, 1.0);
  auto at = [&](const std::vector<float>& d, int cx, int cy) { return d[cy * w + cx]; };
  EXPECT_FLOAT_EQ(at(outside, 0, 3), 0.5f);  // just outside the left face
  EXPECT_FLOAT_EQ(at(depth, 1, 3), 0.5f);    // just inside it
  EXPECT_FLOAT_EQ(at(depth, 2, 3), 1.5f);
  EXPECT_FLOAT_EQ(at(depth, 3, 3), 2.5f);  // the centre, three cells from every side
  EXPECT_FLOAT_EQ(at(depth, 2, 2), 1.5f);  // nearest outside cells straight left and down
  EXPECT_FLOAT_EQ(at(outside, 0, 0), static_cast<float>(std::sqrt(2.0) - 0.5));  // a corner
  EXPECT_EQ(at(outside, 3, 3), 0.0f);
  EXPECT_EQ(at(depth, 0, 0), 0.0f);
}

TEST(DistanceToSurface, NoRegionIsFarAway) {
  const std::vector<float> d = distanceToSurface(4, 3, std::vector<std::uint8_t>(12, 0), 0.05);
  for (float v : d) EXPECT_GT(v, 5.0 * 0.05);  // farther than anything in the grid
}

TEST(DistanceTransform, KeptImagesGiveDistanceTosDistancesWithoutAllocatingAgain) {
  // One transform used again and again, as a costmap inflated every cycle uses it: the same
  // distances as distanceTo on each grid, the same buffer while the size stays, and a change
  // of size handled.
  whereami::map::DistanceTransform transform;
  const auto grid = [](int w, int h, int tx, int ty) {
    std::vector<std::uint8_t> g(static_cast<std::size_t>(w) * h, 0);
    g[static_cast<std::size_t>(ty) * w + tx] = 1;
    return g;
  };
  const auto a = grid(30, 20, 3, 4), b = grid(30, 20, 25, 17), c = grid(7, 50, 6, 0);
  const float* first = transform.compute(30, 20, a).data();
  EXPECT_EQ(transform.compute(30, 20, a), whereami::map::distanceTo(30, 20, a));
  EXPECT_FLOAT_EQ(transform.compute(30, 20, a)[4 * 30 + 6], 3.0f);  // three cells right
  const std::vector<float>& db = transform.compute(30, 20, b);
  EXPECT_EQ(db.data(), first);
  EXPECT_EQ(db, whereami::map::distanceTo(30, 20, b));
  EXPECT_FLOAT_EQ(db[17 * 30 + 25], 0.0f);
  EXPECT_FLOAT_EQ(db[13 * 30 + 22], 5.0f);  // (3, 4) cells away
  EXPECT_EQ(transform.compute(7, 50, c), whereami::map::distanceTo(7, 50, c));
  EXPECT_EQ(transform.compute(7, 50, c).size(), 350u);
}
