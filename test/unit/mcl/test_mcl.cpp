// The Monte Carlo localiser as a whole: determinism, initialisation, update gating, global
// localisation and kidnapping on a small synthetic map, KLD adaptation and parameter handling.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/mcl.hpp"

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
using namespace whereami::mcl;

namespace {

constexpr double kRes = 0.05;

void fillBox(OccupancyGrid* g, double x0, double y0, double x1, double y1, int8_t v) {
  for (int cy = static_cast<int>(std::lround(y0 / kRes)); cy < std::lround(y1 / kRes); ++cy) {
    for (int cx = static_cast<int>(std::lround(x0 / kRes)); cx < std::lround(x1 / kRes); ++cx) {
      g->at(cx, cy) = v;
    }
  }
}

// A 6 x 4 m room (0.05 m cells, one-cell walls) with obstacles that break every symmetry: a box
// inside the robot's circular path, a wall stub from the bottom, two pillars and a corner
// block. `pillar_dx` shifts the large pillar (a slightly different map of the same size).
OccupancyGrid roomGrid(double pillar_dx = 0.0) {
  OccupancyGrid g(120, 80, kRes, Pose2{}, OccupancyGrid::kFree);
  const int8_t occ = OccupancyGrid::kOccupied;
  fillBox(&g, 0.0, 0.0, 6.0, 0.05, occ);
  fillBox(&g, 0.0, 3.95, 6.0, 4.0, occ);
  fillBox(&g, 0.0, 0.0, 0.05, 4.0, occ);
  fillBox(&g, 5.95, 0.0, 6.0, 4.0, occ);
  fillBox(&g, 1.7, 1.6, 2.2, 2.3, occ);                          // inside the path
  fillBox(&g, 3.9, 0.0, 4.0, 1.5, occ);                          // wall stub
  fillBox(&g, 4.8 + pillar_dx, 2.8, 5.1 + pillar_dx, 3.1, occ);  // large pillar
  fillBox(&g, 5.4, 0.6, 5.6, 0.8, occ);                          // small pillar
  fillBox(&g, 0.0, 3.4, 0.5, 4.0, occ);                          // corner block
  return g;
}

// The robot drives a regular polygon: each step 0.15 m straight on, then a 0.125 rad left
// turn (circumradius 0.15 / (2 sin 0.0625) = 1.2 m around about (2.07, 2.0)). Every step is
// one filter update (update_min_d = 0.1 m).
const Pose2 kStep{0.15, 0.0, 0.125};
const Pose2 kPathStart{2.0, 0.8, 0.0};

Pose2 pathCentre() {
  const double half = kStep.yaw / 2, r = kStep.x / (2 * std::sin(half));
  Pose2 c;
  kPathStart.transformPoint(kStep.x / 2, r * std::cos(half), &c.x, &c.y);
  return c;
}

// A simulated laser at the robot's centre: `beams` readings over a full turn, exact ranges
// cast in the true map.
PlanarScan scanAt(const LikelihoodMap& truth, const Pose2& pose, int beams = 90,
                  double range_max = 8.0) {
  PlanarScan s;
  s.range_max = range_max;
  for (int k = 0; k < beams; ++k) {
    const double b = -M_PI + 2 * M_PI * k / beams;
    s.bearing.push_back(b);
    s.range.push_back(truth.castRay(pose.x, pose.y, pose.yaw + b, range_max));
  }
  return s;
}

// The odometry frame: any fixed transform of the map frame; exact odometry.
const Pose2 kOdomInMap{0.3, -0.2, 0.4};
Pose2 odomOf(const Pose2& truth) { return kOdomInMap.inverse().compose(truth); }

double positionError(const Estimate& e, const Pose2& truth) {
  return std::hypot(e.pose.x - truth.x, e.pose.y - truth.y);
}
double yawError(const Estimate& e, const Pose2& truth) {
  return std::fabs(normalizeAngle(e.pose.yaw - truth.yaw));
}

MclParams defaultParams() {
  MclParams p;
  p.filter.kld.max_particles = 5000;
  p.filter.kld.min_particles = 100;
  p.filter.recovery_alpha_slow = 0.001;
  p.filter.recovery_alpha_fast = 0.1;
  p.filter.global_particles = 0;  // max_particles
  return p;
}

bool sameParticles(const ParticleSet& a, const ParticleSet& b) {
  return a.x == b.x && a.y == b.y && a.yaw == b.yaw && a.weight == b.weight;
}

struct Room {
  OccupancyGrid grid = roomGrid();
  LikelihoodMap truth{grid};
};

}  // namespace

