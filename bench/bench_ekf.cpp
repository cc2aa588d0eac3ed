// Google Benchmark: the EKF core's hot paths (scripts/whereami bench). The filter runs at
// sensor rate (10-30 Hz), so these are microseconds against a budget of milliseconds; they are
// here to catch a regression (an accidental allocation storm, a dense inverse) rather than to
// meet a target.
//  - Predict: one odometry prediction (decomposition, G, V, M, F P F^T + Q).
//  - PredictPoseUpdate: the laser path, one prediction and one gated Joseph-form pose update.
//  - PredictRangeBearingUpdate: the camera path, one prediction and one range-bearing update
//    from an offset sensor; PredictBearingUpdate the same in bearing only.
//  - ChiSquareQuantile/<dof>: one gate threshold (computed once per parameter change, and per
//    report by FilterHealth for the window's summed dof, cached while it does not change).
//  - FilterHealthReport: one report to the tracking / lost monitor with a full 2 s window.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cmath>

#include "whereami/ekf/filter_health.hpp"
#include "whereami/ekf/kalman.hpp"
#include "whereami/ekf/pose_ekf.hpp"
#include "whereami/geometry/pose2.hpp"
#include "whereami/mcl/random.hpp"

namespace {

using namespace whereami::ekf;
using whereami::geometry::Pose2;

const Pose2 kSensor{0.2, 0.0, 0.0};
const Eigen::Vector2d kLandmark(4.0, 2.0);

// The filter on a slow circle: each call moves the odometry by one 10 Hz step.
struct Drive {
  Drive() { ekf.reset({0.0, 0.0, 0.0}, Eigen::Vector3d(0.01, 0.01, 0.005).asDiagonal()); }
  void predict() {
    const Pose2 next = odom.compose({0.05, 0.0, 0.02});
    benchmark::DoNotOptimize(ekf.predict(odom, next, 0.1));
    odom = next;
  }
  PoseEkf ekf;
  Pose2 odom{1.0, 1.0, 0.3};
};

void Predict(benchmark::State& state) {
  Drive d;
  for (auto _ : state) d.predict();
}
BENCHMARK(Predict);

void PredictPoseUpdate(benchmark::State& state) {
  Drive d;
  const Eigen::Matrix3d cov = Eigen::Vector3d(0.02 * 0.02, 0.02 * 0.02, 0.01 * 0.01).asDiagonal();
  for (auto _ : state) {
    d.predict();
    const Pose2 p = d.ekf.pose();
    const UpdateResult r = d.ekf.updatePose({p.x + 0.01, p.y - 0.01, p.yaw + 0.005}, cov);
    benchmark::DoNotOptimize(r.nis);
  }
}
BENCHMARK(PredictPoseUpdate);

void PredictRangeBearingUpdate(benchmark::State& state) {
  Drive d;
  const Eigen::Matrix2d cov = Eigen::Vector2d(0.05 * 0.05, 0.02 * 0.02).asDiagonal();
  for (auto _ : state) {
    d.predict();
    const Eigen::Vector2d z = predictRangeBearing(d.ekf.mean(), kSensor, kLandmark);
    const UpdateResult r =
        d.ekf.updateRangeBearing(kLandmark, z(0) + 0.01, z(1) - 0.005, cov, kSensor);
    benchmark::DoNotOptimize(r.nis);
  }
}
BENCHMARK(PredictRangeBearingUpdate);

void PredictBearingUpdate(benchmark::State& state) {
  Drive d;
  for (auto _ : state) {
    d.predict();
    const double z = predictRangeBearing(d.ekf.mean(), kSensor, kLandmark)(1);
    const UpdateResult r = d.ekf.updateBearing(kLandmark, z + 0.005, 0.02 * 0.02, kSensor);
    benchmark::DoNotOptimize(r.nis);
  }
}
BENCHMARK(PredictBearingUpdate);

void ChiSquareQuantile(benchmark::State& state) {
  const int dof = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(chiSquareQuantile(0.99999, dof));
}
BENCHMARK(ChiSquareQuantile)->Arg(3)->Arg(60);

void FilterHealthReport(benchmark::State& state) {
  FilterHealth health;
  whereami::mcl::Rng rng(3);
  double t = 0.0;
  for (auto _ : state) {
    t += 0.1;
    const double g = whereami::mcl::gaussian(rng, 1.0);
    benchmark::DoNotOptimize(health.report(t, UpdateStatus::kAccepted, 3.0 * g * g, 3));
  }
}
BENCHMARK(FilterHealthReport);

}  // namespace

BENCHMARK_MAIN();
