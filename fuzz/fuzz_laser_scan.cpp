// libFuzzer: a laser scan and its mount as the localisers receive them (sensor_msgs/LaserScan
// and the base->laser transform, every field from the input, NaN and inf included), through
// ros_conv::checkScan, laserMountFrom, scanLimits and planarScanFrom, and the MCL's likelihood
// field weighing it, then the EKF's scan points and registration (ekf::scanToPoints,
// ekf::matchScan) from a guess in the input. A scan the check passes must give finite bearings
// and ranges within the limits, and a finite weight; one it refuses must say why; the
// registration must give a finite covariance, and a finite pose when it converges.
#include <sensor_msgs/LaserScan.h>

#include <cmath>
#include <cstring>

#include "whereami/ekf/scan_matcher.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/sensor_model.hpp"
#include "whereami/ros/laser_scan.hpp"

namespace {

struct Reader {
  const uint8_t* p;
  size_t n;
  template <typename T>
  T next() {
    T v{};
    if (n >= sizeof(T)) {
      std::memcpy(&v, p, sizeof(T));
      p += sizeof(T);
      n -= sizeof(T);
    }
    return v;
  }
};

// A 4 x 3 m room with one-cell walls, as the MCL and the EKF each see it.
whereami::map::OccupancyGrid roomGrid() {
  whereami::map::OccupancyGrid g(40, 30, 0.1, {}, whereami::map::OccupancyGrid::kFree);
  for (int x = 0; x < 40; ++x) g.at(x, 0) = g.at(x, 29) = whereami::map::OccupancyGrid::kOccupied;
  for (int y = 0; y < 30; ++y) g.at(0, y) = g.at(39, y) = whereami::map::OccupancyGrid::kOccupied;
  return g;
}

const whereami::mcl::LikelihoodMap& room() {
  static const whereami::mcl::LikelihoodMap map(roomGrid());
  return map;
}

const whereami::ekf::ScanMatchMap& matchRoom() {
  static const whereami::ekf::ScanMatchMap map(roomGrid());
  return map;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Reader r{data, size};
  geometry_msgs::Transform mount_tf;
  mount_tf.translation.x = r.next<double>();
  mount_tf.translation.y = r.next<double>();
  mount_tf.translation.z = r.next<double>();
  mount_tf.rotation.x = r.next<double>();
  mount_tf.rotation.y = r.next<double>();
  mount_tf.rotation.z = r.next<double>();
  mount_tf.rotation.w = r.next<double>();
  sensor_msgs::LaserScan scan;
  scan.angle_min = r.next<float>();
  scan.angle_max = r.next<float>();
  scan.angle_increment = r.next<float>();
  scan.time_increment = r.next<float>();
  scan.scan_time = r.next<float>();
  scan.range_min = r.next<float>();
  scan.range_max = r.next<float>();
  const double node_min = r.next<double>(), node_max = r.next<double>();
  const int max_beams = r.next<int8_t>();
  const bool intensities = r.next<uint8_t>() & 1;
  const double gx = r.next<double>(), gy = r.next<double>(), ga = r.next<double>();  // EKF guess
  while (r.n >= sizeof(float)) scan.ranges.push_back(r.next<float>());
  if (intensities) scan.intensities.assign(scan.ranges.size(), 1.0f);

  namespace conv = whereami::ros_conv;
  const std::string why = conv::checkScan(scan);
  if (!why.empty()) return 0;
  const conv::LaserMount mount = conv::laserMountFrom(mount_tf);
  const auto limits = conv::scanLimits(scan, node_min, node_max, max_beams);
  std::size_t dropped = 0;
  const whereami::mcl::PlanarScan planar = conv::planarScanFrom(scan, mount, limits, &dropped);
  if (planar.range.size() != planar.bearing.size()) __builtin_trap();
  if (!(std::isfinite(mount.x) && std::isfinite(mount.y) && std::isfinite(mount.yaw))) return 0;
  for (size_t i = 0; i < planar.range.size(); ++i) {
    if (!std::isfinite(planar.bearing[i]) || !std::isfinite(planar.range[i])) __builtin_trap();
    if (planar.range[i] < 0.0 || planar.range[i] > planar.range_max + 1e-6) __builtin_trap();
  }
  // Weighed by each model on three particles of a 4 x 3 m room, converged (beam skipping on).
  whereami::mcl::ParticleSet particles;
  particles.resize(3);
  const double px[3] = {2.0, 0.5, 3.9}, py[3] = {1.5, 0.5, 2.9}, pa[3] = {0.3, -2.0, 3.1};
  for (int i = 0; i < 3; ++i) {
    particles.x[i] = px[i];
    particles.y[i] = py[i];
    particles.yaw[i] = pa[i];
    particles.weight[i] = 1.0 / 3.0;
  }
  for (const auto type : {whereami::mcl::LaserModelType::kLikelihoodFieldProb,
                          whereami::mcl::LaserModelType::kLikelihoodField,
                          whereami::mcl::LaserModelType::kBeam}) {
    whereami::mcl::LaserModelParams model;
    model.type = type;
    const whereami::mcl::SensorModel sensor(model, &room());
    std::vector<double> likelihood, mean_pz;
    bool log_domain = false;
    sensor.evaluate(planar, particles, true, &likelihood, &log_domain, &mean_pz);
    if (likelihood.size() != 3) __builtin_trap();
    for (double l : likelihood) {
      if (std::isnan(l) || (!log_domain && l < 0.0)) __builtin_trap();
    }
  }
  // The EKF's registration of the same scan (ekf_node's path: the points, then the matcher on
  // the same room), from a guess in the input: every matcher status is an answer, but a
  // non-finite covariance or a converged pose that is not finite is a bug.
  if (!(std::isfinite(gx) && std::isfinite(gy) && std::isfinite(ga))) return 0;
  const auto ekf_limits = conv::scanLimits(scan, node_min, node_max, 0);
  if (!(ekf_limits.range_min < ekf_limits.range_max)) return 0;
  std::size_t skipped = 0;
  const auto points = whereami::ekf::scanToPoints(
      scan.ranges, mount.flipped ? -scan.angle_min : scan.angle_min,
      mount.flipped ? -scan.angle_increment : scan.angle_increment, ekf_limits.range_min,
      ekf_limits.range_max, whereami::geometry::Pose2{mount.x, mount.y, mount.yaw}, &skipped);
  for (const auto& p : points) {
    if (!p.allFinite()) __builtin_trap();
  }
  const whereami::ekf::ScanMatchResult m =
      whereami::ekf::matchScan(matchRoom(), points, whereami::geometry::Pose2{gx, gy, ga}, {},
                               Eigen::Vector2d(mount.x, mount.y));
  if (!m.covariance.allFinite()) __builtin_trap();
  if (m.converged && !(std::isfinite(m.base_in_map.x) && std::isfinite(m.base_in_map.y) &&
                       std::isfinite(m.base_in_map.yaw))) {
    __builtin_trap();
  }
  return 0;
}
