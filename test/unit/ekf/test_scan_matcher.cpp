// Scan-to-map registration: the signed field and its gradient, convergence from perturbed
// guesses on a synthetic room and the shipped maps, covariance consistency (NEES), robustness
// to unmapped obstacles, wrong-place guesses, a featureless corridor, frames, and bad input.
// Scans are simulated by ray casting the map (mcl::LikelihoodMap::castRay) from a true pose;
// every random draw is seeded.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/ekf/scan_matcher.hpp"
#include "whereami/map/map_loader.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/random.hpp"

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
using whereami::mcl::gaussian;
using whereami::mcl::LikelihoodMap;
using whereami::mcl::Rng;
using whereami::mcl::uniform;
using namespace whereami::ekf;

namespace {

constexpr double kRes = 0.05;
constexpr int kBeams = 360;  // over 180 degrees, as the world's laser
constexpr double kRangeMax = 30.0;
const Pose2 kLaserInBase{0.12, -0.03, 0.05};

std::string source(const std::string& rel) { return std::string(WHEREAMI_SOURCE_DIR) + "/" + rel; }

// Paint the map-frame rectangle [x0, x1) x [y0, y1) of a grid whose origin has no rotation.
void fillBox(OccupancyGrid* g, double x0, double y0, double x1, double y1, int8_t v) {
  const double ox = g->origin().x, oy = g->origin().y;
  for (int cy = static_cast<int>(std::lround((y0 - oy) / g->resolution()));
       cy < std::lround((y1 - oy) / g->resolution()); ++cy) {
    for (int cx = static_cast<int>(std::lround((x0 - ox) / g->resolution()));
         cx < std::lround((x1 - ox) / g->resolution()); ++cx) {
      if (g->contains(cx, cy)) g->at(cx, cy) = v;
    }
  }
}

// An 8 m x 6 m room (walls 0.15 m thick, unknown beyond) with a few asymmetric boxes, the
// room's south-west inner corner 1 m from the grid's corner; `origin` places the grid.
OccupancyGrid syntheticRoom(const Pose2& origin = {-1.0, -1.0, 0.0}) {
  OccupancyGrid g(200, 160, kRes, {-1.0, -1.0, 0.0}, OccupancyGrid::kUnknown);
  fillBox(&g, -0.15, -0.15, 8.15, 6.15, OccupancyGrid::kOccupied);
  fillBox(&g, 0.0, 0.0, 8.0, 6.0, OccupancyGrid::kFree);
  fillBox(&g, 2.0, 1.0, 2.6, 2.2, OccupancyGrid::kOccupied);
  fillBox(&g, 5.0, 3.5, 6.5, 4.0, OccupancyGrid::kOccupied);
  fillBox(&g, 6.8, 0.0, 8.0, 0.9, OccupancyGrid::kOccupied);
  fillBox(&g, 0.0, 4.8, 1.0, 6.0, OccupancyGrid::kOccupied);
  OccupancyGrid placed(g.width(), g.height(), kRes, origin);
  placed.data() = g.data();
  return placed;
}

// End points (base frame) of a 180-degree scan from `base_in_map`, cast in `world`, with
// Gaussian range noise.
std::vector<Eigen::Vector2d> simulateScan(const LikelihoodMap& world, const Pose2& base_in_map,
                                          double noise, Rng& rng) {
  const Pose2 laser = base_in_map.compose(kLaserInBase);
  const double angle_min = -M_PI / 2, increment = M_PI / (kBeams - 1);
  std::vector<float> ranges(kBeams);
  for (int i = 0; i < kBeams; ++i) {
    const double r =
        world.castRay(laser.x, laser.y, laser.yaw + angle_min + i * increment, kRangeMax);
    ranges[i] = static_cast<float>(r >= kRangeMax ? kRangeMax : r + gaussian(rng, noise));
  }
  return scanToPoints(ranges, angle_min, increment, 0.1, kRangeMax, kLaserInBase);
}

// A match of points from the laser at kLaserInBase.
ScanMatchResult matchLaser(const ScanMatchMap& map, const std::vector<Eigen::Vector2d>& points,
                           const Pose2& guess, const ScanMatchParams& params = {}) {
  return matchScan(map, points, guess, params, {kLaserInBase.x, kLaserInBase.y});
}

// A free pose at least `clearance` from every obstacle.
Pose2 freePose(const LikelihoodMap& map, double clearance, Rng& rng) {
  Pose2 p;
  do {
    p = map.sampleFreePose(rng);
  } while (map.obstacleDistanceAt(p.x, p.y) < clearance);
  return p;
}

// `truth` moved by up to `xy` in a random direction and up to `yaw` either way.
Pose2 perturb(const Pose2& truth, double xy, double yaw, Rng& rng) {
  const double r = uniform(rng, 0.0, xy), a = uniform(rng, -M_PI, M_PI);
  return {truth.x + r * std::cos(a), truth.y + r * std::sin(a),
          normalizeAngle(truth.yaw + uniform(rng, -yaw, yaw))};
}

Eigen::Vector3d error(const Pose2& estimate, const Pose2& truth) {
  return {estimate.x - truth.x, estimate.y - truth.y, normalizeAngle(estimate.yaw - truth.yaw)};
}

double nees(const ScanMatchResult& r, const Pose2& truth) {
  const Eigen::Vector3d e = error(r.base_in_map, truth);
  return e.dot(r.covariance.ldlt().solve(e));
}

bool isSpd(const Eigen::Matrix3d& m) {
  return m.allFinite() && (m - m.transpose()).norm() <= 1e-12 * m.norm() &&
         m.llt().info() == Eigen::Success;
}

struct Accuracy {
  int trials = 0, converged = 0, accurate = 0, unconstrained = 0;
  double worst_xy = 0.0, worst_yaw = 0.0;
};

// Trials from random true poses with guesses up to 0.3 m / 0.2 rad off, noiseless scans.
// A trial whose scan leaves a direction unconstrained (a 180-degree view of one long wall)
// is counted apart: the guess is kept along that direction by design.
Accuracy convergenceTrials(const OccupancyGrid& grid, int trials, std::uint64_t seed) {
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(seed);
  Accuracy acc;
  for (int t = 0; t < trials; ++t) {
    const Pose2 truth = freePose(world, 0.3, rng);
    const Pose2 guess = perturb(truth, 0.3, 0.2, rng);
    const ScanMatchResult r = matchLaser(map, simulateScan(world, truth, 0.0, rng), guess);
    ++acc.trials;
    if (r.unconstrained_directions > 0) {
      ++acc.unconstrained;
      continue;
    }
    if (!r.converged) continue;
    ++acc.converged;
    const Eigen::Vector3d e = error(r.base_in_map, truth);
    acc.worst_xy = std::max(acc.worst_xy, e.head<2>().norm());
    acc.worst_yaw = std::max(acc.worst_yaw, std::abs(e.z()));
    if (e.head<2>().norm() <= 0.02 && std::abs(e.z()) <= 0.01) ++acc.accurate;
  }
  return acc;
}

void expectAccurate(const Accuracy& acc) {
  const int constrained = acc.trials - acc.unconstrained;
  std::cout << acc.accurate << " of " << constrained << " accurate (worst " << acc.worst_xy
            << " m, " << acc.worst_yaw << " rad), " << acc.unconstrained
            << " left a direction open\n";
  EXPECT_LE(acc.unconstrained, acc.trials / 20) << "too many poses left a direction open";
  EXPECT_EQ(acc.converged, constrained);
  EXPECT_EQ(acc.accurate, constrained)
      << "worst " << acc.worst_xy << " m, " << acc.worst_yaw << " rad";
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Parameters and construction
// ------------------------------------------------------------------------------------------

TEST(ScanMatchParamsTest, DefaultsAreValid) {
  EXPECT_NO_THROW(validate(ScanMatchParams{}));
  EXPECT_NO_THROW(validate(ScanMatchMapParams{}));
}

TEST(ScanMatchParamsTest, InvalidValuesNameTheParameter) {
  auto message = [](const ScanMatchParams& p) {
    try {
      validate(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ScanMatchParams p;
  p.min_points = 2;
  EXPECT_NE(message(p).find("min_points"), std::string::npos);
  p = {};
  p.max_points = 10;
  EXPECT_NE(message(p).find("max_points"), std::string::npos);
  p = {};
  p.search_window_xy = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(p).find("search_window_xy"), std::string::npos);
  p = {};
  p.outlier_distance = 0.01;  // below huber_delta
  EXPECT_NE(message(p).find("outlier_distance"), std::string::npos);
  p = {};
  p.covariance_scale = 0.5;
  EXPECT_NE(message(p).find("covariance_scale"), std::string::npos);
  p = {};
  p.max_unconstrained_directions = 3;
  EXPECT_NE(message(p).find("max_unconstrained_directions"), std::string::npos);

  ScanMatchMapParams mp;
  mp.pyramid_levels = 0;
  EXPECT_THROW(validate(mp), std::invalid_argument);
  mp = {};
  mp.coarse_score_sigma = -1.0;
  EXPECT_THROW(validate(mp), std::invalid_argument);
}

TEST(ScanMatchMapTest, RejectsAnEmptyGrid) {
  EXPECT_THROW(ScanMatchMap{OccupancyGrid()}, std::invalid_argument);
  EXPECT_THROW(matchScan(ScanMatchMap(), {{1.0, 0.0}}, Pose2{}), std::invalid_argument);
}

// ------------------------------------------------------------------------------------------
// The field
// ------------------------------------------------------------------------------------------

TEST(ScanMatchMapTest, SignedDistanceIsExactNearAStraightWall) {
  const ScanMatchMap map(syntheticRoom());
  // The south wall's inner face is y = 0 (cells of the wall below it); between x = 3.2 and
  // 4.8 nothing else is within 1 m, so the field is the distance to that face, signed.
  for (double y : {-0.06, -0.04, -0.01, 0.0, 0.013, 0.05, 0.21, 0.5}) {
    double d;
    Eigen::Vector2d g;
    ASSERT_TRUE(map.signedDistance(4.03, y, &d, &g));
    EXPECT_NEAR(d, y, 1e-6) << "y = " << y;
    EXPECT_NEAR(g.x(), 0.0, 1e-6);
    EXPECT_NEAR(g.y(), 1.0, 1e-6);
  }
  double d;
  EXPECT_FALSE(map.signedDistance(-5.0, 0.0, &d));  // off the grid
}

TEST(ScanMatchMapTest, GradientMatchesNumericalDerivativeOnShippedMaps) {
  for (const char* name : {"maps/arena.yaml", "maps/office.yaml"}) {
    const OccupancyGrid grid = whereami::map::loadMap(source(name));
    const ScanMatchMap map(grid);
    Rng rng(11);
    const double h = 1e-6;
    int checked = 0;
    while (checked < 2000) {
      const double x = uniform(rng, grid.origin().x + 0.1,
                               grid.origin().x + grid.width() * grid.resolution() - 0.1);
      const double y = uniform(rng, grid.origin().y + 0.1,
                               grid.origin().y + grid.height() * grid.resolution() - 0.1);
      // Bilinear interpolation is smooth inside each square of four cell centres; skip points
      // within the step of a square's edge, where the derivative has a kink.
      const double u = (x - grid.origin().x) / kRes - 0.5, v = (y - grid.origin().y) / kRes - 0.5;
      const double fu = u - std::floor(u), fv = v - std::floor(v);
      if (std::min({fu, 1.0 - fu, fv, 1.0 - fv}) < 1e-3) continue;
      double d, dxp, dxm, dyp, dym;
      Eigen::Vector2d g;
      ASSERT_TRUE(map.signedDistance(x, y, &d, &g));
      ASSERT_TRUE(map.signedDistance(x + h, y, &dxp));
      ASSERT_TRUE(map.signedDistance(x - h, y, &dxm));
      ASSERT_TRUE(map.signedDistance(x, y + h, &dyp));
      ASSERT_TRUE(map.signedDistance(x, y - h, &dym));
      EXPECT_NEAR(g.x(), (dxp - dxm) / (2 * h), 1e-5) << name << " at " << x << ", " << y;
      EXPECT_NEAR(g.y(), (dyp - dym) / (2 * h), 1e-5) << name << " at " << x << ", " << y;
      ++checked;
    }
  }
}

TEST(ScanMatchMapTest, GradientMatchesNumericalDerivativeInARotatedGrid) {
  const ScanMatchMap map(syntheticRoom({3.0, -2.0, 0.7}));
  Rng rng(12);
  const double h = 1e-6;
  for (int k = 0; k < 500; ++k) {
    double px = uniform(rng, 0.5, 9.5), py = uniform(rng, 0.5, 7.5);
    px = (std::floor(px / kRes - 0.5) + 0.5 + uniform(rng, 0.01, 0.99)) * kRes;  // inside a square
    py = (std::floor(py / kRes - 0.5) + 0.5 + uniform(rng, 0.01, 0.99)) * kRes;
    double x, y;
    map.origin().transformPoint(px, py, &x, &y);
    double d, dxp, dxm, dyp, dym;
    Eigen::Vector2d g;
    ASSERT_TRUE(map.signedDistance(x, y, &d, &g));
    ASSERT_TRUE(map.signedDistance(x + h, y, &dxp));
    ASSERT_TRUE(map.signedDistance(x - h, y, &dxm));
    ASSERT_TRUE(map.signedDistance(x, y + h, &dyp));
    ASSERT_TRUE(map.signedDistance(x, y - h, &dym));
    EXPECT_NEAR(g.x(), (dxp - dxm) / (2 * h), 1e-5);
    EXPECT_NEAR(g.y(), (dyp - dym) / (2 * h), 1e-5);
  }
}

TEST(ScanMatchMapTest, PooledScoresBoundTheirBlocks) {
  const ScanMatchMap map(syntheticRoom());
  Rng rng(13);
  for (int level = 1; level < map.pyramidLevels(); ++level) {
    const auto& pooled = map.pooled(level);
    const int side = 1 << level;
    for (int k = 0; k < 300; ++k) {
      const int cx = static_cast<int>(uniform(rng, -side, map.width()));
      const int cy = static_cast<int>(uniform(rng, -side, map.height()));
      std::uint8_t brute = 0;
      for (int y = cy; y < cy + side; ++y) {
        for (int x = cx; x < cx + side; ++x) brute = std::max(brute, map.pooled(0).at(x, y));
      }
      ASSERT_EQ(pooled.at(cx, cy), brute) << "level " << level << " at " << cx << ", " << cy;
    }
  }
}

// ------------------------------------------------------------------------------------------
// Convergence and accuracy
// ------------------------------------------------------------------------------------------

TEST(ScanMatcherTest, ConvergesFromPerturbedGuessesInASyntheticRoom) {
  expectAccurate(convergenceTrials(syntheticRoom(), 100, 21));
}

TEST(ScanMatcherTest, ConvergesFromPerturbedGuessesInTheArena) {
  expectAccurate(convergenceTrials(whereami::map::loadMap(source("maps/arena.yaml")), 100, 22));
}

TEST(ScanMatcherTest, ConvergesFromPerturbedGuessesInTheOffice) {
  expectAccurate(convergenceTrials(whereami::map::loadMap(source("maps/office.yaml")), 100, 23));
}

TEST(ScanMatcherTest, ReportsItsFigures) {
  const OccupancyGrid grid = syntheticRoom();
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(24);
  const Pose2 truth{3.5, 2.8, 0.4};
  ScanMatchParams params;
  params.max_points = 100;
  const auto points = simulateScan(world, truth, 0.01, rng);
  const ScanMatchResult r = matchLaser(map, points, perturb(truth, 0.3, 0.2, rng), params);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(r.status, ScanMatchStatus::kConverged);
  EXPECT_TRUE(r.reason.empty());
  EXPECT_EQ(r.points_used, 100u);
  EXPECT_GT(r.iterations, 0);
  EXPECT_GT(r.inlier_fraction, 0.95);
  EXPECT_GT(r.coarse_score, 0.5);
  EXPECT_NEAR(r.residual_rms, 0.01, 0.005);  // the range noise, seen along the surface normal
  EXPECT_EQ(r.unconstrained_directions, 0);
  EXPECT_TRUE(isSpd(r.covariance));
}

TEST(ScanMatcherTest, ExactGuessWithoutCoarseSearchStaysPut) {
  const OccupancyGrid grid = syntheticRoom();
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(25);
  const Pose2 truth{4.2, 2.5, -2.0};
  ScanMatchParams params;
  params.coarse_search = false;
  const ScanMatchResult r = matchLaser(map, simulateScan(world, truth, 0.0, rng), truth, params);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_LT(error(r.base_in_map, truth).head<2>().norm(), 0.005);
  EXPECT_LT(std::abs(error(r.base_in_map, truth).z()), 0.002);
  EXPECT_EQ(r.coarse_score, 0.0);
}

// The grid's origin may be anywhere and turned: the same room, rotated and shifted, gives the
// same pose in its own map frame, and the covariance turns with it.
TEST(ScanMatcherTest, HandlesARotatedMapOrigin) {
  const Pose2 origin{3.0, -2.0, 0.7};
  const OccupancyGrid plain = syntheticRoom({0.0, 0.0, 0.0});
  const OccupancyGrid turned = syntheticRoom(origin);  // the same cells, placed by `origin`
  const LikelihoodMap world_plain(plain), world_turned(turned);
  const ScanMatchMap map_plain(plain), map_turned(turned);
  Rng rng(26);
  for (int t = 0; t < 20; ++t) {
    const Pose2 truth_plain = freePose(world_plain, 0.4, rng);
    const Pose2 truth_turned = origin.compose(truth_plain);
    const Pose2 offset{uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2), uniform(rng, -0.15, 0.15)};
    Rng scan_rng(100 + t), scan_rng_2(100 + t);
    const ScanMatchResult a =
        matchLaser(map_plain, simulateScan(world_plain, truth_plain, 0.0, scan_rng),
                   truth_plain.compose(offset));
    const ScanMatchResult b =
        matchLaser(map_turned, simulateScan(world_turned, truth_turned, 0.0, scan_rng_2),
                   truth_turned.compose(offset));
    ASSERT_TRUE(a.converged) << a.reason;
    ASSERT_TRUE(b.converged) << b.reason;
    EXPECT_LT(error(b.base_in_map, truth_turned).head<2>().norm(), 0.02);
    EXPECT_LT(std::abs(error(b.base_in_map, truth_turned).z()), 0.01);
    // The covariance of b is a's turned by the origin's yaw.
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    rot.topLeftCorner<2, 2>() << std::cos(origin.yaw), -std::sin(origin.yaw), std::sin(origin.yaw),
        std::cos(origin.yaw);
    const Eigen::Matrix3d expected = rot * a.covariance * rot.transpose();
    EXPECT_LT((b.covariance - expected).norm(), 0.3 * expected.norm());
  }
}

// ------------------------------------------------------------------------------------------
// Covariance
// ------------------------------------------------------------------------------------------

// With 1 cm range noise the errors' normalised squares average near their expected value
// (3 / covariance_scale for an exact covariance; default scale 2 gives 1.5). The bounds
// [0.5, 6] fail a covariance ten times too small (mean ~15) or too large (~0.15).
void expectConsistent(const OccupancyGrid& grid, int trials, std::uint64_t seed) {
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(seed);
  double sum = 0.0;
  int n = 0;
  for (int t = 0; t < trials; ++t) {
    const Pose2 truth = freePose(world, 0.3, rng);
    const ScanMatchResult r =
        matchLaser(map, simulateScan(world, truth, 0.01, rng), perturb(truth, 0.3, 0.2, rng));
    if (!r.converged || r.unconstrained_directions > 0) continue;
    ASSERT_TRUE(isSpd(r.covariance));
    sum += nees(r, truth);
    ++n;
  }
  ASSERT_GE(n, trials * 9 / 10);
  const double mean = sum / n;
  EXPECT_GT(mean, 0.5);
  EXPECT_LT(mean, 6.0);
  std::cout << "mean NEES " << mean << " over " << n << " trials\n";
}

TEST(ScanMatcherCovarianceTest, NeesIsConsistentInASyntheticRoom) {
  expectConsistent(syntheticRoom(), 200, 31);
}

TEST(ScanMatcherCovarianceTest, NeesIsConsistentInTheArena) {
  expectConsistent(whereami::map::loadMap(source("maps/arena.yaml")), 200, 32);
}

TEST(ScanMatcherCovarianceTest, NeesIsConsistentInTheOffice) {
  expectConsistent(whereami::map::loadMap(source("maps/office.yaml")), 200, 33);
}

// ------------------------------------------------------------------------------------------
// Robustness
// ------------------------------------------------------------------------------------------

// A box missing from the map, in front of the robot, hides about a fifth of the beams.
TEST(ScanMatcherTest, UnmappedObstacleDoesNotPullTheResult) {
  const OccupancyGrid grid = syntheticRoom();
  const ScanMatchMap map(grid);
  const LikelihoodMap clean(grid);
  Rng rng(41);
  int checked = 0;
  for (int t = 0; t < 20; ++t) {
    const Pose2 truth{uniform(rng, 3.0, 4.0), uniform(rng, 2.0, 2.8), uniform(rng, -0.3, 0.3)};
    OccupancyGrid cluttered = grid;
    // 0.6 m wide, 1.35 m ahead: about 36 degrees of the 180.
    const double ax = truth.x + 1.35 * std::cos(truth.yaw),
                 ay = truth.y + 1.35 * std::sin(truth.yaw);
    fillBox(&cluttered, ax - 0.3, ay - 0.3, ax + 0.3, ay + 0.3, OccupancyGrid::kOccupied);
    const LikelihoodMap world(cluttered);
    const Pose2 guess = perturb(truth, 0.3, 0.2, rng);
    Rng a(500 + t), b(500 + t);
    const auto clean_points = simulateScan(clean, truth, 0.01, a);
    const auto points = simulateScan(world, truth, 0.01, b);
    ASSERT_EQ(points.size(), clean_points.size());
    std::size_t blocked = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      blocked += (points[i] - clean_points[i]).norm() > 0.2;
    }
    const double fraction = static_cast<double>(blocked) / points.size();
    ASSERT_GT(fraction, 0.15);
    ASSERT_LT(fraction, 0.3);
    const ScanMatchResult without = matchLaser(map, clean_points, guess);
    const ScanMatchResult with = matchLaser(map, points, guess);
    ASSERT_TRUE(without.converged) << without.reason;
    ASSERT_TRUE(with.converged) << with.reason;
    std::cout << "blocked " << fraction << ", moved "
              << error(with.base_in_map, without.base_in_map).head<2>().norm() << " m\n";
    EXPECT_LT(error(with.base_in_map, without.base_in_map).head<2>().norm(), 0.03);
    EXPECT_LT(error(with.base_in_map, truth).head<2>().norm(), 0.03);
    EXPECT_LT(std::abs(error(with.base_in_map, truth).z()), 0.01);
    EXPECT_NEAR(with.inlier_fraction, 1.0 - fraction, 0.05);
    ++checked;
  }
  EXPECT_EQ(checked, 20);
}

// The share of the 360 beams whose noiseless ranges cast from poses `a` and `b` agree within
// 5 cm: how alike the two places look to the laser, judged without the matcher.
double viewAgreement(const LikelihoodMap& world, const Pose2& a, const Pose2& b) {
  const Pose2 la = a.compose(kLaserInBase), lb = b.compose(kLaserInBase);
  int agree = 0;
  for (int i = 0; i < kBeams; ++i) {
    const double bearing = -M_PI / 2 + i * M_PI / (kBeams - 1);
    agree += std::abs(world.castRay(la.x, la.y, la.yaw + bearing, kRangeMax) -
                      world.castRay(lb.x, lb.y, lb.yaw + bearing, kRangeMax)) < 0.05;
  }
  return static_cast<double>(agree) / kBeams;
}

// The robot is 2 m from where the filter thinks (kidnapped): the window around the guess holds
// no pose that explains the scan. The EKF's Mahalanobis gate cannot catch this, since the
// registered pose lies near the predicted one and the innovation is small; the matcher must
// fail, so that the node counts failed registrations and declares itself lost. The shipped
// maps do repeat locally (the lecture room's rows of seats are 1.7 m apart), so a pose in the
// window can look like the true one: an accepted result must then either be one (ray casts
// from it agree with the truth's for at least min_inlier_fraction of the beams, a genuine
// alias that only motion can resolve) or carry a covariance that covers its error. The
// matcher's inliers are judged by distance to the surface and ray casts by range, which
// differ at grazing incidence: hence the test's 0.6 for the default's 0.7.
TEST(ScanMatcherTest, GuessInTheWrongPlaceFails) {
  for (const char* name : {"maps/arena.yaml", "maps/office.yaml"}) {
    const OccupancyGrid grid = whereami::map::loadMap(source(name));
    const LikelihoodMap world(grid);
    const ScanMatchMap map(grid);
    const ScanMatchParams params;
    Rng rng(51);
    int failed = 0, aliases = 0, trials = 0;
    while (trials < 200) {
      const Pose2 truth = freePose(world, 0.3, rng);
      const double a = uniform(rng, -M_PI, M_PI);
      const Pose2 guess{truth.x + 2.0 * std::cos(a), truth.y + 2.0 * std::sin(a),
                        normalizeAngle(truth.yaw + uniform(rng, -0.2, 0.2))};
      if (!world.isFreeAt(guess.x, guess.y)) continue;
      ++trials;
      const ScanMatchResult r = matchLaser(map, simulateScan(world, truth, 0.01, rng), guess);
      if (!r.converged) {
        ++failed;
        EXPECT_NE(r.status, ScanMatchStatus::kConverged);
        EXPECT_FALSE(r.reason.empty());
        continue;
      }
      if (nees(r, truth) < 16.27) continue;  // chi-square 3 dof, 0.999: honest
      const double agreement = viewAgreement(world, truth, r.base_in_map);
      EXPECT_GE(agreement, params.min_inlier_fraction - 0.1)
          << name << ": accepted " << error(r.base_in_map, truth).head<2>().norm()
          << " m off with a tight covariance where the view differs";
      ++aliases;
    }
    EXPECT_GE(failed, 180) << name;
    std::cout << name << ": " << failed << " of " << trials << " wrong-place guesses failed, "
              << aliases << " matched a look-alike place\n";
  }
}

// An 80 m corridor, 2 m wide: a 30 m scan from its middle never sees its ends. Across it and in yaw
// the match is as good as anywhere; along it the scan says nothing, so the result keeps the guess's
// position along it with a large variance instead of inventing one.
TEST(ScanMatcherTest, FeaturelessCorridorIsUncertainAlongItsAxis) {
  const Pose2 origin{-40.5, -1.5, 0.0};
  OccupancyGrid grid(1620, 60, kRes, origin, OccupancyGrid::kUnknown);
  fillBox(&grid, -40.5, -1.15, 40.5, 1.15, OccupancyGrid::kOccupied);
  fillBox(&grid, -40.5, -1.0, 40.5, 1.0, OccupancyGrid::kFree);
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(61);
  for (int t = 0; t < 20; ++t) {
    const Pose2 truth{uniform(rng, -1.0, 1.0), uniform(rng, -0.5, 0.5), uniform(rng, -M_PI, M_PI)};
    const Pose2 guess = perturb(truth, 0.3, 0.2, rng);
    const ScanMatchResult r = matchLaser(map, simulateScan(world, truth, 0.01, rng), guess);
    ASSERT_TRUE(r.converged) << r.reason;
    EXPECT_EQ(r.unconstrained_directions, 1);
    EXPECT_NEAR(r.base_in_map.y, truth.y, 0.02);
    EXPECT_NEAR(normalizeAngle(r.base_in_map.yaw - truth.yaw), 0.0, 0.01);
    EXPECT_NEAR(r.base_in_map.x, guess.x, 1e-3);  // along the corridor: the guess, untouched
    EXPECT_GT(std::sqrt(r.covariance(0, 0)), 1.0);
    EXPECT_LT(std::sqrt(r.covariance(1, 1)), 0.02);
    EXPECT_LT(std::sqrt(r.covariance(2, 2)), 0.01);
    EXPECT_TRUE(isSpd(r.covariance));
    // The truth lies well inside the reported uncertainty.
    EXPECT_LT(nees(r, truth), 16.27);
  }
  // Told not to accept an open direction, it fails as degenerate.
  ScanMatchParams strict;
  strict.max_unconstrained_directions = 0;
  const ScanMatchResult r =
      matchLaser(map, simulateScan(world, {0.2, 0.1, 0.3}, 0.01, rng), {0.3, 0.0, 0.35}, strict);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.status, ScanMatchStatus::kDegenerate);
}

// ------------------------------------------------------------------------------------------
// Bad input and failure paths
// ------------------------------------------------------------------------------------------

TEST(ScanMatcherTest, EmptyAndAllNanScansFailCleanly) {
  const ScanMatchMap map(syntheticRoom());
  const Pose2 guess{3.0, 3.0, 0.0};
  for (const auto& points :
       {std::vector<Eigen::Vector2d>{},
        std::vector<Eigen::Vector2d>(360, Eigen::Vector2d(std::nan(""), std::nan(""))),
        std::vector<Eigen::Vector2d>(360, Eigen::Vector2d(INFINITY, 1.0))}) {
    const ScanMatchResult r = matchLaser(map, points, guess);
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.status, ScanMatchStatus::kTooFewPoints);
    EXPECT_EQ(r.points_used, 0u);
    EXPECT_FALSE(r.reason.empty());
    EXPECT_TRUE(isSpd(r.covariance));
    EXPECT_DOUBLE_EQ(r.base_in_map.x, guess.x);
  }
  const std::vector<float> nan_ranges(360, std::numeric_limits<float>::quiet_NaN());
  std::size_t skipped = 0;
  EXPECT_TRUE(
      scanToPoints(nan_ranges, -M_PI / 2, M_PI / 359, 0.1, 30.0, Pose2{}, &skipped).empty());
  EXPECT_EQ(skipped, 360u);
}