TEST(MclWorld, ThePathStaysInFreeSpace) {
  // A precondition of the tests below, checked rather than assumed.
  Room room;
  Pose2 p = kPathStart;
  const Pose2 c = pathCentre();
  for (int k = 0; k < 60; ++k, p = p.compose(kStep)) {
    ASSERT_TRUE(room.truth.isFreeAt(p.x, p.y)) << k;
    ASSERT_GT(room.truth.obstacleDistanceAt(p.x, p.y), 0.3) << k;
    ASSERT_NEAR(std::hypot(p.x - c.x, p.y - c.y), 1.2, 0.01) << k;
  }
}

TEST(Mcl, SameSeedGivesIdenticalParticlesAndADifferentSeedDoesNot) {
  Room room;
  auto run = [&](std::uint64_t seed) {
    Mcl f(defaultParams(), seed);
    f.setMap(room.grid);
    f.globalLocalisation();
    Pose2 truth = kPathStart;
    for (int k = 0; k < 6; ++k, truth = truth.compose(kStep)) {
      f.update(odomOf(truth), scanAt(room.truth, truth));
    }
    return f.particles();
  };
  const ParticleSet a = run(7), b = run(7), c = run(8);
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(sameParticles(a, b));
  EXPECT_FALSE(sameParticles(a, c));
}

// ~threads changes how fast, never what: a global start, convergence, beam skipping and the
// recovery's scored guesses (which call the sensor model too), with 1, 2 and 3 scoring threads,
// give the same particles to the bit, for each laser model.
TEST(Mcl, TheThreadCountDoesNotChangeOneBit) {
  Room room;
  for (const LaserModelType type : {LaserModelType::kLikelihoodFieldProb,
                                    LaserModelType::kLikelihoodField, LaserModelType::kBeam}) {
    auto run = [&](int threads) {
      MclParams p = defaultParams();
      p.laser.type = type;
      p.threads = threads;
      if (type == LaserModelType::kBeam) p.filter.kld.max_particles = 1500;  // slow model
      Mcl f(p, 11);
      f.setMap(room.grid);
      f.globalLocalisation();
      Pose2 truth = kPathStart;
      for (int k = 0; k < 12; ++k, truth = truth.compose(kStep)) {
        // Halfway, the robot is carried 1 m away: the recovery draws and scores guesses.
        const Pose2 seen = k < 6 ? truth : Pose2{truth.x + 1.0, truth.y, truth.yaw};
        f.update(odomOf(truth), scanAt(room.truth, seen));
      }
      return f.particles();
    };
    const ParticleSet one = run(1);
    ASSERT_GT(one.size(), 0u);
    EXPECT_TRUE(sameParticles(one, run(2))) << toString(type);
    EXPECT_TRUE(sameParticles(one, run(3))) << toString(type);
  }
}

TEST(Mcl, ThreadCountsOutsideTheRangeAreRefused) {
  MclParams p = defaultParams();
  for (int bad : {0, -1, kMaxThreads + 1}) {
    p.threads = bad;
    EXPECT_THROW(Mcl(p, 1), std::invalid_argument) << bad;
  }
  Mcl f(defaultParams(), 1);
  p.threads = 0;
  EXPECT_THROW(f.setParams(p), std::invalid_argument);
  p.threads = 2;
  EXPECT_NO_THROW(f.setParams(p));
}

TEST(Mcl, InitialiseDrawsMaxParticlesFromTheGaussian) {
  Room room;
  MclParams p = defaultParams();
  Mcl f(p, 1);
  f.setMap(room.grid);
  Eigen::Matrix3d cov;
  cov << 0.04, 0.01, 0.0,  //
      0.01, 0.02, 0.005,   //
      0.0, 0.005, 0.03;
  const Pose2 mean{1.0, 1.0, 0.5};
  std::string why;
  ASSERT_TRUE(f.initialise(mean, cov, &why)) << why;
  const ParticleSet& s = f.particles();
  ASSERT_EQ(s.size(), p.filter.kld.max_particles);
  const double n = static_cast<double>(s.size());
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < s.size(); ++i) {
    m += Eigen::Vector3d(s.x[i], s.y[i], normalizeAngle(s.yaw[i] - mean.yaw));
    EXPECT_DOUBLE_EQ(s.weight[i], 1.0 / n);
  }
  m /= n;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Eigen::Vector3d d =
        Eigen::Vector3d(s.x[i], s.y[i], normalizeAngle(s.yaw[i] - mean.yaw)) - m;
    c += d * d.transpose() / (n - 1);
  }
  // 5 standard errors of a mean (sqrt(var / n)) and of a covariance entry.
  EXPECT_NEAR(m.x(), mean.x, 5 * std::sqrt(cov(0, 0) / n));
  EXPECT_NEAR(m.y(), mean.y, 5 * std::sqrt(cov(1, 1) / n));
  EXPECT_NEAR(m.z(), 0.0, 5 * std::sqrt(cov(2, 2) / n));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(c(i, j), cov(i, j),
                  5 * std::sqrt((cov(i, i) * cov(j, j) + cov(i, j) * cov(i, j)) / n));
    }
  }
  EXPECT_TRUE(f.estimate().valid);
  EXPECT_EQ(f.injectionProbability(), 0.0);
}

