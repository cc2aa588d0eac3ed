// Google Benchmark: the navigation core's hot paths (scripts/whereami bench), with the issue's
// targets:
//  - AStar/400: A* across a 400 x 400 costmap (20 x 20 m at 0.05 m) with seeded boxes, corner
//    to corner, smoothing included (target <= 5 ms); AStar/1600: across 1600 x 1200 (target
//    <= 30 ms);
//  - Inflate/400: the whole 400 x 400 costmap inflated (target <= 5 ms);
//  - LayeredUpdate/arena: one update of an arena-sized global costmap (static, obstacle and
//    bumper layers, inflation), what the node does at update_frequency;
//  - DwaCycle: one DWA control cycle on a 5 x 5 m local costmap with a 2 m plan through it
//    (target <= 2 ms).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/dwa.hpp"
#include "whereami/nav/layers.hpp"

namespace {

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

const nav::Footprint kRobot = {{-0.2, -0.155}, {0.25, -0.155}, {0.25, 0.155}, {-0.2, 0.155}};

/// Border walls and `boxes` seeded boxes up to `side` cells, lethal (not inflated).
nav::Costmap walls(int w, int h, int boxes, int side, unsigned seed) {
  nav::Costmap c(w, h, 0.05, 0.0, 0.0);
  for (int x = 0; x < w; ++x) c.at(x, 0) = c.at(x, h - 1) = nav::kLethal;
  for (int y = 0; y < h; ++y) c.at(0, y) = c.at(w - 1, y) = nav::kLethal;
  std::mt19937 rng(seed);
  for (int b = 0; b < boxes; ++b) {
    const int bw = 4 + static_cast<int>(rng() % side), bh = 4 + static_cast<int>(rng() % side);
    const int x0 = 20 + static_cast<int>(rng() % (w - 40 - bw));
    const int y0 = 20 + static_cast<int>(rng() % (h - 40 - bh));
    for (int y = y0; y < y0 + bh; ++y) {
      for (int x = x0; x < x0 + bw; ++x) c.at(x, y) = nav::kLethal;
    }
  }
  return c;
}

void AStar(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = w == 400 ? 400 : 1200;
  nav::Costmap c = walls(w, h, w == 400 ? 12 : 300, w == 400 ? 40 : 60, 1);
  nav::inflate(c, nav::inscribedRadius(kRobot), {0.3, 10.0});
  nav::AStarPlanner astar;
  const Pose2 start{0.6, 0.6, 0.0}, goal{w * 0.05 - 0.6, h * 0.05 - 0.6, 0.0};
  double length = 0.0, cost = 0.0;
  for (auto _ : state) {
    const auto r = astar.plan(c, kRobot, start, goal);
    if (!r.ok) state.SkipWithError(r.reason.c_str());
    length = nav::pathLength(r.path);
    cost = r.cost;
    benchmark::DoNotOptimize(r.cost);
  }
  state.counters["length_m"] = length;
  state.counters["cost"] = cost;  // the search's, before smoothing: the same for any optimal one
}
BENCHMARK(AStar)->Arg(400)->Arg(1600)->Unit(benchmark::kMillisecond);

void Inflate(benchmark::State& state) {
  const nav::Costmap base = walls(400, 400, 12, 40, 1);
  for (auto _ : state) {
    nav::Costmap c = base;
    nav::inflate(c, nav::inscribedRadius(kRobot), {0.3, 10.0});
    benchmark::DoNotOptimize(c.cells().data());
  }
}
BENCHMARK(Inflate)->Unit(benchmark::kMillisecond);

void LayeredUpdate(benchmark::State& state) {
  // The arena's size (260 x 200 cells), its walls as a map.
  whereami::map::OccupancyGrid map(260, 200, 0.05, {-6.5, -5.0, 0.0}, 0);
  const nav::Costmap w = walls(260, 200, 8, 30, 2);
  for (std::size_t i = 0; i < w.cells().size(); ++i) {
    if (w.cells()[i] == nav::kLethal) map.data()[i] = 100;
  }
  nav::LayeredCostmap lc(nav::Costmap(260, 200, 0.05, -6.5, -5.0), {0.3, 10.0}, kRobot, false);
  lc.addLayer(std::make_unique<nav::StaticLayer>(map, true));
  lc.addLayer(std::make_unique<nav::ObstacleLayer>(nav::ObstacleParams{}));
  lc.addLayer(std::make_unique<nav::BumperLayer>(nav::BumperParams{}));
  double t = 0.0;
  for (auto _ : state) {
    lc.update(t += 0.05);
    benchmark::DoNotOptimize(lc.costmap().cells().data());
  }
}
BENCHMARK(LayeredUpdate)->Unit(benchmark::kMillisecond);

void DwaCycle(benchmark::State& state) {
  // 5 x 5 m local window, a wall 1.5 m ahead-left, a 2 m plan curving past it.
  nav::Costmap c(100, 100, 0.05, -2.5, -2.5);
  for (int y = 60; y < 100; ++y) c.at(70, y) = nav::kLethal;
  nav::inflate(c, nav::inscribedRadius(kRobot), {0.3, 10.0});
  nav::Path path;
  for (int i = 0; i <= 40; ++i) path.push_back({0.05 * i, -0.01 * i * i * 0.05, 0.0});
  nav::setHeadings(&path, 0.0);
  nav::DwaController dwa({});
  nav::ControlInput in;
  in.costmap = &c;
  in.footprint = kRobot;
  in.pose = {0.0, 0.0, 0.0};
  in.velocity = {0.4, 0.0};
  in.path = path;
  in.goal = path.back();
  for (auto _ : state) {
    const auto r = dwa.computeVelocity(in);
    if (!r.ok) state.SkipWithError(r.reason.c_str());
    benchmark::DoNotOptimize(r.cmd);
  }
}
BENCHMARK(DwaCycle)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
