// Differential-drive wheels and wheel odometry.
//  * DiffDrive: cmd_vel -> wheel speed targets (inverse kinematics), clamped to the wheels'
//    speed limit keeping the commanded curvature, reached under an angular-acceleration limit
//    (itself bounded by the motors' torque limit).
//  * WheelOdometry: integrates encoder increments with systematic errors (wrong wheel radii,
//    wrong separation) and random slip whose variance grows with the wheel's rotation
//    (Probabilistic Robotics ch. 5: odometry error grows with distance travelled).
#pragma once

#include <Eigen/Core>
#include <random>

#include "whereami/geometry/pose2.hpp"

namespace whereami::sim {

struct DiffDriveParams {
  double wheel_radius = 0.1;       ///< m
  double wheel_separation = 0.26;  ///< m
  double max_wheel_speed = 20.0;   ///< rad/s
  double max_wheel_accel = 10.0;   ///< rad/s^2
};

class DiffDrive {
 public:
  explicit DiffDrive(const DiffDriveParams& params) : p_(params) {}

  /// Command body speed `v` (m/s) and yaw rate `w` (rad/s). Non-finite values are rejected
  /// (returns false, the previous target stays). Wheel targets beyond the speed limit are
  /// scaled down together, so the path's curvature is kept.
  bool setCommand(double v, double w);
  /// True when the last accepted command had to be scaled down to the wheel speed limit.
  bool lastCommandClamped() const { return clamped_; }
  void stop() { target_left_ = target_right_ = 0.0; }
  void reset() {
    stop();
    left_ = right_ = 0.0;
  }

  /// Move the wheel speeds towards their targets for `dt` seconds.
  void step(double dt);

  double leftSpeed() const { return left_; }    ///< rad/s
  double rightSpeed() const { return right_; }  ///< rad/s
  /// Body speed (m/s) and yaw rate (rad/s) of rolling without slip at the current wheel speeds.
  double bodySpeed() const { return p_.wheel_radius * (left_ + right_) / 2.0; }
  double bodyYawRate() const { return p_.wheel_radius * (right_ - left_) / p_.wheel_separation; }
  const DiffDriveParams& params() const { return p_; }

 private:
  DiffDriveParams p_;
  double target_left_ = 0.0, target_right_ = 0.0;
  double left_ = 0.0, right_ = 0.0;
  bool clamped_ = false;
};

struct OdometryErrors {
  /// Relative error of the radius the odometry assumes for each wheel (0.01: 1 % too large).
  double left_radius_error = 0.0;
  double right_radius_error = 0.0;
  /// Relative error of the wheel separation the odometry assumes.
  double separation_error = 0.0;
  /// Random slip: each encoder increment dphi gets Gaussian noise of variance
  /// slip_stddev^2 * |dphi| (slip_stddev in rad^0.5), independent of the step size.
  double slip_stddev = 0.0;
  /// Bursts of wheel slip (a wheel spinning on a wet patch, a cable, a door sill), which no
  /// covariance accounts for: they start at this rate (1/s of driving time, a Poisson process),
  /// last slip_burst_duration seconds, and meanwhile one wheel, drawn at random, reads
  /// (1 + slip_burst_gain) times the rotation it really made. 0: none.
  double slip_burst_rate = 0.0;
  double slip_burst_duration = 0.5;  ///< s
  double slip_burst_gain = 0.3;
};

/// Throws std::invalid_argument naming the offending field.
void validate(const OdometryErrors& errors);

class WheelOdometry {
 public:
  WheelOdometry(const DiffDriveParams& nominal, const OdometryErrors& errors)
      : nominal_(nominal), errors_(errors) {}

  /// Integrate true wheel rotations `dphi_left`, `dphi_right` (rad) over `dt` seconds.
  void update(double dphi_left, double dphi_right, double dt, std::mt19937_64& rng);
  /// Whether a slip burst is on (for tests).
  bool inSlipBurst() const { return burst_left_ > 0.0; }
  void reset(const geometry::Pose2& pose = {});

  const geometry::Pose2& pose() const { return pose_; }
  double speed() const { return v_; }    ///< m/s, from the last update
  double yawRate() const { return w_; }  ///< rad/s, from the last update

  /// Covariance of pose() (x, y, yaw) due to the random slip, propagated through every
  /// update (first order); zero after reset(). The systematic errors are biases, not in it.
  const Eigen::Matrix3d& poseCovariance() const { return pose_cov_; }
  /// Variances of speed() and yawRate() due to the slip of the last update.
  double speedVariance() const { return v_var_; }
  double yawRateVariance() const { return w_var_; }

 private:
  DiffDriveParams nominal_;
  OdometryErrors errors_;
  geometry::Pose2 pose_;
  double v_ = 0.0, w_ = 0.0;
  Eigen::Matrix3d pose_cov_ = Eigen::Matrix3d::Zero();
  double v_var_ = 0.0, w_var_ = 0.0;
  double burst_left_ = 0.0;  ///< s of the current slip burst still to come
  bool burst_on_left_ = false;
};

/// Advance `pose` by body displacement `ds` (m) and rotation `dtheta` (rad) with the
/// mid-point heading, the same rule the physics uses for the body.
geometry::Pose2 integrateMidpoint(const geometry::Pose2& pose, double ds, double dtheta);

}  // namespace whereami::sim