TEST(Mcl, ParticleCountsBeyondTheLimitAreClampedNamingTheParameter) {
  // As a user tries it: rosrun whereami mcl _max_particles:=1000000000 (amcl allocates until
  // the OOM killer ends it). Clamped, said, and the filter then runs at the limit.
  MclParams p = defaultParams();
  EXPECT_TRUE(whereami::mcl::limitParticleCounts(&p.filter).empty()) << "defaults are kept";
  p.filter.kld.max_particles = 1000000000;
  p.filter.global_particles = 3000000;
  const auto said = whereami::mcl::limitParticleCounts(&p.filter);
  ASSERT_EQ(said.size(), 2u);
  EXPECT_NE(said[0].find("max_particles 1000000000"), std::string::npos) << said[0];
  EXPECT_NE(said[0].find("clamped to 2000000"), std::string::npos) << said[0];
  EXPECT_NE(said[1].find("global_particles 3000000"), std::string::npos) << said[1];
  EXPECT_EQ(p.filter.kld.max_particles, whereami::mcl::kParticleLimit);
  EXPECT_EQ(p.filter.global_particles, whereami::mcl::kParticleLimit);
  p.filter.global_particles = 0;  // global localisation with max_particles: the limit
  Room room;
  Mcl f(p, 7);
  f.setMap(room.grid);
  f.globalLocalisation();
  EXPECT_EQ(f.particles().size(), whereami::mcl::kParticleLimit);
}

TEST(Mcl, InitialiseRejectsBadCovariancesAndOffMapPosesAndChangesNothing) {
  Room room;
  Mcl f(defaultParams(), 2);
  f.setMap(room.grid);
  f.globalLocalisation();
  const ParticleSet before = f.particles();
  const Estimate estimate_before = f.estimate();
  const Eigen::Matrix3d ok = Eigen::Vector3d(0.1, 0.1, 0.05).asDiagonal();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* what;
    Pose2 mean;
    Eigen::Matrix3d cov;
  };
  std::vector<Case> cases;
  Eigen::Matrix3d asym = ok;
  asym(0, 1) = 0.02;  // (1, 0) stays 0
  cases.push_back({"not symmetric", {1.0, 1.0, 0.0}, asym});
  Eigen::Matrix3d indefinite = ok;
  indefinite(0, 1) = indefinite(1, 0) = 0.2;  // eigenvalues of the xy block -0.1 and 0.3
  cases.push_back({"negative eigenvalue", {1.0, 1.0, 0.0}, indefinite});
  Eigen::Matrix3d negative = ok;
  negative(2, 2) = -0.01;
  cases.push_back({"negative variance", {1.0, 1.0, 0.0}, negative});
  Eigen::Matrix3d with_nan = ok;
  with_nan(2, 2) = nan;
  cases.push_back({"NaN", {1.0, 1.0, 0.0}, with_nan});
  cases.push_back({"outside the map", {10.0, 1.0, 0.0}, ok});
  cases.push_back({"outside the map (negative)", {-0.5, 1.0, 0.0}, ok});
  cases.push_back({"NaN pose", {nan, 1.0, 0.0}, ok});
  for (const auto& c : cases) {
    std::string why;
    EXPECT_FALSE(f.initialise(c.mean, c.cov, &why)) << c.what;
    EXPECT_FALSE(why.empty()) << c.what;
    EXPECT_TRUE(sameParticles(f.particles(), before)) << c.what;
    EXPECT_EQ(f.estimate().pose.x, estimate_before.pose.x) << c.what;
    EXPECT_EQ(f.estimate().clusters, estimate_before.clusters) << c.what;
  }
  // A zero covariance is positive semi-definite: every particle at the mean.
  ASSERT_TRUE(f.initialise({1.0, 1.0, 0.3}, Eigen::Matrix3d::Zero()));
  for (std::size_t i = 0; i < f.particles().size(); ++i) {
    ASSERT_EQ(f.particles().pose(i).x, 1.0);
    ASSERT_NEAR(f.particles().pose(i).yaw, 0.3, 1e-15);  // through normalizeAngle
  }
}

TEST(Mcl, GlobalLocalisationFillsTheFreeCells) {
  Room room;
  for (std::size_t global : {std::size_t{0}, std::size_t{1234}}) {
    MclParams p = defaultParams();
    p.filter.global_particles = global;
    Mcl f(p, 3);
    EXPECT_THROW(f.globalLocalisation(), std::logic_error);  // no map yet
    f.setMap(room.grid);
    f.globalLocalisation();
    const std::size_t expected = global == 0 ? p.filter.kld.max_particles : global;
    ASSERT_EQ(f.particles().size(), expected);
    double sum = 0.0;
    for (std::size_t i = 0; i < f.particles().size(); ++i) {
      const Pose2 q = f.particles().pose(i);
      int cx, cy;
      ASSERT_TRUE(room.grid.worldToCell(q.x, q.y, &cx, &cy));
      ASSERT_EQ(room.grid.at(cx, cy), OccupancyGrid::kFree) << q.x << "," << q.y;
      sum += f.particles().weight[i];
    }
    EXPECT_NEAR(sum, 1.0, 1e-9);
    EXPECT_FALSE(f.estimate().converged);
  }
}

