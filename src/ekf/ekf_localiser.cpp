#include "whereami/ekf/ekf_localiser.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace whereami::ekf {

using geometry::normalizeAngle;
using geometry::Pose2;

void validate(const EkfLocaliserParams& p) {
  validate(p.filter);
  validate(p.match_map);
  validate(p.matcher);
  validate(p.detector);
  validate(p.health);
  if (!(p.laser_update_interval >= 0.0) || !std::isfinite(p.laser_update_interval)) {
    throw std::invalid_argument("laser_update_interval must be finite and >= 0");
  }
  if (!(p.landmark_range_stddev > 0.0) || !std::isfinite(p.landmark_range_stddev)) {
    throw std::invalid_argument("landmark_range_stddev must be finite and > 0");
  }
  if (!(p.landmark_range_tolerance > 1.0) || !std::isfinite(p.landmark_range_tolerance)) {
    throw std::invalid_argument("landmark_range_tolerance must be finite and > 1");
  }
}

EkfLocaliser::EkfLocaliser(const EkfLocaliserParams& params)
    : params_((validate(params), params)),
      ekf_(params.filter),
      health_(params.health),
      last_nis_(std::numeric_limits<double>::quiet_NaN()) {}

void EkfLocaliser::setParams(const EkfLocaliserParams& params) {
  validate(params);
  const bool new_map_params =
      params.match_map.coarse_score_sigma != params_.match_map.coarse_score_sigma ||
      params.match_map.pyramid_levels != params_.match_map.pyramid_levels;
  std::unique_ptr<ScanMatchMap> rebuilt;
  if (new_map_params && grid_) rebuilt = std::make_unique<ScanMatchMap>(*grid_, params.match_map);
  ekf_.setParams(params.filter);
  health_ = FilterHealth(params.health);
  if (rebuilt) map_ = std::move(rebuilt);
  params_ = params;
}

void EkfLocaliser::setMap(const map::OccupancyGrid& grid) {
  if (grid.width() <= 0 || grid.height() <= 0) throw std::invalid_argument("the map is empty");
  auto built = std::make_unique<ScanMatchMap>(grid, params_.match_map);
  grid_ = std::make_unique<map::OccupancyGrid>(grid);
  map_ = std::move(built);
}

bool EkfLocaliser::initialise(const Pose2& base_in_map, const Eigen::Matrix3d& covariance,
                              std::string* why) {
  try {
    ekf_.reset(base_in_map, covariance);
  } catch (const std::invalid_argument& e) {
    if (why) *why = e.what();
    return false;
  }
  health_.reset();
  have_laser_time_ = false;
  // The pose is where the robot is now: the next odometry pose is the new reference, or the
  // motion since the last one would be applied on top of it.
  have_odom_ = false;
  return true;
}

void EkfLocaliser::resetOdometry() {
  have_odom_ = false;
  have_laser_time_ = false;
  clock_ = -std::numeric_limits<double>::infinity();
  health_.reset();
}

bool EkfLocaliser::predict(const Pose2& base_in_odom, double time) {
  if (!ekf_.initialised() || !std::isfinite(time) || !std::isfinite(base_in_odom.x) ||
      !std::isfinite(base_in_odom.y) || !std::isfinite(base_in_odom.yaw)) {
    return false;
  }
  if (!have_odom_) {
    have_odom_ = true;
    last_odom_ = base_in_odom;
    last_time_ = time;
    return true;
  }
  // A slightly older input moves the mean back along the odometry exactly; its negative
  // interval adds no time-based noise, but the odometry noise of the step back and forth is
  // counted twice (conservative).
  const double dt = std::max(0.0, time - last_time_);
  if (!ekf_.predict(last_odom_, base_in_odom, dt)) return false;
  last_odom_ = base_in_odom;
  last_time_ = std::max(last_time_, time);
  return true;
}

void EkfLocaliser::record(double time, const UpdateResult& r, std::size_t* accepted,
                          std::size_t* gated, std::size_t* failed) {
  if (r.status == UpdateStatus::kAccepted) ++*accepted;
  if (r.status == UpdateStatus::kGated) ++*gated;
  if (r.status == UpdateStatus::kFailed) ++*failed;
  if (r.status != UpdateStatus::kFailed) last_nis_ = r.nis;
  // The monitor's clock only runs forward: a scan or image stamped a little behind the
  // odometry is not a jump back in time (those come through resetOdometry).
  clock_ = std::max(clock_, time);
  health_.report(clock_, r);
}

HealthState EkfLocaliser::tick(double time) {
  clock_ = std::max(clock_, time);
  return health_.tick(clock_);
}

