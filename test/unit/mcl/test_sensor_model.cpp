// Laser sensor models on a one-wall map against hand-computed values, beam skipping, scan
// building and parameter validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <stdexcept>
#include <vector>

#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/sensor_model.hpp"

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
using namespace whereami::mcl;

namespace {

constexpr double kRes = 0.05;

// 6 x 3 m of free cells (120 x 60) with one wall: the cell column cx = 80, x in [4.0, 4.05).
OccupancyGrid oneWallGrid(const Pose2& origin = Pose2{}) {
  OccupancyGrid g(120, 60, kRes, origin, OccupancyGrid::kFree);
  for (int cy = 0; cy < 60; ++cy) g.at(80, cy) = OccupancyGrid::kOccupied;
  return g;
}

// The distance field of a cell in column cx of that map, by hand: the distance from the cell's
// centre to the wall's surface, |cx - 80| cells less half a cell; in the (one cell thick) wall
// itself its depth below the surface, half a cell.
double wallDistance(int cx, int wall = 80) {
  return cx == wall ? 0.5 * kRes : (std::abs(cx - wall) - 0.5) * kRes;
}

PlanarScan makeScan(const std::vector<double>& range, const std::vector<double>& bearing,
                    double range_max = 10.0, double ox = 0.0, double oy = 0.0) {
  PlanarScan s;
  s.range = range;
  s.bearing = bearing;
  s.range_max = range_max;
  s.origin_x = ox;
  s.origin_y = oy;
  return s;
}

ParticleSet particlesAt(const std::vector<Pose2>& poses) {
  ParticleSet set;
  set.resize(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) set.set(i, poses[i], 1.0 / poses.size());
  return set;
}

LaserModelParams fieldParams(LaserModelType type) {
  LaserModelParams p;
  p.type = type;
  p.z_hit = 0.9;
  p.z_rand = 0.1;
  p.sigma_hit = 0.2;
  p.likelihood_max_dist = 2.0;
  p.independent_beams = 0.0;  // amcl's plain product; the scaling has a test of its own
  return p;
}

// pz = z_hit exp(-d^2 / (2 sigma^2)) + z_rand / range_max, d capped at likelihood_max_dist.
double fieldPz(const LaserModelParams& p, double d, double range_max) {
  d = std::min(d, p.likelihood_max_dist);
  return p.z_hit * std::exp(-d * d / (2 * p.sigma_hit * p.sigma_hit)) + p.z_rand / range_max;
}

std::vector<double> evaluate(const SensorModel& model, const PlanarScan& scan,
                             const ParticleSet& set, bool converged, bool* log_domain) {
  std::vector<double> out;
  model.evaluate(scan, set, converged, &out, log_domain);
  return out;
}

// Particle P1 at a cell centre, facing +x (towards the wall 2.975 m ahead).
const Pose2 kP1{1.025, 1.525, 0.0};

// Beams from P1 whose end points are cell centres, and their distances by hand:
//   bearing 0, 3.0 m    -> (4.025, 1.525), in the wall cell 80:   d = 0.025 m
//   bearing 0, 2.5 m    -> (3.525, 1.525), cell 70:               d = 9.5 cells = 0.475 m
//   bearing pi/2, 0.5 m -> (1.025, 2.025), cell 20:               d = 2.975 m -> cap 2.0
//   bearing pi, 2.0 m   -> (-0.975, 1.525), off the map:          the cap, 2.0
//   a max reading (10 m), skipped by the likelihood-field models.
const std::vector<double> kRanges{3.0, 2.5, 0.5, 2.0, 10.0};
const std::vector<double> kBearings{0.0, 0.0, M_PI / 2, M_PI, 0.3};
const std::vector<double> kDistances{wallDistance(80), wallDistance(70), wallDistance(20), 2.0};

}  // namespace