TEST(Mcl, UpdatesOnlyAfterEnoughMotionOrWhenForced) {
  Room room;
  MclParams p = defaultParams();  // update_min_d 0.1 m, update_min_a 0.2 rad
  Mcl f(p, 4);
  f.setMap(room.grid);
  const Pose2 truth{1.0, 1.0, 0.0};
  ASSERT_TRUE(f.initialise(truth, Eigen::Vector3d(0.01, 0.01, 0.01).asDiagonal()));
  const PlanarScan scan = scanAt(room.truth, truth);
  // The first scan after initialisation always updates, motion or not.
  EXPECT_TRUE(f.update({0.0, 0.0, 0.0}, scan).updated);
  auto expectNoUpdate = [&](const Pose2& odom, const char* what) {
    const ParticleSet before = f.particles();
    EXPECT_FALSE(f.update(odom, scan).updated) << what;
    EXPECT_TRUE(sameParticles(f.particles(), before)) << what;  // not even moved
  };
  expectNoUpdate({0.0, 0.0, 0.0}, "no motion");
  expectNoUpdate({0.05, 0.0, 0.0}, "5 cm");
  expectNoUpdate({0.0, 0.0, 0.15}, "0.15 rad");
  // 0.11 m from the last update's pose (the skipped ones do not move the reference).
  EXPECT_TRUE(f.update({0.11, 0.0, 0.0}, scan).updated);
  expectNoUpdate({0.11, 0.0, 0.1}, "0.1 rad");
  expectNoUpdate({0.11, 0.0, -0.1}, "-0.1 rad");
  EXPECT_TRUE(f.update({0.11, 0.0, -0.25}, scan).updated);  // 0.25 rad
  EXPECT_TRUE(f.update({0.11, 0.0, -0.25}, scan, true).updated);
  expectNoUpdate({0.11, 0.0, -0.25}, "no motion after a forced update");
  // Re-initialising makes the next scan update again.
  f.globalLocalisation();
  EXPECT_TRUE(f.update({0.11, 0.0, -0.25}, scan).updated);
  expectNoUpdate({0.11, 0.0, -0.25}, "no motion after the first scan");
}

TEST(Mcl, NoUpdateWithoutAMapOrParticles) {
  Room room;
  Mcl f(defaultParams(), 5);
  const PlanarScan scan = scanAt(room.truth, {1.0, 1.0, 0.0});
  EXPECT_FALSE(f.update({0, 0, 0}, scan, true).updated);
  f.setMap(room.grid);
  EXPECT_FALSE(f.initialised());
  EXPECT_FALSE(f.update({0, 0, 0}, scan, true).updated);
  EXPECT_FALSE(f.estimate().valid);
}

TEST(Mcl, AScanWithoutUsableBeamsDoesNotChangeTheWeights) {
  Room room;
  Mcl f(defaultParams(), 6);
  f.setMap(room.grid);
  const Pose2 truth{1.0, 1.0, 0.0};
  ASSERT_TRUE(f.initialise(truth, Eigen::Vector3d(0.02, 0.02, 0.02).asDiagonal()));
  PlanarScan blind = scanAt(room.truth, truth);
  std::fill(blind.range.begin(), blind.range.end(), blind.range_max);  // all max readings
  f.update({0.0, 0.0, 0.0}, scanAt(room.truth, truth));                // the first update
  const ParticleSet before = f.particles();
  // Moved 0.2 m: due, but likelihood_field ignores max readings: motion only.
  const UpdateResult r = f.update({0.2, 0.0, 0.0}, blind);
  EXPECT_FALSE(r.updated);
  EXPECT_FALSE(r.resampled);
  EXPECT_EQ(f.particles().weight, before.weight);
  EXPECT_NE(f.particles().x, before.x);  // the motion was applied
  // An empty scan is no evidence either.
  PlanarScan empty;
  EXPECT_FALSE(f.update({0.4, 0.0, 0.0}, empty).updated);
  // The beam model does use max readings.
  MclParams p = defaultParams();
  p.laser.type = LaserModelType::kBeam;
  f.setParams(p);
  EXPECT_TRUE(f.update({0.6, 0.0, 0.0}, blind).updated);
}

