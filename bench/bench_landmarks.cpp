// Google Benchmark: the camera-landmark side of the EKF (scripts/whereami bench), on 320 x 240
// frames of the arena rendered once, before timing, with the default intrinsics from a level
// camera 0.1 m above the floor (both shipped robots).
//  - Detect/<view>: detectLandmarks on one frame. two_posts_north: red and magenta (one close,
//    7,600 px); two_posts_south: blue and cyan; no_post: walls only (the early exit when no
//    pixel has a landmark's colour). The counter detections checks the view is what it says.
//  - ToRgb8Bgr8: converting a bgr8 frame of the same size (what the node does first).
//  - RangeAlongBearing: one lookup in a 360-beam scan, a 2 deg window.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "whereami/ekf/landmarks.hpp"
#include "whereami/sim/camera_renderer.hpp"
#include "whereami/sim/world.hpp"

namespace {

using namespace whereami;

struct Frame {
  sim::CameraIntrinsics intrinsics;
  std::vector<ekf::Landmark> landmarks;
  std::vector<uint8_t> rgb;
};

/// The arena seen from a level camera at (x, y, 0.1 m) with `yaw`, rendered once.
Frame arenaFrame(double x, double y, double yaw) {
  const sim::World world = sim::loadWorld(std::string(WHEREAMI_SOURCE_DIR) + "/worlds/arena.yaml");
  Frame f;
  f.landmarks = ekf::landmarksFromWorld(world);
  sim::CameraRenderer camera(f.intrinsics);
  camera.setScene(sim::buildScene(world));
  Eigen::Matrix3d optical_in_body;  // columns: optical x, y, z in the body frame
  optical_in_body << 0, 0, 1,       //
      -1, 0, 0,                     //
      0, -1, 0;
  Eigen::Isometry3d optical_in_map = Eigen::Isometry3d::Identity();
  optical_in_map.translation() = Eigen::Vector3d(x, y, 0.1);
  optical_in_map.linear() =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * optical_in_body;
  camera.render(optical_in_map, &f.rgb);
  return f;
}

void Detect(benchmark::State& state, double x, double y, double yaw_deg) {
  const Frame f = arenaFrame(x, y, yaw_deg * M_PI / 180.0);
  const sim::CameraIntrinsics& k = f.intrinsics;
  const ekf::PinholeIntrinsics pinhole{k.fx, k.fy, k.cx, k.cy};
  std::size_t found = 0;
  for (auto _ : state) {
    const auto d =
        ekf::detectLandmarks(f.rgb.data(), k.width, k.height, 3 * k.width, pinhole, f.landmarks);
    found = d.size();
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["detections"] = static_cast<double>(found);
}
BENCHMARK_CAPTURE(Detect, two_posts_north, -1.5, 3.3, 150.0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Detect, two_posts_south, 0.0, -2.5, 330.0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(Detect, no_post, 0.0, 0.0, 90.0)->Unit(benchmark::kMicrosecond);

void ToRgb8Bgr8(benchmark::State& state) {
  const Frame f = arenaFrame(-1.5, 3.3, 150.0 * M_PI / 180.0);
  const int w = f.intrinsics.width, h = f.intrinsics.height;
  std::vector<uint8_t> rgb;
  std::string error;
  for (auto _ : state) {
    const bool ok = ekf::toRgb8("bgr8", f.rgb.data(), f.rgb.size(), w, h, 3 * w, &rgb, &error);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(rgb.data());
  }
}
BENCHMARK(ToRgb8Bgr8)->Unit(benchmark::kMicrosecond);

void RangeAlongBearing(benchmark::State& state) {
  std::vector<float> ranges(360);
  for (std::size_t i = 0; i < ranges.size(); ++i) ranges[i] = 2.0f + 0.01f * (i % 37);
  const double increment = M_PI / 359;
  double bearing = -1.0;
  for (auto _ : state) {
    const auto r =
        ekf::rangeAlongBearing(ranges, -M_PI / 2, increment, 0.1, 30.0, bearing, M_PI / 180);
    benchmark::DoNotOptimize(r);
    bearing = bearing > 1.0 ? -1.0 : bearing + 0.01;
  }
}
BENCHMARK(RangeAlongBearing)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