TEST(LikelihoodField, WeightIsOnePlusTheSumOfCubedBeamProbabilities) {
  const LikelihoodMap map(oneWallGrid());
  const auto params = fieldParams(LaserModelType::kLikelihoodField);
  const SensorModel model(params, &map);
  const PlanarScan scan = makeScan(kRanges, kBearings);
  bool log_domain = true;
  const auto w = evaluate(model, scan, particlesAt({kP1}), false, &log_domain);
  EXPECT_FALSE(log_domain);
  double expected = 1.0;
  for (double d : kDistances) expected += std::pow(fieldPz(params, d, 10.0), 3);
  ASSERT_EQ(w.size(), 1u);
  // Per-cell tables are float: ~1e-7 relative on each term.
  EXPECT_NEAR(w[0], expected, 1e-6);
  // Each beam on its own, to see each hand value separately (the small ones included).
  for (std::size_t j = 0; j < kDistances.size(); ++j) {
    const auto wj = evaluate(model, makeScan({kRanges[j]}, {kBearings[j]}), particlesAt({kP1}),
                             false, &log_domain);
    const double pz = fieldPz(params, kDistances[j], 10.0);
    EXPECT_NEAR(wj[0] - 1.0, pz * pz * pz, 1e-6 * pz * pz * pz) << "beam " << j;
  }
  // A max reading alone carries nothing.
  EXPECT_EQ(evaluate(model, makeScan({10.0}, {0.0}), particlesAt({kP1}), false, &log_domain)[0],
            1.0);
}

TEST(LikelihoodField, AMapOfMoreDistinctDistancesThanTwoBytesIndexScoresEachCellByItsOwn) {
  // One occupied cell in the corner of 800 x 800 cells and a cap of 60 m: the distances
  // sqrt(i^2 + j^2) cells (less half a cell) take far more than 65,536 values, so the model
  // indexes its table with four bytes a cell. Each end point still scores its own distance.
  OccupancyGrid g(800, 800, kRes, Pose2{}, OccupancyGrid::kFree);
  g.at(0, 0) = OccupancyGrid::kOccupied;
  const LikelihoodMap map(g);
  auto params = fieldParams(LaserModelType::kLikelihoodField);
  params.likelihood_max_dist = 60.0;
  params.sigma_hit = 20.0;
  const SensorModel model(params, &map);
  bool log_domain;
  const int cells[][2] = {{0, 0}, {1, 0}, {3, 4}, {517, 311}, {798, 799}, {799, 799}};
  for (const auto& c : cells) {
    // A particle at the cell's centre and one 0.5 m beam back to it from 0.5 m behind.
    const Pose2 p{(c[0] + 0.5) * kRes - 0.5, (c[1] + 0.5) * kRes, 0.0};
    const auto w = evaluate(model, makeScan({0.5}, {0.0}), particlesAt({p}), false, &log_domain);
    const double pz = fieldPz(params, map.obstacleDistance(c[0], c[1]), 10.0);
    EXPECT_NEAR(w[0] - 1.0, pz * pz * pz, 1e-6 * pz * pz * pz) << c[0] << ", " << c[1];
  }
  // Two neighbouring cells of different distances score differently (no shared entry).
  const auto near = evaluate(model, makeScan({0.5}, {0.0}),
                             particlesAt({{(517.5) * kRes - 0.5, 311.5 * kRes, 0.0},
                                          {(518.5) * kRes - 0.5, 311.5 * kRes, 0.0}}),
                             false, &log_domain);
  EXPECT_NE(near[0], near[1]);
}