TEST(Mcl, ConvergesFromAUniformStartAndKldShrinksTheSet) {
  Room room;
  MclParams p = defaultParams();
  Mcl f(p, 11);
  f.setMap(room.grid);
  f.globalLocalisation();
  Pose2 truth = kPathStart;
  std::size_t spread_count = 0;
  double converged_count = 0.0;  // mean over the last 10 updates
  int converged_at = -1;
  for (int k = 0; k < 60; ++k, truth = truth.compose(kStep)) {
    const UpdateResult r = f.update(odomOf(truth), scanAt(room.truth, truth));
    ASSERT_TRUE(r.updated) << k;
    if (k == 0) spread_count = f.particles().size();
    if (k >= 50) converged_count += f.particles().size() / 10.0;
    const Estimate& e = f.estimate();
    if (converged_at < 0 && e.converged && positionError(e, truth) < 0.2 &&
        yawError(e, truth) < 0.2) {
      converged_at = k;
    }
  }
  // Truth here is the pose of the last scan fed in.
  truth = truth.compose(kStep.inverse());
  const Estimate& e = f.estimate();
  EXPECT_GE(converged_at, 0);
  EXPECT_LT(converged_at, 40);
  EXPECT_TRUE(e.converged);
  EXPECT_LT(positionError(e, truth), 0.2) << e.pose.x << "," << e.pose.y;
  EXPECT_LT(yawError(e, truth), 0.2) << e.pose.yaw;
  // While spread over the room the set needs (nearly) max_particles; converged, a fraction
  // (~1300 here: the motion noise keeps ~10-20 bins of 0.5 m / 10 degrees occupied).
  EXPECT_GE(spread_count, p.filter.kld.max_particles * 9 / 10);
  EXPECT_LT(converged_count, 0.4 * spread_count);
  EXPECT_GE(f.particles().size(), p.filter.kld.min_particles);
}

TEST(Mcl, RecoversFromKidnapping) {
  Room room;
  MclParams p = defaultParams();  // recovery on: alpha_slow 0.001, alpha_fast 0.1
  Mcl f(p, 12);
  f.setMap(room.grid);
  // Tracking from a known start, so that w_slow is seeded with the tracking likelihood. (After
  // a global start it is seeded with the spread set's much lower one and, at alpha_slow =
  // 0.001, needs thousands of updates to catch up; until then a drop of w_fast after a
  // kidnapping need not reach below it. amcl behaves the same.)
  Pose2 truth = kPathStart;
  ASSERT_TRUE(f.initialise(truth, Eigen::Vector3d(0.01, 0.01, 0.01).asDiagonal()));
  Pose2 odom = odomOf(truth);
  for (int k = 0; k < 40; ++k) {
    f.update(odom, scanAt(room.truth, truth));
    truth = truth.compose(kStep);
    odom = odom.compose(kStep);
  }
  ASSERT_TRUE(f.estimate().converged);
  ASSERT_LT(positionError(f.estimate(), truth.compose(kStep.inverse())), 0.2);
  EXPECT_LT(f.injectionProbability(), 0.05);  // tracking well: (almost) no injection
  // Kidnap: the robot is carried half way round its path (rotated by pi about the path's
  // centre, so it keeps driving the same polygon); the odometry notices nothing.
  const Pose2 c = pathCentre();
  truth = {2 * c.x - truth.x, 2 * c.y - truth.y, normalizeAngle(truth.yaw + M_PI)};
  double max_injection = 0.0;
  std::size_t injected = 0;
  int recovered_at = -1;
  for (int k = 0; k < 150; ++k) {
    const UpdateResult r = f.update(odom, scanAt(room.truth, truth));
    injected += r.injected;
    max_injection = std::max(max_injection, f.injectionProbability());
    const Estimate& e = f.estimate();
    const bool good = e.converged && positionError(e, truth) < 0.2 && yawError(e, truth) < 0.2;
    if (good && recovered_at < 0) recovered_at = k;
    if (!good) recovered_at = -1;  // must stay recovered to the end
    truth = truth.compose(kStep);
    odom = odom.compose(kStep);
  }
  EXPECT_GT(max_injection, 0.0);
  EXPECT_GT(injected, 0u);
  EXPECT_GE(recovered_at, 0) << "not recovered (or lost again) within 150 updates";
  EXPECT_LT(recovered_at, 120);
}