TEST(ScanMatcherTest, ScanToPointsSkipsInvalidRangesAndAppliesTheMount) {
  const std::vector<float> ranges{1.0f,
                                  std::numeric_limits<float>::quiet_NaN(),
                                  std::numeric_limits<float>::infinity(),
                                  -std::numeric_limits<float>::infinity(),
                                  0.05f,  // below range_min
                                  30.0f,  // a max reading
                                  2.0f};
  std::size_t skipped = 0;
  const Pose2 laser_in_base{0.2, 0.1, M_PI / 2};
  const auto points = scanToPoints(ranges, 0.0, M_PI / 2, 0.1, 30.0, laser_in_base, &skipped);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(skipped, 5u);
  // Beam 0 at bearing 0 in the laser, which faces +y in the base.
  EXPECT_NEAR(points[0].x(), 0.2, 1e-12);
  EXPECT_NEAR(points[0].y(), 1.1, 1e-12);
  // Beam 6 at bearing 3 pi in the laser, i.e. -y in the base.
  EXPECT_NEAR(points[1].x(), 0.2, 1e-9);
  EXPECT_NEAR(points[1].y(), -1.9, 1e-9);
}

TEST(ScanMatcherTest, SubsamplesToMaxPointsAndSkipsNonFinitePoints) {
  const OccupancyGrid grid = syntheticRoom();
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(71);
  const Pose2 truth{3.5, 2.5, 0.2};
  auto points = simulateScan(world, truth, 0.0, rng);
  ASSERT_EQ(points.size(), 360u);
  for (std::size_t i = 0; i < points.size(); i += 3) points[i].x() = std::nan("");
  ScanMatchParams params;
  params.max_points = 90;
  const ScanMatchResult r = matchLaser(map, points, truth, params);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(r.points_used, 90u);
  params.max_points = 1000;
  EXPECT_EQ(matchLaser(map, points, truth, params).points_used, 240u);
}