TEST(LikelihoodField, LaserOffsetAndParticleYawPlaceTheEndPoints) {
  const LikelihoodMap map(oneWallGrid());
  const auto params = fieldParams(LaserModelType::kLikelihoodField);
  const SensorModel model(params, &map);
  // Laser 0.1 m ahead of the base; the particle at (3.025, 1.525) faces -x, so the laser is
  // at (2.925, 1.525). Bearing pi (map +x), 0.8 m -> (3.725, 1.525), cell 74: d = 0.275 m.
  // Bearing pi/2 (map -y), 0.5 m -> (2.925, 1.025), cell 58: d = 21.5 cells = 1.075 m.
  const PlanarScan scan = makeScan({0.8, 0.5}, {M_PI, M_PI / 2}, 10.0, 0.1, 0.0);
  bool log_domain;
  const auto w = evaluate(model, scan, particlesAt({{3.025, 1.525, M_PI}}), false, &log_domain);
  const double expected =
      1.0 + std::pow(fieldPz(params, 0.275, 10.0), 3) + std::pow(fieldPz(params, 1.075, 10.0), 3);
  EXPECT_NEAR(w[0], expected, 1e-6);
}

TEST(LikelihoodFieldProb, LogLikelihoodIsTheSumOfLogBeamProbabilities) {
  const LikelihoodMap map(oneWallGrid());
  const auto params = fieldParams(LaserModelType::kLikelihoodFieldProb);
  const SensorModel model(params, &map);
  bool log_domain = false;
  const auto w =
      evaluate(model, makeScan(kRanges, kBearings), particlesAt({kP1}), false, &log_domain);
  EXPECT_TRUE(log_domain);
  double expected = 0.0;
  for (double d : kDistances) expected += std::log(fieldPz(params, d, 10.0));
  EXPECT_NEAR(w[0], expected, 1e-5);  // float log tables: ~1e-7 relative per term
  // A scan of max readings only: log-likelihood 0 (probability 1).
  EXPECT_EQ(evaluate(model, makeScan({10.0}, {0.0}), particlesAt({kP1}), false, &log_domain)[0],
            0.0);
}

TEST(LikelihoodFieldProb, IndependentBeamsScalesTheLogLikelihood) {
  // With independent_beams = k the summed log-likelihood of the B beams used is scaled by k / B.
  const LikelihoodMap map(oneWallGrid());
  auto params = fieldParams(LaserModelType::kLikelihoodFieldProb);
  params.independent_beams = 1.0;
  const SensorModel model(params, &map);
  bool log_domain = false;
  const auto w =
      evaluate(model, makeScan(kRanges, kBearings), particlesAt({kP1}), false, &log_domain);
  double sum = 0.0;
  for (double d : kDistances) sum += std::log(fieldPz(params, d, 10.0));
  EXPECT_NEAR(w[0], sum / static_cast<double>(kDistances.size()), 1e-5);
}

TEST(BeamModel, HandComputedShortHitAndMaxReadings) {
  const LikelihoodMap map(oneWallGrid());
  LaserModelParams p;
  p.type = LaserModelType::kBeam;
  p.z_hit = 0.8;
  p.z_short = 0.12;
  p.z_max = 0.07;
  p.z_rand = 0.04;
  p.sigma_hit = 0.2;
  p.lambda_short = 0.3;
  const SensorModel model(p, &map);
  const double rmax = 10.0, expected_range = 4.0 - kP1.x;  // the wall's face: 2.975 m
  const double s2 = 2 * p.sigma_hit * p.sigma_hit;
  // Short (1.0 m, z = -1.975): hit + short + rand terms.
  const double z_short = 1.0 - expected_range;
  const double pz_short = p.z_hit * std::exp(-z_short * z_short / s2) +
                          p.z_short * p.lambda_short * std::exp(-p.lambda_short * 1.0) +
                          p.z_rand / rmax;
  // Just long (3.075 m, z = +0.1): hit + rand.
  const double pz_hit = p.z_hit * std::exp(-0.01 / s2) + p.z_rand / rmax;
  // Max reading (10 m, z = 7.025): hit (~0) + max, no rand.
  const double pz_max = p.z_hit * std::exp(-7.025 * 7.025 / s2) + p.z_max;
  const double readings[] = {1.0, 3.075, 10.0};
  const double pzs[] = {pz_short, pz_hit, pz_max};
  bool log_domain = true;
  double all = 1.0;
  for (int k = 0; k < 3; ++k) {
    const auto w = evaluate(model, makeScan({readings[k]}, {0.0}, rmax), particlesAt({kP1}), false,
                            &log_domain);
    EXPECT_FALSE(log_domain);
    EXPECT_NEAR(w[0], 1.0 + std::pow(pzs[k], 3), 1e-9) << readings[k];
    all += std::pow(pzs[k], 3);
  }
  const auto w = evaluate(model, makeScan({1.0, 3.075, 10.0}, {0.0, 0.0, 0.0}, rmax),
                          particlesAt({kP1}), false, &log_domain);
  EXPECT_NEAR(w[0], all, 1e-9);
  // The expected range is capped at range_max (2 m): a max reading there is a perfect hit.
  const auto wc =
      evaluate(model, makeScan({2.0}, {0.0}, 2.0), particlesAt({kP1}), false, &log_domain);
  EXPECT_NEAR(wc[0], 1.0 + std::pow(p.z_hit + p.z_max, 3), 1e-9);
}

