// Google Benchmark: the Monte Carlo localiser's hot paths (scripts/whereami bench), on the arena
// map (maps/arena.yaml) with a 60-beam scan (360 rays over 180 degrees cast from a free pose,
// subsampled by buildPlanarScan). Particles are spread either "local" (N(pose, 0.3 m, 0.3 rad),
// a tracking filter) or "global" (uniform over free space: cache-unfriendly lookups).
//  - LikelihoodField/<particles>/<global>: SensorModel::evaluate, likelihood_field; target
//    <= 0.5 ms at 5,000 particles x 60 beams on one core (100,000: <= 10 ms), and linear in
//    the particle count: the counter per_beam (seconds per particle-beam, e.g. "2n" = 2 ns)
//    must not grow at 100,000.
//  - LikelihoodFieldProb/...: the same for likelihood_field_prob (no beam skipping).
//  - SensorUpdateOffice/<model>/5000/<global>: the same on the office map, whose field is 4.5
//    times the arena's (the MCL node's profile on a recorded office run is docs/mcl.md's);
//    LikelihoodFieldProbSkip with beam skipping, as the node runs while it tracks.
//  - Beam/5000/<global>: the beam model (ray casts through the distance field), per_beam too.
//  - SystematicResample/<particles>, KldSampleCount/<particles>/<global>: resampling a set
//    weighted by the likelihood-field model (KLD max_particles = the set's size).
//  - DistanceField: LikelihoodMap construction (distance transforms, free-cell list) for a
//    synthetic 1600 x 1200 map at 0.05 m (border walls and seeded random boxes).
//  - SensorUpdateThreads/LikelihoodFieldProb/100000/<threads>: the same on a ThreadPool of 1
//    and 2 threads, wall time; target: 2 threads at least 1.8x faster than 1 on 2 cores.
//  - MotionSample/5000, ClusterEstimate/5000: the update's other parts.
//  - MclUpdate: one Mcl::update cycle (motion sampling, likelihood_field correction, KLD
//    resampling, clustered estimate) of a 5,000-particle set initialised around the pose (the
//    re-initialisation between cycles is not timed); particles_out is the resampled count.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "whereami/map/map_loader.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/clustering.hpp"
#include "whereami/mcl/kld.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/mcl.hpp"
#include "whereami/mcl/motion_model.hpp"
#include "whereami/mcl/particle_set.hpp"
#include "whereami/mcl/random.hpp"
#include "whereami/mcl/resampling.hpp"
#include "whereami/mcl/sensor_model.hpp"
#include "whereami/util/thread_pool.hpp"

namespace {

using namespace whereami::mcl;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;

constexpr double kRangeMax = 12.0;  // m
constexpr int kRays = 360;          // over 180 degrees
constexpr int kMaxBeams = 60;

std::string source(const std::string& rel) { return std::string(WHEREAMI_SOURCE_DIR) + "/" + rel; }

// A map (the arena, or the office), its likelihood map, a free pose with clearance and the scan
// taken there; built once.
struct Arena {
  explicit Arena(const std::string& map_file)
      : grid(whereami::map::loadMap(source(map_file))), map(grid) {
    Rng rng(7);
    do {
      pose = map.sampleFreePose(rng);
    } while (map.obstacleDistanceAt(pose.x, pose.y) < 0.5f);
    const double angle_min = -M_PI / 2, increment = M_PI / (kRays - 1);
    std::vector<float> ranges(kRays);
    for (int i = 0; i < kRays; ++i) {
      ranges[i] = static_cast<float>(
          map.castRay(pose.x, pose.y, pose.yaw + angle_min + i * increment, kRangeMax));
    }
    ScanBuildParams sp;
    sp.range_max = kRangeMax;
    sp.max_beams = kMaxBeams;
    scan = buildPlanarScan(ranges, angle_min, increment, 0.0, 0.0, 0.0, false, sp);
  }
  OccupancyGrid grid;
  LikelihoodMap map;
  Pose2 pose;
  PlanarScan scan;
};

const Arena& arena() {
  static const Arena a("maps/arena.yaml");
  return a;
}

// The office (maps/office.yaml, 4.5 times the arena's cells): a building-sized map, whose
// likelihood field no longer fits the cache as the arena's does.
const Arena& office() {
  static const Arena a("maps/office.yaml");
  return a;
}

// `n` particles, uniformly weighted, around the scan's pose or over all free space.
ParticleSet spread(std::size_t n, bool global, std::uint64_t seed, const Arena& a = arena()) {
  Rng rng(seed);
  ParticleSet set;
  set.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Pose2 p =
        global ? a.map.sampleFreePose(rng)
               : Pose2{a.pose.x + gaussian(rng, 0.3), a.pose.y + gaussian(rng, 0.3),
                       whereami::geometry::normalizeAngle(a.pose.yaw + gaussian(rng, 0.3))};
    set.set(i, p, 0.0);
  }
  set.setUniformWeights();
  return set;
}

