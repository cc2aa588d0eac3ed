// LikelihoodMap: the distance field against a brute-force Euclidean distance, ray casts against
// a brute-force fine march, free-space sampling, cell classes and construction errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/likelihood_map.hpp"

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
using whereami::mcl::LikelihoodMap;
using whereami::mcl::Rng;
using whereami::mcl::uniform;

namespace {

bool valueIsFree(int8_t v) { return v >= 0 && v < 20; }
bool valueIsOccupied(int8_t v) { return v >= 65; }

// A grid with every value class represented: occupied 65..100, unknown -1 or 20..64, free 0..19.
OccupancyGrid randomGrid(int w, int h, double res, const Pose2& origin, double p_occupied,
                         double p_unknown, std::uint64_t seed) {
  OccupancyGrid g(w, h, res, origin, OccupancyGrid::kFree);
  Rng rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto& v : g.data()) {
    const double r = u(rng);
    if (r < p_occupied) {
      v = static_cast<int8_t>(std::uniform_int_distribution<int>(65, 100)(rng));
    } else if (r < p_occupied + p_unknown) {
      v = u(rng) < 0.5 ? int8_t{-1}
                       : static_cast<int8_t>(std::uniform_int_distribution<int>(20, 64)(rng));
    } else {
      v = static_cast<int8_t>(std::uniform_int_distribution<int>(0, 19)(rng));
    }
  }
  return g;
}

// Fill the grid-frame cell rectangle [x0, x1] x [y0, y1] (inclusive) with `value`.
void fillRect(OccupancyGrid* g, int x0, int y0, int x1, int y1, int8_t value) {
  for (int cy = y0; cy <= y1; ++cy) {
    for (int cx = x0; cx <= x1; ++cx) g->at(cx, cy) = value;
  }
}

// Brute-force ray cast: march from map-frame (x, y) along map-frame yaw in steps of `step`
// cells until the cell is not free or outside the grid, or max_range is reached. The true
// boundary lies within one step before the returned range.
double marchRay(const OccupancyGrid& g, double x, double y, double yaw, double max_range,
                double step = 1e-3) {
  double gx, gy;
  g.origin().inverse().transformPoint(x, y, &gx, &gy);
  gx /= g.resolution();
  gy /= g.resolution();
  const double a = yaw - g.origin().yaw, dx = std::cos(a), dy = std::sin(a);
  const double s_max = max_range / g.resolution();
  for (double s = 0.0;; s += step) {
    if (s >= s_max) return max_range;
    const double fx = std::floor(gx + s * dx), fy = std::floor(gy + s * dy);
    if (fx < 0 || fy < 0 || fx >= g.width() || fy >= g.height()) return s * g.resolution();
    if (!valueIsFree(g.at(static_cast<int>(fx), static_cast<int>(fy)))) {
      return s * g.resolution();
    }
  }
}

}  // namespace