TEST(SensorModel, ResultsDoNotDependOnTheMapOriginsFrame) {
  // The same world expressed with a rotated, offset grid origin T: the particle T ⊕ P must
  // see exactly what P sees in the unrotated map (end points at cell centres: same cells).
  const Pose2 t{0.7, -1.3, 0.9};
  const LikelihoodMap a(oneWallGrid()), b(oneWallGrid(t));
  const PlanarScan scan =
      makeScan({3.0, 2.5, 0.5, 2.0, 1.0}, {0.0, 0.0, M_PI / 2, M_PI, 0.0}, 10.0, 0.05, 0.0);
  const Pose2 p{0.975, 1.525, 0.0};
  for (auto type : {LaserModelType::kLikelihoodField, LaserModelType::kLikelihoodFieldProb,
                    LaserModelType::kBeam}) {
    auto params = fieldParams(type);
    const SensorModel ma(params, &a), mb(params, &b);
    bool la, lb;
    const auto wa = evaluate(ma, scan, particlesAt({p}), false, &la);
    const auto wb = evaluate(mb, scan, particlesAt({t.compose(p)}), false, &lb);
    EXPECT_NEAR(wa[0], wb[0], 1e-6 * std::fabs(wa[0])) << toString(type);
    EXPECT_GT(std::fabs(wa[0] - (type == LaserModelType::kLikelihoodFieldProb ? 0.0 : 1.0)),
              1e-3)
        << toString(type);  // not trivially empty
  }
}

TEST(SensorModel, FieldAndBeamProbabilityFormulas) {
  LaserModelParams p;
  p.z_hit = 0.7;
  p.z_short = 0.2;
  p.z_max = 0.06;
  p.z_rand = 0.3;
  p.sigma_hit = 0.15;
  p.lambda_short = 0.5;
  p.likelihood_max_dist = 1.0;
  const SensorModel model(p, nullptr);
  const double s2 = 2 * 0.15 * 0.15;
  for (double d : {0.0, 0.1, 0.4, 0.99}) {
    EXPECT_NEAR(model.fieldBeamProbability(d, 8.0), 0.7 * std::exp(-d * d / s2) + 0.3 / 8.0, 1e-15);
  }
  // Capped at likelihood_max_dist.
  EXPECT_DOUBLE_EQ(model.fieldBeamProbability(5.0, 8.0), model.fieldBeamProbability(1.0, 8.0));
  // Long reading: no short term.
  EXPECT_NEAR(model.beamProbability(3.2, 3.0, 8.0), 0.7 * std::exp(-0.04 / s2) + 0.3 / 8.0, 1e-15);
  // Short reading: plus z_short lambda exp(-lambda r).
  EXPECT_NEAR(model.beamProbability(2.0, 3.0, 8.0),
              0.7 * std::exp(-1.0 / s2) + 0.2 * 0.5 * std::exp(-0.5 * 2.0) + 0.3 / 8.0, 1e-15);
  // Max reading: z_max instead of z_rand.
  EXPECT_NEAR(model.beamProbability(8.0, 3.0, 8.0), 0.7 * std::exp(-25.0 / s2) + 0.06, 1e-15);
  EXPECT_NEAR(model.beamProbability(8.0, 8.0, 8.0), 0.7 + 0.06, 1e-15);
}