// The same set weighted by the likelihood-field model (as resampling sees it after a correction).
ParticleSet weighted(std::size_t n, bool global, std::uint64_t seed) {
  ParticleSet set = spread(n, global, seed);
  LaserModelParams lp;
  lp.type = LaserModelType::kLikelihoodField;
  SensorModel model(lp, &arena().map);
  std::vector<double> likelihood;
  bool log_domain = false;
  model.evaluate(arena().scan, set, false, &likelihood, &log_domain);
  for (std::size_t i = 0; i < n; ++i) set.weight[i] = likelihood[i];
  set.normalise();
  return set;
}

// skip: beam skipping on and the set converged, as the node runs while tracking (config/mcl.yaml:
// do_beamskip, beam_skip_distance 0.25 m), with the all-beam likelihood the filter asks for.
void SensorUpdateOn(benchmark::State& state, LaserModelType type, const Arena& a,
                    bool skip = false) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const bool global = state.range(1) != 0;
  const ParticleSet set = spread(n, global, 11, a);
  LaserModelParams lp;
  lp.type = type;
  lp.do_beamskip = skip;
  lp.beam_skip_distance = 0.25;
  SensorModel model(lp, &a.map);
  std::vector<double> likelihood, mean_pz, all_beams;
  std::vector<double>* all = skip ? &all_beams : nullptr;
  bool log_domain = false;
  model.evaluate(a.scan, set, skip, &likelihood, &log_domain, &mean_pz, all);  // the tables
  for (auto _ : state) {
    model.evaluate(a.scan, set, skip, &likelihood, &log_domain, &mean_pz, all);
    benchmark::DoNotOptimize(likelihood.data());
    benchmark::DoNotOptimize(mean_pz.data());
    benchmark::ClobberMemory();
  }
  const double beams = static_cast<double>(a.scan.range.size());
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
  state.counters["beams"] = beams;
  if (skip) state.counters["skipped"] = static_cast<double>(model.lastSkippedBeams());
  state.counters["per_beam"] = benchmark::Counter(
      static_cast<double>(n) * beams,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
void SensorUpdate(benchmark::State& state, LaserModelType type) {
  SensorUpdateOn(state, type, arena());
}
void SensorUpdateOffice(benchmark::State& state, LaserModelType type, bool skip) {
  SensorUpdateOn(state, type, office(), skip);
}

BENCHMARK_CAPTURE(SensorUpdate, LikelihoodField, LaserModelType::kLikelihoodField)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000, 100000}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(SensorUpdate, LikelihoodFieldProb, LaserModelType::kLikelihoodFieldProb)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000, 100000}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(SensorUpdate, Beam, LaserModelType::kBeam)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_CAPTURE(SensorUpdateOffice, LikelihoodField, LaserModelType::kLikelihoodField, false)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(SensorUpdateOffice, LikelihoodFieldProb, LaserModelType::kLikelihoodFieldProb,
                  false)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(SensorUpdateOffice, LikelihoodFieldProbSkip, LaserModelType::kLikelihoodFieldProb,
                  true)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000}, {0}})
    ->Unit(benchmark::kMicrosecond);