TEST(LikelihoodMap, DistanceFieldIsTheExactEuclideanDistanceToTheObstacleSurface) {
  // 40 x 30 cells, ~10 % occupied and ~8 % unknown, the origin offset and rotated.
  const OccupancyGrid g = randomGrid(40, 30, 0.05, {1.3, -0.7, 0.6}, 0.10, 0.08, 1);
  const LikelihoodMap m(g);
  ASSERT_EQ(m.width(), 40);
  ASSERT_EQ(m.height(), 30);
  std::vector<std::pair<int, int>> occupied, free;
  for (int cy = 0; cy < g.height(); ++cy) {
    for (int cx = 0; cx < g.width(); ++cx) {
      if (valueIsOccupied(g.at(cx, cy))) occupied.emplace_back(cx, cy);
      if (valueIsFree(g.at(cx, cy))) free.emplace_back(cx, cy);
    }
  }
  ASSERT_GT(occupied.size(), 60u);
  const auto nearest = [](const std::vector<std::pair<int, int>>& cells, int cx, int cy) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& [ox, oy] : cells) best = std::min(best, std::hypot(ox - cx, oy - cy));
    return best;
  };
  for (int cy = 0; cy < g.height(); ++cy) {
    for (int cx = 0; cx < g.width(); ++cx) {
      // Brute force over cell centres, each the centre-to-centre distance less half a cell
      // (likelihood_map.hpp): in a free cell the distance to the nearest occupied cell's
      // surface, in an occupied one the depth below free space, in an unknown one the larger.
      const int8_t v = g.at(cx, cy);
      double best = valueIsFree(v)       ? nearest(occupied, cx, cy)
                    : valueIsOccupied(v) ? nearest(free, cx, cy)
                                         : std::max(nearest(occupied, cx, cy), nearest(free, cx, cy));
      best = std::max(0.0, best - 0.5) * g.resolution();
      // float storage: ~1e-7 relative.
      ASSERT_NEAR(m.obstacleDistance(cx, cy), best, 1e-6) << cx << "," << cy;
      // The same through the map frame, at the cell's centre.
      double x, y;
      g.cellCentre(cx, cy, &x, &y);
      ASSERT_NEAR(m.obstacleDistanceAt(x, y), best, 1e-6) << cx << "," << cy;
      ASSERT_EQ(m.isFree(cx, cy), valueIsFree(g.at(cx, cy)));
      ASSERT_EQ(m.isFreeAt(x, y), valueIsFree(g.at(cx, cy)));
    }
  }
  EXPECT_LT(m.obstacleDistance(-1, 0), 0.0f);
  EXPECT_LT(m.obstacleDistance(0, 30), 0.0f);
  double x, y;
  g.cellCentre(-1, 5, &x, &y);
  EXPECT_LT(m.obstacleDistanceAt(x, y), 0.0f);
  EXPECT_FALSE(m.contains(x, y));
  EXPECT_FALSE(m.isFreeAt(x, y));
}

TEST(LikelihoodMap, CellValueClasses) {
  // One row: 0 and 19 free; 20, 64 and -1 unknown; 65 and 100 occupied.
  OccupancyGrid g(7, 1, 0.1, Pose2{}, 0);
  const int8_t values[] = {0, 19, 20, 64, 65, 100, -1};
  for (int i = 0; i < 7; ++i) g.at(i, 0) = values[i];
  const LikelihoodMap m(g);
  EXPECT_EQ(m.freeCellCount(), 2u);
  const bool free[] = {true, true, false, false, false, false, false};
  // Free cells: centre distance to the nearest occupied cell (4) less half a cell. Occupied
  // cells: the depth below free space, the distance to cell 1 less half a cell. Unknown cells:
  // the larger of the two (cell 3: 1.5 cells below free space, though beside the obstacle;
  // cell 6: 4.5). Times 0.1 m.
  const double dist[] = {0.35, 0.25, 0.15, 0.15, 0.25, 0.35, 0.45};
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(m.isFree(i, 0), free[i]) << int(values[i]);
    EXPECT_NEAR(m.obstacleDistance(i, 0), dist[i], 1e-6) << int(values[i]);
  }
}

TEST(LikelihoodMap, DepthInsideAThickObstacle) {
  // A 5 x 5 occupied block in a 9 x 9 free grid: inside, the distance to the nearest free
  // cell's centre less half a cell (block centre: 3 cells -> 2.5); outside, the distance to
  // the block's nearest cell less half a cell.
  OccupancyGrid g(9, 9, 0.1, Pose2{}, OccupancyGrid::kFree);
  fillRect(&g, 2, 2, 6, 6, OccupancyGrid::kOccupied);
  const LikelihoodMap m(g);
  EXPECT_NEAR(m.obstacleDistance(4, 4), 0.25, 1e-6);
  EXPECT_NEAR(m.obstacleDistance(3, 4), 0.15, 1e-6);
  EXPECT_NEAR(m.obstacleDistance(2, 2), 0.05, 1e-6);
  EXPECT_NEAR(m.obstacleDistance(0, 4), 0.15, 1e-6);
  EXPECT_NEAR(m.obstacleDistance(0, 0), (std::sqrt(8.0) - 0.5) * 0.1, 1e-6);
}