// --- Beam skipping (likelihood_field_prob). ---
namespace {

// 8 particles at P1 and 2 at P2 = P1 + 1.5 m along x, two beams along +x:
//   beam A (3.0 m): P1's end point in the wall (d = 0.025 m), P2's at cell 110 (1.475 m);
//   beam B (1.5 m): P1's at cell 50 (d = 1.475 m), P2's in the wall (0.025 m).
// With beam_skip_distance 0.5 m, A agrees with 8/10 of the particles, B with 2/10: below the
// 0.3 threshold, B is skipped.
struct SkipFixture {
  LikelihoodMap map{oneWallGrid()};
  LaserModelParams params = [] {
    auto p = fieldParams(LaserModelType::kLikelihoodFieldProb);
    p.do_beamskip = true;
    p.beam_skip_distance = 0.5;
    p.beam_skip_threshold = 0.3;
    p.beam_skip_error_threshold = 0.6;
    return p;
  }();
  PlanarScan scan = makeScan({3.0, 1.5}, {0.0, 0.0});
  ParticleSet set = [] {
    std::vector<Pose2> poses(8, kP1);
    poses.push_back({2.525, 1.525, 0.0});
    poses.push_back({2.525, 1.525, 0.0});
    return particlesAt(poses);
  }();
  double logPz(double d) const { return std::log(fieldPz(params, d, 10.0)); }
};

}  // namespace

TEST(BeamSkipping, ABeamMostParticlesDoNotExplainIsDropped) {
  SkipFixture f;
  const SensorModel model(f.params, &f.map);
  bool log_domain;
  const auto w = evaluate(model, f.scan, f.set, true, &log_domain);
  EXPECT_TRUE(log_domain);
  EXPECT_EQ(model.lastSkippedBeams(), 1u);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(w[i], f.logPz(wallDistance(80)), 1e-5);  // A only
  for (int i = 8; i < 10; ++i) EXPECT_NEAR(w[i], f.logPz(wallDistance(110)), 1e-5);
}

TEST(BeamSkipping, TheAllBeamLikelihoodIsTheUnskippedOne) {
  // The filter compares the belief with recovery guesses on every beam: the same evaluation
  // reports that too, equal to evaluating without skipping.
  SkipFixture f;
  const SensorModel model(f.params, &f.map);
  std::vector<double> skipped_w, all, unskipped_w;
  bool log_domain = false;
  model.evaluate(f.scan, f.set, true, &skipped_w, &log_domain, nullptr, &all);
  ASSERT_EQ(model.lastSkippedBeams(), 1u);
  model.evaluate(f.scan, f.set, false, &unskipped_w, &log_domain);
  ASSERT_EQ(all.size(), unskipped_w.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_NEAR(all[i], unskipped_w[i], 1e-9) << i;
    EXPECT_NE(all[i], skipped_w[i]) << i;  // the skip did change the weights
  }
  // Nothing skipped: the all-beam likelihood is the likelihood.
  model.evaluate(f.scan, f.set, false, &unskipped_w, &log_domain, nullptr, &all);
  EXPECT_EQ(all, unskipped_w);
}

