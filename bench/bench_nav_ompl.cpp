// Google Benchmark: the `ompl` global planner (scripts/whereami bench) on two synthetic,
// inflated costmaps at 0.05 m with the benchmark robot's 0.4 x 0.3 m footprint, from near one
// corner to near the opposite one (the straight line between them blocked, so OMPL samples):
//  - "small": 400 x 400 cells (20 x 20 m), border walls and 8 seeded boxes;
//  - "large": 1600 x 1200 cells (80 x 60 m), border walls and 300 seeded boxes (bench_mcl's
//    DistanceField map).
//  - Plan/<map>/<planner>: one plan() with the default 0.5 s budget; the sampling planners use
//    the budget whole (they refine until it ends, stopping at 80 % once they have a path so the
//    simplifier gets the rest), so the time is the budget, and what counts is `solved` (the
//    share of plans that found a path), `length_m` (mean length of those) and `vs_astar`
//    (that length over the A* planner's on the same query).
//  - PlanBudget/<budget_ms>: RRT* on the large map with other budgets, the same counters.
//  - PlanDubins: Dubins curves (turning radius 0.5 m) on the small map.
//  - PoseCheck/<map>: OmplPlanner::isValid (footprint outline and centre cell) at random poses.
//  - AStar/<map>: the default planner on the same query, for comparison.
// OMPL is seeded (seed 1) but stops on the clock: figures vary a little from run to run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/layers.hpp"
#include "whereami/nav/ompl_planner.hpp"

namespace {

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

nav::Footprint benchmarkRobot() { return {{-0.2, -0.15}, {0.2, -0.15}, {0.2, 0.15}, {-0.2, 0.15}}; }

struct Scene {
  nav::Costmap costmap;
  nav::Footprint footprint = benchmarkRobot();
  Pose2 start, goal;
  double astar_length = 0.0;
};

// The valid pose nearest (x, y), facing `yaw`, searching outwards cell by cell.
Pose2 freePoseNear(const nav::Costmap& c, const nav::Footprint& fp, double x, double y,
                   double yaw) {
  const nav::OmplPlanner check;
  for (int r = 0; r < 200; ++r) {
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        if (std::max(std::abs(dx), std::abs(dy)) != r) continue;
        const Pose2 p{x + dx * c.resolution(), y + dy * c.resolution(), yaw};
        if (check.isValid(c, fp, p)) return p;
      }
    }
  }
  return {x, y, yaw};
}

Scene makeScene(int width, int height, int boxes, int max_side, unsigned seed) {
  Scene s;
  s.costmap = nav::Costmap(width, height, 0.05, -width * 0.025, -height * 0.025);
  nav::Costmap& c = s.costmap;
  for (int x = 0; x < width; ++x) c.at(x, 0) = c.at(x, height - 1) = nav::kLethal;
  for (int y = 0; y < height; ++y) c.at(0, y) = c.at(width - 1, y) = nav::kLethal;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> side(4, max_side), px(1, width - 2), py(1, height - 2);
  auto box = [&](int x0, int y0, int x1, int y1) {
    for (int y = std::max(1, y0); y < std::min(height - 1, y1); ++y) {
      for (int x = std::max(1, x0); x < std::min(width - 1, x1); ++x) c.at(x, y) = nav::kLethal;
    }
  };
  // One across the middle, so the straight line is blocked.
  box(width / 2 - width / 16, height / 2 - height / 16, width / 2 + width / 16,
      height / 2 + height / 16);
  for (int b = 0; b < boxes; ++b) {
    const int x0 = px(rng), y0 = py(rng);
    box(x0, y0, x0 + side(rng), y0 + side(rng));
  }
  nav::inflate(c, nav::inscribedRadius(s.footprint), nav::InflationParams{0.3, 10.0});
  const double hx = c.sizeX() / 2, hy = c.sizeY() / 2;
  s.start = freePoseNear(c, s.footprint, -hx + 1.0, -hy + 1.0, 0.0);
  s.goal = freePoseNear(c, s.footprint, hx - 1.0, hy - 1.0, 0.0);
  const nav::PlanResult a = nav::AStarPlanner().plan(c, s.footprint, s.start, s.goal);
  s.astar_length = a.ok ? nav::pathLength(a.path) : 0.0;
  return s;
}