// The same on a thread pool: wall time (the workers' CPU is not the caller's), 1 and 2 threads.
void SensorUpdateThreads(benchmark::State& state, LaserModelType type) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const Arena& a = arena();
  const ParticleSet set = spread(n, false, 11);
  LaserModelParams lp;
  lp.type = type;
  SensorModel model(lp, &a.map);
  whereami::util::ThreadPool pool(threads);
  model.setThreadPool(&pool);
  std::vector<double> likelihood, mean_pz;
  bool log_domain = false;
  model.evaluate(a.scan, set, false, &likelihood, &log_domain, &mean_pz);
  for (auto _ : state) {
    model.evaluate(a.scan, set, false, &likelihood, &log_domain, &mean_pz);
    benchmark::DoNotOptimize(likelihood.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
}
BENCHMARK_CAPTURE(SensorUpdateThreads, LikelihoodFieldProb, LaserModelType::kLikelihoodFieldProb)
    ->ArgNames({"particles", "threads"})
    ->ArgsProduct({{100000}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

void SystematicResample(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const ParticleSet in = weighted(n, false, 13);
  ParticleSet out;
  Rng rng(17);
  for (auto _ : state) {
    systematicResample(in, n, rng, &out);
    benchmark::DoNotOptimize(out.x.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
}
BENCHMARK(SystematicResample)
    ->ArgName("particles")
    ->Arg(5000)
    ->Arg(100000)
    ->Unit(benchmark::kMicrosecond);

void KldSampleCount(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const bool global = state.range(1) != 0;
  const ParticleSet set = weighted(n, global, 19);
  KldParams kp;
  kp.max_particles = n;
  BinSet bins;
  Rng rng(23);
  std::size_t count = 0, occupied = 0;
  for (auto _ : state) {
    count = kldSampleCount(set, kp, rng, &bins, &occupied);
    benchmark::DoNotOptimize(count);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
  state.counters["count"] = static_cast<double>(count);
  state.counters["bins"] = static_cast<double>(occupied);
}
BENCHMARK(KldSampleCount)
    ->ArgNames({"particles", "global"})
    ->ArgsProduct({{5000, 100000}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);

// The parts of one update besides the sensor model, at 5,000 particles: sampling the motion
// model for a 0.2 m step (diff-corrected, the default), and clustering the set for the estimate.
void MotionSample(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const ParticleSet start = spread(n, false, 37);
  ParticleSet set = start;
  MotionModelParams mp;  // defaults
  Rng rng(41);
  const Pose2 from{0.0, 0.0, 0.0}, to{0.2, 0.01, 0.05};
  for (auto _ : state) {
    sampleMotion(mp, from, to, &set, rng);
    benchmark::DoNotOptimize(set.x.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
}
BENCHMARK(MotionSample)->ArgName("particles")->Arg(5000)->Unit(benchmark::kMicrosecond);

void ClusterEstimate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const ParticleSet set = weighted(n, false, 43);
  BinSet bins;
  std::size_t clusters = 0;
  for (auto _ : state) {
    const auto c = clusterParticles(set, KldParams{}.bins, &bins);
    clusters = c.size();
    benchmark::DoNotOptimize(c.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
  state.counters["clusters"] = static_cast<double>(clusters);
}
BENCHMARK(ClusterEstimate)->ArgName("particles")->Arg(5000)->Unit(benchmark::kMicrosecond);

// 1600 x 1200 cells of 0.05 m: free inside walls on the border, and seeded random boxes.
OccupancyGrid syntheticMap() {
  OccupancyGrid grid(1600, 1200, 0.05, Pose2{-40.0, -30.0, 0.0}, OccupancyGrid::kFree);
  const int w = grid.width(), h = grid.height();
  for (int cx = 0; cx < w; ++cx) grid.at(cx, 0) = grid.at(cx, h - 1) = OccupancyGrid::kOccupied;
  for (int cy = 0; cy < h; ++cy) grid.at(0, cy) = grid.at(w - 1, cy) = OccupancyGrid::kOccupied;
  Rng rng(29);
  std::uniform_int_distribution<int> side(4, 60), px(1, w - 2), py(1, h - 2);
  for (int b = 0; b < 300; ++b) {
    const int x0 = px(rng), y0 = py(rng);
    const int x1 = std::min(w - 1, x0 + side(rng)), y1 = std::min(h - 1, y0 + side(rng));
    for (int cy = y0; cy < y1; ++cy)
      for (int cx = x0; cx < x1; ++cx) grid.at(cx, cy) = OccupancyGrid::kOccupied;
  }
  return grid;
}

void DistanceField(benchmark::State& state) {
  const OccupancyGrid grid = syntheticMap();
  for (auto _ : state) {
    LikelihoodMap map(grid);
    benchmark::DoNotOptimize(map.obstacleDistances().data());
  }
  state.SetItemsProcessed(state.iterations() * grid.width() * grid.height());
}
BENCHMARK(DistanceField)->Unit(benchmark::kMillisecond);

void MclUpdate(benchmark::State& state) {
  const Arena& a = arena();
  MclParams params;  // defaults: likelihood_field, diff-corrected, KLD 100..5000
  params.filter.kld.max_particles = 5000;
  Mcl mcl(params, 31);
  mcl.setMap(a.grid);
  // The odometry moves 0.2 m forward (past update_min_d) and ends at the scan's pose.
  const Pose2 step{0.2, 0.0, 0.0};
  const Pose2 start = a.pose.compose(step.inverse());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  cov.diagonal() << 0.25 * 0.25, 0.25 * 0.25, 0.2 * 0.2;
  Pose2 odom;
  mcl.initialise(start, cov);
  mcl.update(odom, a.scan);  // the first update: sets the odometry reference
  std::size_t out = 0;
  for (auto _ : state) {
    state.PauseTiming();
    mcl.initialise(start, cov);  // 5,000 particles again; the odometry reference is kept
    odom = odom.compose(step);
    state.ResumeTiming();
    const UpdateResult r = mcl.update(odom, a.scan);
    benchmark::DoNotOptimize(r);
    out = mcl.particles().size();
  }
  state.SetItemsProcessed(state.iterations() * 5000);
  state.counters["particles_out"] = static_cast<double>(out);
}
BENCHMARK(MclUpdate)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