TEST(BeamSkipping, ADistanceBeyondTheLikelihoodCapStillCountsAgainstTheSkipDistance) {
  // The model scores every distance beyond likelihood_max_dist alike, but beam skipping
  // compares the distance itself: with a cap of 0.3 m, beam B's 1.475 m at P1 is within a
  // skip distance of 1.6 m (kept: all 10 particles explain it) and beyond one of 1.4 m.
  SkipFixture f;
  f.params.likelihood_max_dist = 0.3;
  f.params.beam_skip_distance = 1.6;
  bool log_domain;
  const SensorModel keep(f.params, &f.map);
  evaluate(keep, f.scan, f.set, true, &log_domain);
  EXPECT_EQ(keep.lastSkippedBeams(), 0u);
  f.params.beam_skip_distance = 1.4;
  const SensorModel skip(f.params, &f.map);
  const auto w = evaluate(skip, f.scan, f.set, true, &log_domain);
  EXPECT_EQ(skip.lastSkippedBeams(), 1u);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(w[i], f.logPz(wallDistance(80)), 1e-5);  // A only
}

TEST(BeamSkipping, AllBeamsAreKeptWhenTooManyWouldBeSkipped) {
  SkipFixture f;
  // 1 of 2 beams skipped is 50 %, more than an error threshold of 40 %: keep them all.
  f.params.beam_skip_error_threshold = 0.4;
  const SensorModel model(f.params, &f.map);
  bool log_domain;
  const auto w = evaluate(model, f.scan, f.set, true, &log_domain);
  EXPECT_EQ(model.lastSkippedBeams(), 0u);
  const double both = f.logPz(wallDistance(80)) + f.logPz(wallDistance(50));
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(w[i], both, 1e-5);
}

TEST(BeamSkipping, AScanWithNoBeamScoresEveryParticleAlikeWhileConverged) {
  // Found by fuzz_laser_scan: every beam of a scan dropped (NaN), the set converged with beam
  // skipping on, read the empty scratch row (UB: a reference to a null pointer).
  SkipFixture f;
  f.scan.range.clear();
  f.scan.bearing.clear();
  const SensorModel model(f.params, &f.map);
  bool log_domain = false;
  const auto w = evaluate(model, f.scan, f.set, true, &log_domain);
  ASSERT_EQ(w.size(), f.set.size());
  for (double v : w) EXPECT_EQ(v, 0.0);  // log 1
  EXPECT_EQ(model.lastSkippedBeams(), 0u);
}

TEST(BeamSkipping, OnlyWhenConvergedAndEnabled) {
  SkipFixture f;
  const double both = f.logPz(wallDistance(80)) + f.logPz(wallDistance(50));
  bool log_domain;
  {
    const SensorModel model(f.params, &f.map);
    evaluate(model, f.scan, f.set, true, &log_domain);
    ASSERT_EQ(model.lastSkippedBeams(), 1u);
    const auto w = evaluate(model, f.scan, f.set, false, &log_domain);  // not converged
    EXPECT_EQ(model.lastSkippedBeams(), 0u);  // reset by the new evaluation
    for (int i = 0; i < 10; ++i) EXPECT_NEAR(w[i], both, 1e-5);
  }
  f.params.do_beamskip = false;
  const SensorModel model(f.params, &f.map);
  const auto w = evaluate(model, f.scan, f.set, true, &log_domain);
  EXPECT_EQ(model.lastSkippedBeams(), 0u);
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(w[i], both, 1e-5);
}

// Regression: the per-cell likelihood tables were keyed on the map's address only, so a map
// replaced at the same address (here assigned in place) was scored with the old map's tables.
TEST(LikelihoodField, ANewMapAtTheSameAddressIsUsed) {
  LikelihoodMap map(oneWallGrid());
  const auto params = fieldParams(LaserModelType::kLikelihoodField);
  SensorModel model(params, &map);
  const PlanarScan scan = makeScan({3.0}, {0.0});  // ends on the wall (column 80)
  bool log_domain;
  const double on_wall = evaluate(model, scan, particlesAt({kP1}), false, &log_domain)[0];
  OccupancyGrid moved(120, 60, kRes, Pose2{}, OccupancyGrid::kFree);
  for (int cy = 0; cy < 60; ++cy) moved.at(100, cy) = OccupancyGrid::kOccupied;  // wall 1 m on
  map = LikelihoodMap(moved);
  model.setMap(&map);
  const double after = evaluate(model, scan, particlesAt({kP1}), false, &log_domain)[0];
  const SensorModel fresh(params, &map);
  const double expected = evaluate(fresh, scan, particlesAt({kP1}), false, &log_domain)[0];
  EXPECT_NEAR(expected, 1.0 + std::pow(fieldPz(params, wallDistance(80, 100), 10.0), 3), 1e-6);
  EXPECT_GT(on_wall, expected + 0.1);
  EXPECT_NEAR(after, expected, 1e-9);
}

