// The EKF localiser: the pose filter (pose_ekf.hpp) fed by its own measurements — the laser
// registered against the map (scan_matcher.hpp) and coloured landmarks seen by the camera
// (landmarks.hpp) with their range from the laser — and watched by a tracking / lost monitor
// (filter_health.hpp). ROS-free; the ekf node moves messages in and out of it.
//
// Time order. Every input carries the robot's odometry pose at its own time (base_in_odom)
// and its time. The filter is first moved by the odometry increment since the last input,
// then corrected. The increment is exact in either direction, so an input slightly older than
// the last (a camera frame behind a scan) costs no accuracy in the mean; only the process
// noise of a negative interval is not taken back.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "whereami/ekf/filter_health.hpp"
#include "whereami/ekf/kalman.hpp"
#include "whereami/ekf/landmarks.hpp"
#include "whereami/ekf/pose_ekf.hpp"
#include "whereami/ekf/scan_matcher.hpp"
#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"

namespace whereami::ekf {

struct EkfLocaliserParams {
  PoseEkfParams filter;
  ScanMatchMapParams match_map;
  ScanMatchParams matcher;
  LandmarkDetectorParams detector;
  FilterHealthParams health;
  /// Correct with the laser registered against the map.
  bool use_laser = true;
  /// Correct with the camera's landmarks.
  bool use_landmarks = true;
  /// Least time between two laser registrations [s]; 0: every scan.
  double laser_update_interval = 0.0;
  /// Standard deviation of a landmark's range taken from the laser [m].
  double landmark_range_stddev = 0.05;
  /// A laser range to a landmark is used only within this factor of the distance its width
  /// in the image implies (else something nearer stands in the way): range-bearing then,
  /// bearing only otherwise [ratio, > 1].
  double landmark_range_tolerance = 1.6;
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const EkfLocaliserParams& params);

/// One laser scan as the landmark range lookup needs it: the raw ranges of a laser at
/// `laser_in_base`, beam i at angle_min + i * angle_increment in the laser's (planar) frame.
/// For a laser mounted upside down, pass the mirrored angles (-angle_min, -angle_increment).
struct LaserRanges {
  const std::vector<float>* ranges = nullptr;
  double angle_min = 0.0;        ///< rad
  double angle_increment = 0.0;  ///< rad
  double range_min = 0.0;        ///< m
  double range_max = 0.0;        ///< m
  geometry::Pose2 laser_in_base;
  /// The base at the image's time in the base frame at the scan's time (odometry between
  /// them); identity when both were taken at once.
  geometry::Pose2 image_base_in_scan_base;
};

struct LaserUpdate {
  bool attempted = false;  ///< false: no map, not initialised, laser off or too soon
  ScanMatchResult match;
  UpdateResult update;  ///< kFailed when the registration did not converge (never applied)
};

struct LandmarkUpdate {
  LandmarkDetection detection;
  bool ranged = false;  ///< range-bearing (else bearing only)
  double range = 0.0;   ///< m, camera to the landmark's axis, when ranged
  UpdateResult update;
};

class EkfLocaliser {
 public:
  /// Throws std::invalid_argument for invalid params.
  explicit EkfLocaliser(const EkfLocaliserParams& params = {});

  /// Validated first; throws std::invalid_argument and keeps the old parameters on error.
  void setParams(const EkfLocaliserParams& params);
  const EkfLocaliserParams& params() const { return params_; }

  /// Use a new map (the state is kept). Throws std::invalid_argument for an empty map.
  void setMap(const map::OccupancyGrid& grid);
  bool hasMap() const { return map_ != nullptr; }
  void setLandmarks(std::vector<Landmark> landmarks) { landmarks_ = std::move(landmarks); }
  const std::vector<Landmark>& landmarks() const { return landmarks_; }

  /// Start at `base_in_map` with `covariance` (where the robot is now: the next odometry pose
  /// becomes the reference); false (with the reason) and unchanged when either is not usable
  /// (not finite, not symmetric positive definite).
  bool initialise(const geometry::Pose2& base_in_map, const Eigen::Matrix3d& covariance,
                  std::string* why = nullptr);
  bool initialised() const { return ekf_.initialised(); }
  /// Forget the odometry reference and the monitor's history (time jumped back).
  void resetOdometry();

  /// Move the estimate to the robot's odometry pose `base_in_odom` at `time` [s]. The first
  /// call only takes the reference. False when not initialised or the input is not finite.
  bool predict(const geometry::Pose2& base_in_odom, double time);

  /// Predict to the scan's odometry pose, register the scan's points (base frame) against the
  /// map from the prediction, and correct with the result.
  LaserUpdate updateLaser(const geometry::Pose2& base_in_odom, double time,
                          const std::vector<Eigen::Vector2d>& points_in_base,
                          const Eigen::Vector2d& laser_origin_in_base);

  /// Predict to the image's odometry pose, then correct with each detection: range-bearing
  /// when `laser` gives a range along it, bearing only otherwise.
  std::vector<LandmarkUpdate> updateLandmarks(const geometry::Pose2& base_in_odom, double time,
                                              const std::vector<LandmarkDetection>& detections,
                                              const geometry::Pose2& camera_in_base,
                                              const std::optional<LaserRanges>& laser);

  /// Advance the monitor's clock when no measurement came (rule (c) of filter_health.hpp).
  HealthState tick(double time);

  geometry::Pose2 pose() const { return ekf_.pose(); }
  Eigen::Matrix3d covariance() const { return ekf_.covariance(); }
  const FilterHealth& health() const { return health_; }
  bool tracking() const { return health_.tracking(); }
  /// NIS of the last accepted or gated update (NaN before the first).
  double lastNis() const { return last_nis_; }

  struct Counters {
    std::size_t laser_accepted = 0, laser_gated = 0, laser_failed = 0;
    std::size_t landmark_accepted = 0, landmark_gated = 0, landmark_failed = 0;
  };
  const Counters& counters() const { return counters_; }

 private:
  void record(double time, const UpdateResult& r, std::size_t* accepted, std::size_t* gated,
              std::size_t* failed);

  EkfLocaliserParams params_;
  PoseEkf ekf_;
  FilterHealth health_;
  std::unique_ptr<ScanMatchMap> map_;
  std::unique_ptr<map::OccupancyGrid> grid_;  ///< kept to rebuild the match map on new params
  std::vector<Landmark> landmarks_;
  bool have_odom_ = false;
  geometry::Pose2 last_odom_;
  double last_time_ = 0.0;
  bool have_laser_time_ = false;
  double last_laser_time_ = 0.0;
  double last_nis_;
  double clock_ = -std::numeric_limits<double>::infinity();  ///< the monitor's, monotonic
  Counters counters_;
};

}  // namespace whereami::ekf