LaserUpdate EkfLocaliser::updateLaser(const Pose2& base_in_odom, double time,
                                      const std::vector<Eigen::Vector2d>& points_in_base,
                                      const Eigen::Vector2d& laser_origin_in_base) {
  LaserUpdate out;
  // The odometry moves the estimate whether or not the scan is then used.
  if (!predict(base_in_odom, time) || !map_ || !params_.use_laser) return out;
  if (have_laser_time_ && time >= last_laser_time_ &&
      time - last_laser_time_ < params_.laser_update_interval) {
    return out;
  }
  have_laser_time_ = true;
  last_laser_time_ = time;
  out.attempted = true;
  out.match = matchScan(*map_, points_in_base, ekf_.pose(), params_.matcher, laser_origin_in_base);
  if (!out.match.converged) {
    // A registration that did not converge is counted, never applied.
    out.update.status = UpdateStatus::kFailed;
    out.update.dof = 3;
    out.update.reason = "the scan registration did not converge";
  } else {
    out.update = ekf_.updatePose(out.match.base_in_map, out.match.covariance);
  }
  record(time, out.update, &counters_.laser_accepted, &counters_.laser_gated,
         &counters_.laser_failed);
  return out;
}

namespace {

/// The laser's range from `camera_in_base` to the axis of landmark `lm` seen at `detection`,
/// or nullopt. The bearing is the camera's; the laser sits elsewhere, so the ray is first
/// placed at the distance the post's width implies and re-expressed from the laser's origin.
std::optional<double> rangeToAxis(const LandmarkDetection& detection, const Landmark& lm,
                                  const Pose2& camera_in_base, const LaserRanges& laser,
                                  double tolerance) {
  if (!laser.ranges || laser.ranges->empty() || laser.angle_increment == 0.0) return std::nullopt;
  const double from_width = distanceFromWidth(lm.radius, detection.angular_width);
  if (!std::isfinite(from_width) || from_width <= 0.0) return std::nullopt;
  // Everything below in the base frame at the scan's time: the robot may have moved between
  // the scan and the image.
  const Pose2 camera = laser.image_base_in_scan_base.compose(camera_in_base);
  const double ray = camera.yaw + detection.bearing;
  const double px = camera.x + from_width * std::cos(ray);
  const double py = camera.y + from_width * std::sin(ray);
  const Pose2& l = laser.laser_in_base;
  const double bearing_in_laser = normalizeAngle(std::atan2(py - l.y, px - l.x) - l.yaw);
  // Stay inside the post's silhouette as the laser sees it: a quarter of its angular width.
  const double laser_distance = std::hypot(px - l.x, py - l.y);
  const double half_width = laser_distance > lm.radius ? std::asin(lm.radius / laser_distance)
                                                       : detection.angular_width / 2.0;
  const double window = std::max(0.5 * half_width, 0.5 * std::fabs(laser.angle_increment));
  std::optional<double> surface;
  try {
    surface = rangeAlongBearing(*laser.ranges, laser.angle_min, laser.angle_increment,
                                laser.range_min, laser.range_max, bearing_in_laser, window);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
  if (!surface) return std::nullopt;
  // The axis lies one radius beyond the surface along the laser's ray; range from the camera.
  const double ray_l = l.yaw + bearing_in_laser;
  const double ax = l.x + (*surface + lm.radius) * std::cos(ray_l);
  const double ay = l.y + (*surface + lm.radius) * std::sin(ray_l);
  const double range = std::hypot(ax - camera.x, ay - camera.y);
  if (range > tolerance * from_width || range * tolerance < from_width) return std::nullopt;
  return range;
}

}  // namespace

std::vector<LandmarkUpdate> EkfLocaliser::updateLandmarks(
    const Pose2& base_in_odom, double time, const std::vector<LandmarkDetection>& detections,
    const Pose2& camera_in_base, const std::optional<LaserRanges>& laser) {
  std::vector<LandmarkUpdate> out;
  if (!predict(base_in_odom, time) || !params_.use_landmarks) return out;
  for (const LandmarkDetection& d : detections) {
    if (d.landmark >= landmarks_.size()) continue;
    const Landmark& lm = landmarks_[d.landmark];
    const Eigen::Vector2d at(lm.x, lm.y);
    LandmarkUpdate u;
    u.detection = d;
    std::optional<double> range;
    if (laser) range = rangeToAxis(d, lm, camera_in_base, *laser, params_.landmark_range_tolerance);
    const double bearing_var = d.bearing_stddev * d.bearing_stddev;
    if (range) {
      u.ranged = true;
      u.range = *range;
      Eigen::Matrix2d r = Eigen::Matrix2d::Zero();
      r(0, 0) = params_.landmark_range_stddev * params_.landmark_range_stddev;
      r(1, 1) = bearing_var;
      u.update = ekf_.updateRangeBearing(at, *range, d.bearing, r, camera_in_base);
    } else {
      u.update = ekf_.updateBearing(at, d.bearing, bearing_var, camera_in_base);
    }
    record(time, u.update, &counters_.landmark_accepted, &counters_.landmark_gated,
           &counters_.landmark_failed);
    out.push_back(u);
  }
  return out;
}

}  // namespace whereami::ekf