// --- Scan building. ---

TEST(PlanarScan, SubsamplesWithAmclsStep) {
  // 360 beams, 60 wanted: step (360 - 1) / (60 - 1) = 6, beams 0, 6, ..., 354.
  std::vector<float> ranges(360);
  for (int i = 0; i < 360; ++i) ranges[i] = 1.0f + 0.01f * i;
  ScanBuildParams bp;
  bp.range_max = 30.0;
  bp.max_beams = 60;
  const double inc = M_PI / 180.0, a0 = -M_PI + inc / 2;
  std::size_t dropped = 99;
  const PlanarScan s = buildPlanarScan(ranges, a0, inc, 0.2, -0.1, 0.0, false, bp, &dropped);
  ASSERT_EQ(s.range.size(), 60u);
  ASSERT_EQ(s.bearing.size(), 60u);
  EXPECT_EQ(dropped, 0u);
  for (std::size_t k = 0; k < 60; ++k) {
    EXPECT_FLOAT_EQ(s.range[k], ranges[6 * k]);
    EXPECT_NEAR(s.bearing[k], normalizeAngle(a0 + 6.0 * k * inc), 1e-12);
  }
  EXPECT_EQ(s.origin_x, 0.2);
  EXPECT_EQ(s.origin_y, -0.1);
  EXPECT_EQ(s.range_max, 30.0);
  // max_beams <= 1: every beam.
  bp.max_beams = 1;
  EXPECT_EQ(buildPlanarScan(ranges, a0, inc, 0, 0, 0, false, bp).range.size(), 360u);
  // Fewer beams than wanted: all of them.
  bp.max_beams = 60;
  EXPECT_EQ(buildPlanarScan(std::vector<float>(40, 1.0f), a0, inc, 0, 0, 0, false, bp).range.size(),
            40u);
}

TEST(PlanarScan, InvalidReadingsAreDroppedAndCountedAndFarOnesBecomeMax) {
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  //                          0    1     2    3      4     5    6     7      8
  const std::vector<float> r{1.0f, nan, -inf, -0.5f, 0.05f, inf, 35.f, 30.0f, 0.1f};
  ScanBuildParams bp;
  bp.range_min = 0.1;
  bp.range_max = 30.0;
  bp.max_beams = 0;
  std::size_t dropped = 0;
  const PlanarScan s = buildPlanarScan(r, 0.0, 0.1, 0, 0, 0, false, bp, &dropped);
  // Dropped: NaN, -inf, negative, below range_min (0.05). 0.1 is at range_min: kept.
  EXPECT_EQ(dropped, 4u);
  const std::vector<double> want_r{1.0, 30.0, 30.0, 30.0, 0.1};
  const std::vector<double> want_b{0.0, 0.5, 0.6, 0.7, 0.8};
  ASSERT_EQ(s.range.size(), want_r.size());
  for (std::size_t k = 0; k < want_r.size(); ++k) {
    EXPECT_NEAR(s.range[k], want_r[k], 1e-6) << k;
    EXPECT_NEAR(s.bearing[k], want_b[k], 1e-12) << k;
  }
  EXPECT_EQ(s.maxReadings(), 3u);
  // Only the subsampled beams are considered: with step 2 (9 beams, 5 wanted) the NaN at 1
  // and the -0.5 at 3 are never looked at; -inf (2) and 0.05 (4) are.
  bp.max_beams = 5;
  buildPlanarScan(r, 0.0, 0.1, 0, 0, 0, false, bp, &dropped);
  EXPECT_EQ(dropped, 2u);
}

