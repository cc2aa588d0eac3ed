// Google Benchmark: laser scan-to-map registration for the EKF (ekf/scan_matcher.hpp) on the
// shipped maps (0.05 m cells). Scans are 360 beams over 180 degrees (the world's laser),
// ray cast from 64 seeded free poses with 1 cm range noise; each guess is off by up to 0.3 m
// and 0.2 rad. The iterations cycle through the 64 cases.
//  - Match/<map>: the whole matchScan (coarse branch and bound over +-0.5 m, +-0.35 rad, then
//    Levenberg-Marquardt, covariance, inlier checks) with the default parameters; target
//    <= 2 ms per scan on one core. Counters: converged (share of the cases), iterations
//    (Levenberg-Marquardt steps per match).
//  - Track/<map>: Levenberg-Marquardt alone (coarse_search false) from a guess 3 cm and
//    0.02 rad off, the tracking case.
//  - Lost/<map>: the whole matchScan from a guess 2 m from the truth (the robot is elsewhere),
//    where the coarse search prunes least; converged is the share wrongly accepted.
//  - BuildMap/<map>: ScanMatchMap construction (distance transforms, score pyramid), once per
//    map.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "whereami/ekf/scan_matcher.hpp"
#include "whereami/map/map_loader.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/random.hpp"

namespace {

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
using namespace whereami::ekf;
using whereami::mcl::LikelihoodMap;
using whereami::mcl::Rng;

constexpr int kBeams = 360;
constexpr double kRangeMax = 30.0;
constexpr int kCases = 64;
const Pose2 kLaserInBase{0.12, 0.0, 0.0};

std::string source(const std::string& rel) { return std::string(WHEREAMI_SOURCE_DIR) + "/" + rel; }

struct Case {
  Pose2 truth, guess, near_guess, far_guess;
  std::vector<Eigen::Vector2d> points;
};

struct Scene {
  explicit Scene(const std::string& name)
      : grid(whereami::map::loadMap(source("maps/" + name + ".yaml"))), world(grid), map(grid) {
    Rng rng(2024);
    const double angle_min = -M_PI / 2, increment = M_PI / (kBeams - 1);
    for (int k = 0; k < kCases; ++k) {
      Case c;
      do {
        c.truth = world.sampleFreePose(rng);
      } while (world.obstacleDistanceAt(c.truth.x, c.truth.y) < 0.3f);
      const Pose2 laser = c.truth.compose(kLaserInBase);
      std::vector<float> ranges(kBeams);
      for (int i = 0; i < kBeams; ++i) {
        const double r =
            world.castRay(laser.x, laser.y, laser.yaw + angle_min + i * increment, kRangeMax);
        ranges[i] = static_cast<float>(r >= kRangeMax ? r : r + whereami::mcl::gaussian(rng, 0.01));
      }
      c.points = scanToPoints(ranges, angle_min, increment, 0.1, kRangeMax, kLaserInBase);
      const double d = whereami::mcl::uniform(rng, 0.0, 0.3);
      const double a = whereami::mcl::uniform(rng, -M_PI, M_PI);
      c.guess = {c.truth.x + d * std::cos(a), c.truth.y + d * std::sin(a),
                 normalizeAngle(c.truth.yaw + whereami::mcl::uniform(rng, -0.2, 0.2))};
      c.near_guess = {c.truth.x + 0.03 * std::cos(a), c.truth.y + 0.03 * std::sin(a),
                      normalizeAngle(c.truth.yaw + 0.02)};
      do {
        const double b = whereami::mcl::uniform(rng, -M_PI, M_PI);
        c.far_guess = {c.truth.x + 2.0 * std::cos(b), c.truth.y + 2.0 * std::sin(b), c.truth.yaw};
      } while (!world.isFreeAt(c.far_guess.x, c.far_guess.y));
      cases.push_back(std::move(c));
    }
  }
  OccupancyGrid grid;
  LikelihoodMap world;
  ScanMatchMap map;
  std::vector<Case> cases;
};

const Scene& scene(const std::string& name) {
  static const Scene arena("arena"), office("office");
  return name == "arena" ? arena : office;
}

enum class Mode { kMatch, kTrack, kLost };

void run(benchmark::State& state, const std::string& name, Mode mode) {
  const Scene& s = scene(name);
  ScanMatchParams params;
  params.coarse_search = mode != Mode::kTrack;
  const Eigen::Vector2d origin(kLaserInBase.x, kLaserInBase.y);
  std::size_t k = 0, converged = 0, matches = 0;
  long iterations = 0;
  for (auto _ : state) {
    const Case& c = s.cases[k];
    const Pose2& guess = mode == Mode::kMatch   ? c.guess
                         : mode == Mode::kTrack ? c.near_guess
                                                : c.far_guess;
    const ScanMatchResult r = matchScan(s.map, c.points, guess, params, origin);
    benchmark::DoNotOptimize(r.base_in_map);
    converged += r.converged;
    iterations += r.iterations;
    ++matches;
    k = (k + 1) % s.cases.size();
  }
  state.counters["converged"] = static_cast<double>(converged) / static_cast<double>(matches);
  state.counters["iterations"] = static_cast<double>(iterations) / static_cast<double>(matches);
}

void Match(benchmark::State& state, const std::string& name) { run(state, name, Mode::kMatch); }
void Track(benchmark::State& state, const std::string& name) { run(state, name, Mode::kTrack); }
void Lost(benchmark::State& state, const std::string& name) { run(state, name, Mode::kLost); }

void BuildMap(benchmark::State& state, const std::string& name) {
  const OccupancyGrid& grid = scene(name).grid;
  for (auto _ : state) {
    ScanMatchMap map(grid);
    benchmark::DoNotOptimize(map.width());
  }
}

}  // namespace

BENCHMARK_CAPTURE(Match, arena, std::string("arena"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Match, office, std::string("office"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Track, arena, std::string("arena"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Track, office, std::string("office"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Lost, arena, std::string("arena"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Lost, office, std::string("office"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BuildMap, arena, std::string("arena"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BuildMap, office, std::string("office"))->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