TEST(ScanMatcherTest, TooFewPointsFail) {
  const ScanMatchMap map(syntheticRoom());
  std::vector<Eigen::Vector2d> points(19, Eigen::Vector2d(1.0, 0.0));
  const ScanMatchResult r = matchLaser(map, points, Pose2{3.0, 3.0, 0.0});
  EXPECT_EQ(r.status, ScanMatchStatus::kTooFewPoints);
  EXPECT_EQ(r.points_used, 19u);
}

// Every point at one spot on a wall: rotation about it and sliding along the wall are both
// free, which no measurement can honestly report.
TEST(ScanMatcherTest, PointsAtOneSpotAreDegenerate) {
  const ScanMatchMap map(syntheticRoom());
  const Pose2 truth{4.0, 1.0, -M_PI / 2};  // 1 m north of the south wall, facing it
  std::vector<Eigen::Vector2d> points(50, Eigen::Vector2d(1.0, 0.0));
  ScanMatchParams params;
  params.coarse_search = false;
  const ScanMatchResult r = matchLaser(map, points, truth, params);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.status, ScanMatchStatus::kDegenerate);
  EXPECT_GE(r.unconstrained_directions, 2);
  EXPECT_TRUE(isSpd(r.covariance));
}

TEST(ScanMatcherTest, ScanOffTheMapFindsNoCoarseFit) {
  const OccupancyGrid grid = syntheticRoom();
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(72);
  const auto points = simulateScan(world, {3.5, 2.5, 0.2}, 0.0, rng);
  const ScanMatchResult r = matchLaser(map, points, {30.0, 30.0, 0.0});
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.status, ScanMatchStatus::kNoCoarseFit);
}