TEST(PlanarScan, BearingsIncludeTheLaserYawAndFlippedMirrorsThem) {
  const std::vector<float> r{1.0f, 2.0f, 3.0f};
  ScanBuildParams bp;
  bp.max_beams = 0;
  const double a0 = -0.4, inc = 0.4, yaw = 0.3;
  const PlanarScan up = buildPlanarScan(r, a0, inc, 0, 0, yaw, false, bp);
  const PlanarScan down = buildPlanarScan(r, a0, inc, 0, 0, yaw, true, bp);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(up.bearing[k], yaw + a0 + k * inc, 1e-12);
    EXPECT_NEAR(down.bearing[k], yaw - (a0 + k * inc), 1e-12);
    EXPECT_EQ(up.range[k], down.range[k]);
  }
  // Wrapped to (-pi, pi]: a laser facing backwards.
  const PlanarScan back = buildPlanarScan({1.0f}, 0.5, 0.1, 0, 0, M_PI, false, bp);
  EXPECT_NEAR(back.bearing[0], -M_PI + 0.5, 1e-12);
}

// --- Parameters. ---

TEST(LaserModelParams, ParseAndToStringRoundTrip) {
  for (auto type : {LaserModelType::kBeam, LaserModelType::kLikelihoodField,
                    LaserModelType::kLikelihoodFieldProb}) {
    LaserModelType parsed =
        type == LaserModelType::kBeam ? LaserModelType::kLikelihoodField : LaserModelType::kBeam;
    ASSERT_TRUE(parseLaserModelType(toString(type), &parsed));
    EXPECT_EQ(parsed, type);
  }
  LaserModelType t;
  EXPECT_FALSE(parseLaserModelType("likelihood-field", &t));
  EXPECT_FALSE(parseLaserModelType("", &t));
}

TEST(LaserModelParams, ValidateRejectsBadParameters) {
  EXPECT_NO_THROW(validate(LaserModelParams{}));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::function<void(LaserModelParams&)>> bad = {
      [](LaserModelParams& p) { p.z_hit = -0.1; },
      [](LaserModelParams& p) { p.z_short = -1.0; },
      [](LaserModelParams& p) { p.z_max = -0.01; },
      [&](LaserModelParams& p) { p.z_rand = nan; },
      [](LaserModelParams& p) { p.sigma_hit = 0.0; },
      [&](LaserModelParams& p) { p.sigma_hit = nan; },
      [](LaserModelParams& p) { p.lambda_short = -0.1; },
      [](LaserModelParams& p) { p.likelihood_max_dist = 0.0; },
      [](LaserModelParams& p) { p.beam_skip_distance = -0.5; },
      [](LaserModelParams& p) { p.beam_skip_threshold = 1.5; },
      [](LaserModelParams& p) { p.beam_skip_error_threshold = -0.1; },
      [](LaserModelParams& p) { p.z_hit = p.z_short = p.z_max = p.z_rand = 0.0; },
  };
  for (std::size_t k = 0; k < bad.size(); ++k) {
    LaserModelParams p;
    bad[k](p);
    EXPECT_THROW(validate(p), std::invalid_argument) << "case " << k;
    EXPECT_THROW(SensorModel(p, nullptr), std::invalid_argument) << "case " << k;
  }
  // setParams rejects and keeps the old parameters.
  LaserModelParams good;
  good.sigma_hit = 0.3;
  SensorModel model(good, nullptr);
  LaserModelParams p = good;
  p.sigma_hit = -1.0;
  EXPECT_THROW(model.setParams(p), std::invalid_argument);
  EXPECT_EQ(model.params().sigma_hit, 0.3);
}