TEST(LikelihoodMap, AThinWallWithUnknownBehindItHasNoPullThroughIt) {
  // Free columns 0-9, a wall one cell thick at column 10, unknown beyond it (as a mapper leaves
  // the outside of a building). A point behind the wall must score no nearer than the same
  // depth on the free side, or the field pulls poses towards the unknown by up to a cell.
  OccupancyGrid g(20, 5, 0.1, Pose2{}, OccupancyGrid::kFree);
  fillRect(&g, 10, 0, 10, 4, OccupancyGrid::kOccupied);
  fillRect(&g, 11, 0, 19, 4, OccupancyGrid::kUnknown);
  const LikelihoodMap m(g);
  EXPECT_NEAR(m.obstacleDistance(9, 2), 0.05, 1e-6);   // in front of the face
  EXPECT_NEAR(m.obstacleDistance(10, 2), 0.05, 1e-6);  // the wall: half a cell below free space
  EXPECT_NEAR(m.obstacleDistance(11, 2), 0.15, 1e-6);  // behind it: 1.5 cells from free space
  EXPECT_NEAR(m.obstacleDistance(14, 2), 0.45, 1e-6);
  for (int cx = 11; cx < 20; ++cx) {
    EXPECT_GT(m.obstacleDistance(cx, 2), m.obstacleDistance(20 - cx, 2) - 1e-6f) << cx;
  }
}

TEST(LikelihoodMap, UnknownCellsStopRaysButAreNotObstacles) {
  // 20 x 5 free cells, column 10 unknown, column 15 occupied.
  OccupancyGrid g(20, 5, 0.1, Pose2{}, OccupancyGrid::kFree);
  fillRect(&g, 10, 0, 10, 4, OccupancyGrid::kUnknown);
  fillRect(&g, 15, 0, 15, 4, OccupancyGrid::kOccupied);
  const LikelihoodMap m(g);
  EXPECT_FALSE(m.isFree(10, 2));
  // 5 and 13 cells to column 15, less half a cell to its surface.
  EXPECT_NEAR(m.obstacleDistance(10, 2), 0.45, 1e-6);
  EXPECT_NEAR(m.obstacleDistance(2, 2), 1.25, 1e-6);
  // From x = 0.25 m (cell 2's centre) along +x: the unknown column starts at 1.0 m.
  EXPECT_NEAR(m.castRay(0.25, 0.25, 0.0, 5.0), 0.75, 1e-6);
  // Beyond the unknown column, towards the wall at 1.5 m.
  EXPECT_NEAR(m.castRay(1.15, 0.25, 0.0, 5.0), 0.35, 1e-6);
}

TEST(LikelihoodMap, CastRayMatchesAFineMarchOnRandomRays) {
  // 60 x 45 cells of 0.1 m, rotated origin; open space with random blocks (occupied and
  // unknown) and sparse dots, so that rays both leap through the open and walk near edges.
  // A non-free border keeps this test to the traversal itself (the grid edge is tested below).
  const Pose2 origin{-2.0, 1.0, -0.5};
  OccupancyGrid g = randomGrid(60, 45, 0.1, origin, 0.01, 0.005, 2);
  Rng rng(3);
  for (int b = 0; b < 10; ++b) {
    const int x0 = std::uniform_int_distribution<int>(2, 55)(rng);
    const int y0 = std::uniform_int_distribution<int>(2, 40)(rng);
    const int x1 = std::min(57, x0 + std::uniform_int_distribution<int>(0, 6)(rng));
    const int y1 = std::min(42, y0 + std::uniform_int_distribution<int>(0, 6)(rng));
    fillRect(&g, x0, y0, x1, y1, b % 3 == 0 ? OccupancyGrid::kUnknown : OccupancyGrid::kOccupied);
  }
  fillRect(&g, 0, 0, 59, 0, OccupancyGrid::kOccupied);
  fillRect(&g, 0, 44, 59, 44, OccupancyGrid::kUnknown);
  fillRect(&g, 0, 0, 0, 44, OccupancyGrid::kOccupied);
  fillRect(&g, 59, 0, 59, 44, 80);
  const LikelihoodMap m(g);
  int tested = 0, capped = 0;
  for (int k = 0; k < 800; ++k) {
    const Pose2 p = m.sampleFreePose(rng);
    const double max_range = uniform(rng, 0.1, 8.0);
    const double r = m.castRay(p.x, p.y, p.yaw, max_range);
    const double expected = marchRay(g, p.x, p.y, p.yaw, max_range);
    // The march overshoots the boundary by less than one 0.001-cell step.
    ASSERT_NEAR(r, expected, 0.002 * g.resolution())
        << "ray " << k << " from " << p.x << "," << p.y << " yaw " << p.yaw;
    ++tested;
    if (r == max_range) ++capped;
  }
  EXPECT_EQ(tested, 800);
  EXPECT_GT(capped, 10);  // some rays end at max_range, most at a cell
  EXPECT_LT(capped, 700);
}