const Scene& scene(int which) {
  static const Scene small = makeScene(400, 400, 8, 60, 11);
  static const Scene large = makeScene(1600, 1200, 300, 60, 29);
  return which == 0 ? small : large;
}

const char* const kPlanners[] = {"rrtstar", "informed_rrtstar", "prmstar"};

void run(benchmark::State& state, const Scene& s, const nav::OmplParams& params) {
  nav::OmplPlanner planner(params);
  int plans = 0, solved = 0;
  double length = 0.0;
  for (auto _ : state) {
    const nav::PlanResult r = planner.plan(s.costmap, s.footprint, s.start, s.goal);
    ++plans;
    if (r.ok) {
      ++solved;
      length += r.cost;
    }
    benchmark::DoNotOptimize(r.path.data());
  }
  state.counters["solved"] = static_cast<double>(solved) / std::max(1, plans);
  state.counters["length_m"] = solved ? length / solved : 0.0;
  state.counters["vs_astar"] =
      solved && s.astar_length > 0.0 ? length / solved / s.astar_length : 0.0;
}

void Plan(benchmark::State& state) {
  nav::OmplParams p;
  p.planner = kPlanners[state.range(1)];
  state.SetLabel(std::string(state.range(0) ? "large/" : "small/") + p.planner);
  run(state, scene(static_cast<int>(state.range(0))), p);
}
BENCHMARK(Plan)
    ->ArgNames({"map", "planner"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}})
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

void PlanBudget(benchmark::State& state) {
  nav::OmplParams p;
  p.time_budget = state.range(0) / 1000.0;
  run(state, scene(1), p);
}
BENCHMARK(PlanBudget)
    ->ArgName("budget_ms")
    ->Arg(100)
    ->Arg(250)
    ->Arg(1000)
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

void PlanDubins(benchmark::State& state) {
  nav::OmplParams p;
  p.state_space = "dubins";
  p.turning_radius = 0.5;
  run(state, scene(0), p);
}
BENCHMARK(PlanDubins)->Iterations(5)->Unit(benchmark::kMillisecond);

void PoseCheck(benchmark::State& state) {
  const Scene& s = scene(static_cast<int>(state.range(0)));
  const nav::OmplPlanner planner;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(s.costmap.originX(),
                                            s.costmap.originX() + s.costmap.sizeX());
  std::uniform_real_distribution<double> uy(s.costmap.originY(),
                                            s.costmap.originY() + s.costmap.sizeY());
  std::uniform_real_distribution<double> uyaw(-M_PI, M_PI);
  std::vector<Pose2> poses(4096);
  for (auto& p : poses) p = {ux(rng), uy(rng), uyaw(rng)};
  std::size_t i = 0, valid = 0;
  for (auto _ : state) {
    valid += planner.isValid(s.costmap, s.footprint, poses[i++ & 4095]);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["valid_share"] = static_cast<double>(valid) / state.iterations();
}
BENCHMARK(PoseCheck)->ArgName("map")->Arg(0)->Arg(1)->Unit(benchmark::kNanosecond);

void AStar(benchmark::State& state) {
  const Scene& s = scene(static_cast<int>(state.range(0)));
  nav::AStarPlanner planner;
  double length = 0.0;
  for (auto _ : state) {
    const nav::PlanResult r = planner.plan(s.costmap, s.footprint, s.start, s.goal);
    length = r.ok ? nav::pathLength(r.path) : 0.0;
    benchmark::DoNotOptimize(r.path.data());
  }
  state.counters["length_m"] = length;
}
BENCHMARK(AStar)->ArgName("map")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