// A fuzz finding (fuzz_laser_scan): points or a guess so far off the map that their cells are
// beyond int's range made the coarse search's float-to-int conversion undefined (UBSan:
// "-1.0148e+271 is outside the range of representable values of type 'int'"). They are now
// cells far off the grid: no fit, a clean failure.
TEST(ScanMatcherTest, PointsAndGuessesBeyondAnyGridFailCleanly) {
  const OccupancyGrid grid = syntheticRoom();
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(73);
  const auto near = simulateScan(world, {3.5, 2.5, 0.2}, 0.0, rng);
  std::vector<Eigen::Vector2d> wild = near;
  for (auto& p : wild) p *= 1e270;
  for (const auto& [points, guess] :
       {std::pair{wild, Pose2{3.5, 2.5, 0.2}}, std::pair{near, Pose2{-1e271, 1e300, 0.0}},
        std::pair{near, Pose2{3e9, -3e9, 1.0}}}) {
    const ScanMatchResult r = matchLaser(map, points, guess);
    EXPECT_FALSE(r.converged);
    EXPECT_TRUE(r.covariance.allFinite());
    EXPECT_FALSE(r.reason.empty());
  }
}

TEST(ScanMatcherTest, IterationLimitAndOffsetLimitFail) {
  const OccupancyGrid grid = syntheticRoom();
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(73);
  const Pose2 truth{3.5, 2.5, 0.2};
  const auto points = simulateScan(world, truth, 0.01, rng);
  const Pose2 guess{3.6, 2.42, 0.25};

  ScanMatchParams params;
  params.coarse_search = false;
  params.max_iterations = 1;
  ScanMatchResult r = matchLaser(map, points, guess, params);
  EXPECT_EQ(r.status, ScanMatchStatus::kIterationLimit);
  EXPECT_EQ(r.iterations, 1);

  params = {};
  params.max_offset_xy = 0.05;  // the truth is 0.13 m away
  r = matchLaser(map, points, guess, params);
  EXPECT_EQ(r.status, ScanMatchStatus::kFarFromGuess);
  EXPECT_FALSE(r.converged);
  EXPECT_LT(error(r.base_in_map, truth).head<2>().norm(), 0.02);  // the pose reached is kept
}

TEST(ScanMatcherTest, IsDeterministic) {
  const OccupancyGrid grid = whereami::map::loadMap(source("maps/arena.yaml"));
  const LikelihoodMap world(grid);
  const ScanMatchMap map(grid);
  Rng rng(74);
  const Pose2 truth = freePose(world, 0.3, rng);
  const auto points = simulateScan(world, truth, 0.01, rng);
  const Pose2 guess = perturb(truth, 0.3, 0.2, rng);
  const ScanMatchResult a = matchLaser(map, points, guess), b = matchLaser(map, points, guess);
  EXPECT_EQ(a.base_in_map.x, b.base_in_map.x);
  EXPECT_EQ(a.base_in_map.yaw, b.base_in_map.yaw);
  EXPECT_EQ(a.covariance, b.covariance);
  EXPECT_EQ(a.iterations, b.iterations);
}