TEST(Mcl, SetParamsRejectsInvalidParametersAndKeepsTheOldOnes) {
  const MclParams good = defaultParams();
  Mcl f(good, 13);
  std::vector<void (*)(MclParams&)> bad = {
      [](MclParams& p) { p.filter.kld.min_particles = 0; },
      [](MclParams& p) { p.filter.kld.max_particles = p.filter.kld.min_particles - 1; },
      [](MclParams& p) { p.filter.kld.epsilon = 0.0; },
      [](MclParams& p) { p.filter.kld.z = 0.0; },
      [](MclParams& p) { p.filter.kld.bins.yaw = -0.1; },
      [](MclParams& p) { p.filter.update_min_d = -0.1; },
      [](MclParams& p) { p.filter.update_min_a = std::numeric_limits<double>::quiet_NaN(); },
      [](MclParams& p) { p.filter.resample_interval = 0; },
      [](MclParams& p) { p.filter.recovery_alpha_slow = 1.5; },
      [](MclParams& p) { p.filter.recovery_alpha_fast = p.filter.recovery_alpha_slow; },
      [](MclParams& p) { p.filter.converged_min_weight = 1.5; },
      [](MclParams& p) { p.filter.converged_max_xy_stddev = 0.0; },
      [](MclParams& p) { p.motion.alpha2 = -1.0; },
      [](MclParams& p) { p.laser.sigma_hit = 0.0; },
  };
  for (std::size_t k = 0; k < bad.size(); ++k) {
    MclParams p = good;
    p.filter.kld.max_particles = 777;  // a visible change, were it accepted
    bad[k](p);
    EXPECT_THROW(f.setParams(p), std::invalid_argument) << "case " << k;
    EXPECT_EQ(f.params().filter.kld.max_particles, good.filter.kld.max_particles) << k;
    EXPECT_EQ(f.params().laser.sigma_hit, good.laser.sigma_hit) << k;
    EXPECT_EQ(f.params().motion.alpha2, good.motion.alpha2) << k;
    EXPECT_THROW(Mcl(p, 1), std::invalid_argument) << "case " << k;
  }
  MclParams changed = good;
  changed.filter.kld.max_particles = 777;
  EXPECT_NO_THROW(f.setParams(changed));
  EXPECT_EQ(f.params().filter.kld.max_particles, 777u);
}

TEST(Mcl, SetMapRejectsMapsWithoutFreeCellsAndKeepsTheOldOne) {
  Mcl f(defaultParams(), 14);
  EXPECT_FALSE(f.hasMap());
  f.setMap(roomGrid());
  ASSERT_TRUE(f.hasMap());
  EXPECT_THROW(f.setMap(OccupancyGrid(10, 10, 0.05, Pose2{}, OccupancyGrid::kOccupied)),
               std::invalid_argument);
  EXPECT_THROW(f.setMap(OccupancyGrid(10, 10, 0.05, Pose2{}, OccupancyGrid::kUnknown)),
               std::invalid_argument);
  EXPECT_THROW(f.setMap(OccupancyGrid(10, 10, 0.05, Pose2{}, 50)), std::invalid_argument);
  EXPECT_THROW(f.setMap(OccupancyGrid{}), std::invalid_argument);
  EXPECT_TRUE(f.hasMap());
  EXPECT_EQ(f.map().width(), 120);
  EXPECT_EQ(f.map().height(), 80);
}

// Regression (see LikelihoodField.ANewMapAtTheSameAddressIsUsed): replacing the map must change
// what the sensor model sees; its tables were once keyed on the map's address, and the third map
// here is (with glibc) allocated where the first one was.
TEST(Mcl, SwitchingMapsUsesTheNewMap) {
  const Pose2 pose{4.5, 2.5, 0.3};
  const PlanarScan scan = scanAt(LikelihoodMap(roomGrid()), pose);
  auto firstWavg = [&](Mcl* f) {
    EXPECT_TRUE(f->initialise(pose, Eigen::Matrix3d::Zero()));
    return f->update({0, 0, 0}, scan).w_avg;
  };
  Mcl fresh(defaultParams(), 15);
  fresh.setMap(roomGrid(0.5));  // the large pillar 0.5 m further on
  const double expected = firstWavg(&fresh);
  Mcl f(defaultParams(), 15);
  f.setMap(roomGrid());
  const double original = firstWavg(&f);
  ASSERT_GT(std::fabs(original - expected), 1e-3);  // the maps differ where the scan looks
  f.setMap(roomGrid(0.25));
  f.setMap(roomGrid(0.5));
  EXPECT_NEAR(firstWavg(&f), expected, 1e-12);
}