TEST(LikelihoodMap, CastRayFromANonFreeCellIsZero) {
  OccupancyGrid g(20, 20, 0.1, Pose2{0.5, 0.5, 0.3}, OccupancyGrid::kFree);
  g.at(5, 5) = OccupancyGrid::kOccupied;
  g.at(6, 5) = OccupancyGrid::kUnknown;
  g.at(7, 5) = 40;
  const LikelihoodMap m(g);
  for (int cx : {5, 6, 7}) {
    double x, y;
    g.cellCentre(cx, 5, &x, &y);
    for (double yaw : {0.0, 1.0, -2.5}) EXPECT_EQ(m.castRay(x, y, yaw, 5.0), 0.0) << cx;
  }
  // A start outside the grid is not a free cell either.
  EXPECT_EQ(m.castRay(-5.0, -5.0, 0.0, 5.0), 0.0);
}

TEST(LikelihoodMap, PointsFarOffTheGridOrNotANumberAreOffItWithoutOverflow) {
  // Found by fuzz_laser_scan: a laser mount 2.5e299 m out made castRay cast the point's cell
  // to int first (UB: out of int's range), and obstacleDistanceAt the same. Off the grid.
  OccupancyGrid g(10, 10, 0.1, Pose2{}, OccupancyGrid::kFree);
  const LikelihoodMap m(g);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const double far : {2.5e299, -2.5e299, 1e10, nan}) {
    EXPECT_EQ(m.castRay(far, 0.5, 0.0, 5.0), 0.0) << far;
    EXPECT_EQ(m.castRay(0.5, far, 1.0, 5.0), 0.0) << far;
    EXPECT_LT(m.obstacleDistanceAt(far, 0.5), 0.0f) << far;
    EXPECT_LT(m.obstacleDistanceAt(0.5, far), 0.0f) << far;
    EXPECT_FALSE(m.isFreeAt(far, far)) << far;
  }
  EXPECT_GT(m.castRay(0.05, 0.5, 0.0, 5.0), 0.9);  // and on the grid as before
}

TEST(LikelihoodMap, CastRayIsCappedAtMaxRange) {
  OccupancyGrid g(40, 40, 0.1, Pose2{}, OccupancyGrid::kFree);
  fillRect(&g, 30, 0, 30, 39, OccupancyGrid::kOccupied);
  const LikelihoodMap m(g);
  // The wall is 2.5 m away from (0.5, 2.0) along +x.
  EXPECT_NEAR(m.castRay(0.5, 2.0, 0.0, 10.0), 2.5, 1e-6);
  EXPECT_DOUBLE_EQ(m.castRay(0.5, 2.0, 0.0, 1.7), 1.7);
  EXPECT_DOUBLE_EQ(m.castRay(0.5, 2.0, 0.0, 0.05), 0.05);
}

