// Google Benchmark: the world simulator's hot paths (scripts/whereami bench).
//  - WorldRealTime: the whole simulation loop, every sensor at its default rate (laser
//    10 Hz x 360 beams, camera 10 Hz 320x240, odometry 50 Hz, physics 500 Hz); the counter
//    x_real_time is simulated seconds per wall second (target >= 20).
//  - LaserRay: ns per laser ray; CameraFrame: ms per rendered frame.
#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "whereami/sim/camera_renderer.hpp"
#include "whereami/sim/simulator.hpp"
#include "whereami/sim/world.hpp"

namespace {

using namespace whereami::sim;
using whereami::geometry::Pose2;

std::string source(const std::string& rel) { return std::string(WHEREAMI_SOURCE_DIR) + "/" + rel; }

RobotModel robot(const std::string& name) {
  std::ifstream f(source("urdf/" + name + ".urdf"));
  std::stringstream ss;
  ss << f.rdbuf();
  return parseRobotModel(ss.str(), name);
}

struct Fixture {
  explicit Fixture(const std::string& world_file)
      : world(loadWorld(source(world_file))), scene(buildScene(world)) {}
  World world;
  Scene scene;
};

void WorldRealTime(benchmark::State& state, const std::string& world_file,
                   const std::string& robot_name) {
  Fixture f(world_file);
  SimulatorParams p;
  p.odometry.slip_stddev = 0.01;
  Simulator sim(f.scene, robot(robot_name), p, f.world.spawn);
  CameraRenderer camera(CameraIntrinsics::fromFov(320, 240, 1.047));
  camera.setScene(f.scene);
  std::vector<float> ranges;
  std::vector<uint8_t> image;
  double simulated = 0.0;
  int k = 0;
  for (auto _ : state) {
    // One simulated second: turn on the spot slowly (stays clear of walls, sees everything).
    const double end = sim.time() + 1.0;
    while (sim.time() < end - 1e-9) {
      sim.command(0.0, (k++ / 5000) % 2 ? 0.4 : -0.4);
      const unsigned due = sim.step();
      if (due & Simulator::kLaser) sim.scan(&ranges);
      if (due & Simulator::kCamera) camera.render(sim.cameraInMap(), &image);
      if (due & Simulator::kOdom) benchmark::DoNotOptimize(sim.odometry().pose());
    }
    simulated += 1.0;
    benchmark::DoNotOptimize(ranges.data());
    benchmark::DoNotOptimize(image.data());
  }
  state.counters["x_real_time"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(WorldRealTime, arena_benchmark, "worlds/arena.yaml", "benchmark")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(WorldRealTime, arena_alternative, "worlds/arena.yaml", "alternative")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(WorldRealTime, office_benchmark, "worlds/office.yaml", "benchmark")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void LaserRay(benchmark::State& state, const std::string& world_file) {
  Fixture f(world_file);
  SimulatorParams p;
  Simulator sim(f.scene, robot("benchmark"), p, f.world.spawn);
  std::vector<float> ranges;
  for (auto _ : state) {
    sim.scan(&ranges);
    benchmark::DoNotOptimize(ranges.data());
  }
  state.SetItemsProcessed(state.iterations() * p.laser.beams);
  // seconds per ray, shown with an SI prefix (u = microseconds, n = nanoseconds)
  state.counters["per_ray"] = benchmark::Counter(
      p.laser.beams, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(LaserRay, arena, "worlds/arena.yaml")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(LaserRay, office, "worlds/office.yaml")->Unit(benchmark::kMicrosecond);

void CameraFrame(benchmark::State& state) {
  Fixture f("worlds/arena.yaml");
  CameraRenderer camera(CameraIntrinsics::fromFov(320, 240, 1.047));
  camera.setScene(f.scene);
  Eigen::Isometry3d pose = Eigen::Translation3d(0, 0, 0.1) *
                           Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()) *
                           Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX());
  std::vector<uint8_t> image;
  for (auto _ : state) {
    camera.render(pose, &image);
    benchmark::DoNotOptimize(image.data());
  }
}
BENCHMARK(CameraFrame)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