// The shipped parameter file (config/mcl.yaml, which the node loads) holds the core's
// built-in defaults, so the filter run without ROS (mcl_trials, these tests) is the one the
// node runs.
TEST(ShippedConfig, MclYamlEqualsTheBuiltInDefaults) {
  const YAML::Node y = YAML::LoadFile(std::string(WHEREAMI_SOURCE_DIR) + "/config/mcl.yaml");
  const MclParams d;
  auto num = [&](const char* key) { return y[key].as<double>(); };
  EXPECT_EQ(y["min_particles"].as<std::size_t>(), d.filter.kld.min_particles);
  EXPECT_EQ(y["max_particles"].as<std::size_t>(), d.filter.kld.max_particles);
  EXPECT_EQ(y["global_particles"].as<std::size_t>(), d.filter.global_particles);
  EXPECT_EQ(y["threads"].as<int>(), d.threads);
  EXPECT_DOUBLE_EQ(num("kld_err"), d.filter.kld.epsilon);
  EXPECT_DOUBLE_EQ(num("kld_z"), d.filter.kld.z);
  EXPECT_NEAR(num("kld_bin_x"), d.filter.kld.bins.x, 1e-6);
  EXPECT_NEAR(num("kld_bin_y"), d.filter.kld.bins.y, 1e-6);
  EXPECT_NEAR(num("kld_bin_yaw"), d.filter.kld.bins.yaw, 1e-6);
  EXPECT_DOUBLE_EQ(num("update_min_d"), d.filter.update_min_d);
  EXPECT_DOUBLE_EQ(num("update_min_a"), d.filter.update_min_a);
  EXPECT_EQ(y["resample_interval"].as<int>(), d.filter.resample_interval);
  EXPECT_EQ(y["selective_resampling"].as<bool>(), d.filter.selective_resampling);
  EXPECT_DOUBLE_EQ(num("recovery_alpha_slow"), d.filter.recovery_alpha_slow);
  EXPECT_DOUBLE_EQ(num("recovery_alpha_fast"), d.filter.recovery_alpha_fast);
  EXPECT_EQ(y["recovery_candidates"].as<int>(), d.filter.recovery_candidates);
  EXPECT_DOUBLE_EQ(num("recovery_reset_threshold"), d.filter.recovery_reset_threshold);
  EXPECT_DOUBLE_EQ(num("converged_min_weight"), d.filter.converged_min_weight);
  EXPECT_DOUBLE_EQ(num("converged_max_xy_stddev"), d.filter.converged_max_xy_stddev);
  EXPECT_DOUBLE_EQ(num("converged_max_yaw_stddev"), d.filter.converged_max_yaw_stddev);
  LaserModelType laser;
  ASSERT_TRUE(parseLaserModelType(y["laser_model_type"].as<std::string>(), &laser));
  EXPECT_EQ(laser, d.laser.type);
  EXPECT_DOUBLE_EQ(num("laser_z_hit"), d.laser.z_hit);
  EXPECT_DOUBLE_EQ(num("laser_z_short"), d.laser.z_short);
  EXPECT_DOUBLE_EQ(num("laser_z_max"), d.laser.z_max);
  EXPECT_DOUBLE_EQ(num("laser_z_rand"), d.laser.z_rand);
  EXPECT_DOUBLE_EQ(num("laser_sigma_hit"), d.laser.sigma_hit);
  EXPECT_DOUBLE_EQ(num("laser_lambda_short"), d.laser.lambda_short);
  EXPECT_DOUBLE_EQ(num("laser_likelihood_max_dist"), d.laser.likelihood_max_dist);
  EXPECT_DOUBLE_EQ(num("laser_independent_beams"), d.laser.independent_beams);
  EXPECT_EQ(y["do_beamskip"].as<bool>(), d.laser.do_beamskip);
  EXPECT_DOUBLE_EQ(num("beam_skip_distance"), d.laser.beam_skip_distance);
  EXPECT_DOUBLE_EQ(num("beam_skip_threshold"), d.laser.beam_skip_threshold);
  EXPECT_DOUBLE_EQ(num("beam_skip_error_threshold"), d.laser.beam_skip_error_threshold);
  OdomModelType odom;
  ASSERT_TRUE(parseOdomModelType(y["odom_model_type"].as<std::string>(), &odom));
  EXPECT_EQ(odom, d.motion.type);
  EXPECT_DOUBLE_EQ(num("odom_alpha1"), d.motion.alpha1);
  EXPECT_DOUBLE_EQ(num("odom_alpha2"), d.motion.alpha2);
  EXPECT_DOUBLE_EQ(num("odom_alpha3"), d.motion.alpha3);
  EXPECT_DOUBLE_EQ(num("odom_alpha4"), d.motion.alpha4);
  EXPECT_DOUBLE_EQ(num("odom_alpha5"), d.motion.alpha5);
  EXPECT_NO_THROW(validate(d));
}

namespace {

// Track from the true start for 40 steps, then carry the robot half way round its path (the
// odometry notices nothing), as in RecoversFromKidnapping. Returns the truth and odometry
// after the kidnapping.
void trackThenKidnap(const Room& room, Mcl* f, Pose2* truth, Pose2* odom) {
  *truth = kPathStart;
  ASSERT_TRUE(f->initialise(*truth, Eigen::Vector3d(0.01, 0.01, 0.01).asDiagonal()));
  *odom = odomOf(*truth);
  for (int k = 0; k < 40; ++k) {
    f->update(*odom, scanAt(room.truth, *truth));
    *truth = truth->compose(kStep);
    *odom = odom->compose(kStep);
  }
  const Pose2 c = pathCentre();
  *truth = {2 * c.x - truth->x, 2 * c.y - truth->y, normalizeAngle(truth->yaw + M_PI)};
}

// The fraction of the particles the last resampling injected that lie within 0.5 m of `truth`,
// over the first `updates` updates after a kidnapping that inject any.
double injectedNearTruth(int candidates, std::uint64_t seed) {
  Room room;
  MclParams p = defaultParams();
  p.filter.recovery_candidates = candidates;
  p.filter.recovery_reset_threshold = 0.0;
  Mcl f(p, seed);
  f.setMap(room.grid);
  Pose2 truth, odom;
  trackThenKidnap(room, &f, &truth, &odom);
  std::size_t injected = 0, near = 0;
  for (int k = 0; k < 30 && injected < 2000; ++k) {
    const UpdateResult r = f.update(odom, scanAt(room.truth, truth));
    const ParticleSet& set = f.particles();
    for (std::size_t i = set.size() - r.injected; i < set.size(); ++i) {
      near += std::hypot(set.x[i] - truth.x, set.y[i] - truth.y) < 0.5;
    }
    injected += r.injected;
    truth = truth.compose(kStep);
    odom = odom.compose(kStep);
  }
  return injected ? static_cast<double>(near) / static_cast<double>(injected) : 0.0;
}

}  // namespace