// A ray that leaves the grid through free cells must stop at the grid's edge (castRay's
// contract: "to the first cell that is not free (or the grid's edge)").
TEST(LikelihoodMap, RayLeavingTheGridWalkingCellByCellStopsAtTheEdge) {
  // Every cell near an obstacle: the ray walks cell boundary to cell boundary.
  OccupancyGrid g(40, 3, 0.1, Pose2{}, OccupancyGrid::kFree);
  fillRect(&g, 0, 0, 39, 0, OccupancyGrid::kOccupied);
  const LikelihoodMap m(g);
  EXPECT_NEAR(m.castRay(0.55, 0.15, 0.0, 10.0), 3.45, 1e-6);
  EXPECT_NEAR(m.castRay(0.55, 0.15, M_PI, 10.0), 0.55, 1e-6);
  EXPECT_NEAR(m.castRay(0.55, 0.15, M_PI / 2, 10.0), 0.15, 1e-6);
}

// Regression: the sphere-tracing leap once used the distance to the nearest non-free cell
// only, so in open space near the grid's edge a ray leapt past the edge and reported the leap's
// length instead of the distance to the edge (the edge now counts as not free).
TEST(LikelihoodMap, RayLeavingTheGridThroughOpenSpaceStopsAtTheEdge) {
  // All free: from the centre of a 4 x 3 m grid, the edges are 2 m / 1.5 m away.
  OccupancyGrid g(40, 30, 0.1, Pose2{}, OccupancyGrid::kFree);
  const LikelihoodMap m(g);
  EXPECT_NEAR(m.castRay(2.0, 1.5, 0.0, 10.0), 2.0, 1e-6);
  EXPECT_NEAR(m.castRay(2.0, 1.5, M_PI / 2, 10.0), 1.5, 1e-6);
  EXPECT_NEAR(m.castRay(2.0, 1.5, M_PI, 10.0), 2.0, 1e-6);
}

TEST(LikelihoodMap, RayLeavingTheGridFarFromObstaclesStopsAtTheEdge) {
  // One obstacle in the corner; a ray from x = 3.55 m towards the +x edge (4.0 m) starts
  // ~3.8 m from any non-free cell.
  OccupancyGrid g(40, 30, 0.1, Pose2{}, OccupancyGrid::kFree);
  g.at(0, 0) = OccupancyGrid::kOccupied;
  const LikelihoodMap m(g);
  EXPECT_NEAR(m.castRay(3.55, 1.55, 0.0, 10.0), 0.45, 1e-6);
  EXPECT_NEAR(m.castRay(3.55, 1.55, 0.0, 10.0), marchRay(g, 3.55, 1.55, 0.0, 10.0), 2e-4);
}