TEST(Mcl, SensorResettingDrawsTheGuessesWhereTheScanFits) {
  // Uniform guesses land near the truth in proportion to area (~2-3 % of this room); guesses
  // drawn from 30 scan-weighed candidates each land there far more often.
  const double uniform = injectedNearTruth(1, 21), reset = injectedNearTruth(30, 21);
  EXPECT_GT(reset, 5.0 * uniform) << "uniform " << uniform << ", sensor resetting " << reset;
  EXPECT_GT(reset, 0.1);
}

namespace {

// Track for 40 steps, then 30 more with every third beam blocked at 0.3 m by something
// unmapped. `each(update, result, filter, truth)` is called after each blocked update.
template <typename Each>
void trackWithABlockedLaser(const MclParams& p, std::uint64_t seed, Each each) {
  Room room;
  Mcl f(p, seed);
  f.setMap(room.grid);
  Pose2 truth = kPathStart;
  ASSERT_TRUE(f.initialise(truth, Eigen::Vector3d(0.01, 0.01, 0.01).asDiagonal()));
  Pose2 odom = odomOf(truth);
  for (int k = 0; k < 70; ++k) {
    PlanarScan scan = scanAt(room.truth, truth);
    if (k >= 40) {
      for (std::size_t j = 0; j < scan.range.size(); j += 3) scan.range[j] = 0.3;
    }
    const UpdateResult r = f.update(odom, scan);
    if (k >= 40) each(k - 40, r, f, truth);
    truth = truth.compose(kStep);
    odom = odom.compose(kStep);
  }
}

}  // namespace

TEST(Mcl, GuessesWeighLittleWhileTheBeliefExplainsTheScan) {
  // The blocked beams lower w_fast below w_slow and guesses are injected; with scan-weighed
  // guesses on at any injection level (threshold 0), the belief still explains the scan far
  // better than the average candidate, so the guesses together weigh much less than the
  // prior odds p (mixture weighting).
  MclParams p = defaultParams();
  p.filter.recovery_reset_threshold = 0.0;
  int checked = 0;
  trackWithABlockedLaser(p, 22, [&](int k, const UpdateResult& r, const Mcl& f, const Pose2&) {
    if (r.injected == 0) return;
    const ParticleSet& set = f.particles();
    double guesses = 0.0;
    for (std::size_t i = set.size() - r.injected; i < set.size(); ++i) guesses += set.weight[i];
    EXPECT_LT(guesses, 0.5 * f.injectionProbability()) << "update " << k;
    ++checked;
  });
  EXPECT_GT(checked, 0) << "the blocked beams never lowered w_fast below w_slow";
}

// A third of the beams blocked all round the robot for 30 updates: the belief still explains
// the rest, beam skipping (weighed by the belief, not by the crowd of guesses) leaves the
// blocked beams out, and the estimate stays on the belief (fresh guesses are not part of it),
// so no guess near a wall takes the pose over. Several seeds: this failed for some before.
TEST(Mcl, APartlyBlockedLaserDoesNotHandThePoseToGuesses) {
  MclParams p = defaultParams();
  p.filter.recovery_reset_threshold = MclParams{}.filter.recovery_reset_threshold;
  ASSERT_GT(p.filter.recovery_reset_threshold, 0.0);
  for (std::uint64_t seed : {22u, 1u, 2u, 3u, 4u, 5u, 6u, 7u}) {
    int injected = 0;
    trackWithABlockedLaser(
        p, seed, [&](int k, const UpdateResult& r, const Mcl& f, const Pose2& t) {
          injected += r.injected > 0;
          EXPECT_LT(positionError(f.estimate(), t), 0.2) << "seed " << seed << " update " << k;
          EXPECT_TRUE(f.estimate().converged) << "seed " << seed << " update " << k;
        });
    EXPECT_GT(injected, 0) << "seed " << seed << ": the occlusion never set recovery going";
  }
}