TEST(LikelihoodMap, SampleFreePoseIsUniformOverTheFreeCells) {
  const OccupancyGrid g = randomGrid(12, 9, 0.25, {-1.0, 0.5, 0.4}, 0.2, 0.1, 4);
  const LikelihoodMap m(g);
  const std::size_t free = m.freeCellCount();
  ASSERT_EQ(free, g.data().size() - static_cast<std::size_t>(
                                        std::count_if(g.data().begin(), g.data().end(),
                                                      [](int8_t v) { return !valueIsFree(v); })));
  ASSERT_GT(free, 40u);
  const int n = 100000;
  std::vector<int> count(g.data().size(), 0);
  Rng rng(5);
  double frac_x = 0.0, frac_y = 0.0, sum_c = 0.0, sum_s = 0.0;
  const Pose2 inv = g.origin().inverse();
  for (int k = 0; k < n; ++k) {
    const Pose2 p = m.sampleFreePose(rng);
    int cx, cy;
    ASSERT_TRUE(g.worldToCell(p.x, p.y, &cx, &cy));
    ASSERT_TRUE(valueIsFree(g.at(cx, cy))) << cx << "," << cy;
    ASSERT_GT(p.yaw, -M_PI);
    ASSERT_LE(p.yaw, M_PI);
    ++count[g.index(cx, cy)];
    double gx, gy;
    inv.transformPoint(p.x, p.y, &gx, &gy);
    frac_x += gx / g.resolution() - cx;
    frac_y += gy / g.resolution() - cy;
    sum_c += std::cos(p.yaw);
    sum_s += std::sin(p.yaw);
  }
  // Pearson's chi-square over the free cells: mean F - 1, stddev sqrt(2 (F - 1)); allow 5 sd.
  const double expected = static_cast<double>(n) / static_cast<double>(free);
  double chi2 = 0.0;
  for (std::size_t i = 0; i < count.size(); ++i) {
    if (!valueIsFree(g.data()[i])) continue;
    chi2 += (count[i] - expected) * (count[i] - expected) / expected;
  }
  const double dof = static_cast<double>(free - 1);
  EXPECT_LT(chi2, dof + 5.0 * std::sqrt(2.0 * dof));
  // Uniform within the cell (mean 1/2, sd sqrt(1/12)) and in yaw (E cos = E sin = 0, sd
  // sqrt(1/2)): 5 standard errors.
  EXPECT_NEAR(frac_x / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(frac_y / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(sum_c / n, 0.0, 5.0 * std::sqrt(0.5 / n));
  EXPECT_NEAR(sum_s / n, 0.0, 5.0 * std::sqrt(0.5 / n));
}

TEST(LikelihoodMap, ConstructorRejectsAnEmptyGridAndABadResolution) {
  EXPECT_THROW(LikelihoodMap{OccupancyGrid{}}, std::invalid_argument);
  EXPECT_THROW(LikelihoodMap(OccupancyGrid(0, 5, 0.1, Pose2{})), std::invalid_argument);
  EXPECT_THROW(LikelihoodMap(OccupancyGrid(5, 0, 0.1, Pose2{})), std::invalid_argument);
  for (double res : {0.0, -0.05, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(LikelihoodMap(OccupancyGrid(5, 5, res, Pose2{}, 0)), std::invalid_argument) << res;
  }
  EXPECT_NO_THROW(LikelihoodMap(OccupancyGrid(1, 1, 0.05, Pose2{}, 0)));
  EXPECT_TRUE(LikelihoodMap().empty());
}

TEST(LikelihoodMap, CastRayAlongACellBoundaryWalksWholeCells) {
  // From a point on a grid line, yaw pi has sin(yaw) ~ 1e-16: a walk that recomputed the cell
  // from the position stepped ~1e-9 cells per iteration and took tens of seconds per ray
  // (found on the arena map). Obstacles here are 2 x 2 blocks on even cells and the rays run
  // along odd grid lines, between the two rows (or columns) of one block pair, so whichever
  // row rounding puts the ray in, it must stop at the same block: the brute-force march's.
  OccupancyGrid g(50, 40, 0.05, Pose2{-1.25, -1.0, 0.0}, OccupancyGrid::kFree);
  Rng rng(4);
  for (int bx = 0; bx < 50; bx += 2) {
    for (int by = 0; by < 40; by += 2) {
      const bool edge = bx == 0 || by == 0 || bx == 48 || by == 38;
      if (edge || uniform(rng, 0.0, 1.0) < 0.08) {
        fillRect(&g, bx, by, bx + 1, by + 1, OccupancyGrid::kOccupied);
      }
    }
  }
  const LikelihoodMap m(g);
  int tested = 0;
  for (int cx = 3; cx < 48; cx += 2) {
    for (int cy = 3; cy < 38; cy += 2) {
      const double x = -1.25 + cx * 0.05, y = -1.0 + cy * 0.05;  // a corner on odd lines
      if (!m.isFreeAt(x + 0.01, y + 0.01) || !m.isFreeAt(x - 0.01, y - 0.01) ||
          !m.isFreeAt(x + 0.01, y - 0.01) || !m.isFreeAt(x - 0.01, y + 0.01)) {
        continue;
      }
      for (double yaw : {0.0, M_PI / 2, M_PI, -M_PI / 2, -M_PI}) {
        const double r = m.castRay(x, y, yaw, 5.0);
        const double expected = marchRay(g, x + 1e-7, y + 1e-7, yaw, 5.0);
        EXPECT_NEAR(r, expected, 1e-4) << "from " << x << "," << y << " yaw " << yaw;
        ++tested;
      }
    }
  }
  EXPECT_GT(tested, 500);
}
