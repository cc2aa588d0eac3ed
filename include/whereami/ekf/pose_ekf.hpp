// An extended Kalman filter on the planar pose of the base in the map (x, y, yaw): prediction
// from odometry increments with the MCL's diff-corrected noise model (Probabilistic Robotics,
// table 5.6 noise, linearised as in table 7.3: state Jacobian G, control Jacobian V), and
// corrections from a full pose measurement (the scan matcher's) and from known landmarks seen
// in range and bearing (table 7.2) or in bearing only, by a sensor mounted anywhere on the base.
// Updates go through the generic Joseph-form, gated step of kalman.hpp. No input can poison the
// state: a non-finite or inconsistent input is refused with a status and the state kept.
//
// The free functions below are the models and their analytic Jacobians, exposed so the tests can
// check each against numerical differentiation.
#pragma once

#include <Eigen/Core>

#include "whereami/ekf/kalman.hpp"
#include "whereami/geometry/pose2.hpp"
#include "whereami/mcl/motion_model.hpp"

namespace whereami::ekf {

struct PoseEkfParams {
  /// Odometry noise: the MCL's odom_alpha1..4 with the same meaning (variances; the type must
  /// be diff-corrected, the only model the EKF linearises).
  mcl::MotionModelParams motion;
  /// Position noise added to every prediction per second elapsed, on top of the odometry
  /// model, so the covariance cannot collapse while the robot stands still under a stream of
  /// measurements [m^2/s].
  double position_noise_density = 1e-4;
  /// Yaw noise added per second elapsed, for the same reason [rad^2/s].
  double yaw_noise_density = 1e-4;
  /// Fraction of consistent pose measurements the gate keeps (chi-square, 3 dof); 1: no gate.
  double pose_gate_probability = 0.999;
  /// The same for landmark measurements (2 dof range-bearing, 1 dof bearing-only).
  double landmark_gate_probability = 0.999;
  /// Landmarks predicted nearer the sensor than this are not used: the bearing's
  /// linearisation breaks down there [m].
  double min_landmark_distance = 0.1;
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const PoseEkfParams& params);

// --- Motion model. The state is (x, y, yaw) of the base in the map. ---

/// The mean's motion: the base moved by `delta`, the odometry increment expressed in the base
/// frame at its start (odom_from^-1 ⊕ odom_to). Exact for any increment, however small or
/// backwards.
Eigen::Vector3d moveByDelta(const Eigen::Vector3d& state, const geometry::Pose2& delta);
/// G = d moveByDelta / d state.
Eigen::Matrix3d motionStateJacobian(const Eigen::Vector3d& state, const geometry::Pose2& delta);
/// g(x, u) of table 5.6 without noise: turn rot1, drive trans, turn rot2.
Eigen::Vector3d moveByIncrement(const Eigen::Vector3d& state, const mcl::OdometryIncrement& u);
/// V = d g / d (rot1, trans, rot2).
Eigen::Matrix3d motionControlJacobian(const Eigen::Vector3d& state,
                                      const mcl::OdometryIncrement& u);
/// M = diag of the variances of rot1, trans and rot2 for increment `u` (mcl::decompose's),
/// exactly as the MCL's diff-corrected sampler draws them: rotations near pi count as their
/// distance from pi, so reversing is no noisier than driving forwards.
Eigen::Matrix3d controlNoise(const mcl::MotionModelParams& params, const mcl::OdometryIncrement& u);

// --- Measurement models. ---

/// The predicted range [m] and bearing [rad, wrapped, in the sensor's frame] of
/// `landmark_in_map` seen from a sensor at `sensor_in_base` on a base at `state`.
Eigen::Vector2d predictRangeBearing(const Eigen::Vector3d& state,
                                    const geometry::Pose2& sensor_in_base,
                                    const Eigen::Vector2d& landmark_in_map);
/// d (range, bearing) / d state.
Eigen::Matrix<double, 2, 3> rangeBearingJacobian(const Eigen::Vector3d& state,
                                                 const geometry::Pose2& sensor_in_base,
                                                 const Eigen::Vector2d& landmark_in_map);
/// d bearing / d state (the second row of rangeBearingJacobian).
Eigen::Matrix<double, 1, 3> bearingJacobian(const Eigen::Vector3d& state,
                                            const geometry::Pose2& sensor_in_base,
                                            const Eigen::Vector2d& landmark_in_map);
/// The pose measurement observes the state itself: H = I.
Eigen::Matrix3d poseMeasurementJacobian();

class PoseEkf {
 public:
  /// Throws std::invalid_argument for invalid params. The filter starts uninitialised.
  explicit PoseEkf(const PoseEkfParams& params = {});

  /// Replace the parameters (validated first; throws and keeps the old ones on error).
  void setParams(const PoseEkfParams& params);
  const PoseEkfParams& params() const { return params_; }

  /// Start from `base_in_map` with `covariance` (x, y, yaw). Throws std::invalid_argument,
  /// the filter unchanged, when the pose is not finite or the covariance not finite,
  /// symmetric and positive definite.
  void reset(const geometry::Pose2& base_in_map, const Eigen::Matrix3d& covariance);
  bool initialised() const { return initialised_; }

  /// Move the estimate by the odometry increment from `base_in_odom_from` to
  /// `base_in_odom_to`, `dt` seconds apart (for the noise densities). False, the state
  /// untouched, when uninitialised or an input is not finite or dt < 0.
  bool predict(const geometry::Pose2& base_in_odom_from, const geometry::Pose2& base_in_odom_to,
               double dt);

  /// A measurement of the whole pose with its covariance (x, y, yaw), e.g. the scan matcher's.
  UpdateResult updatePose(const geometry::Pose2& measured_base_in_map,
                          const Eigen::Matrix3d& covariance);
  /// Range [m] and bearing [rad, sensor frame] of a known landmark, with their 2x2 covariance,
  /// measured by a sensor at `sensor_in_base`.
  UpdateResult updateRangeBearing(const Eigen::Vector2d& landmark_in_map, double range,
                                  double bearing, const Eigen::Matrix2d& covariance,
                                  const geometry::Pose2& sensor_in_base);
  /// Bearing only [rad, sensor frame], with its variance [rad^2].
  UpdateResult updateBearing(const Eigen::Vector2d& landmark_in_map, double bearing,
                             double variance, const geometry::Pose2& sensor_in_base);

  /// The estimate (meaningful once initialised); yaw in (-pi, pi].
  geometry::Pose2 pose() const;
  Eigen::Vector3d mean() const { return belief_.mean; }
  Eigen::Matrix3d covariance() const { return belief_.covariance; }

 private:
  UpdateResult finishUpdate(const Eigen::VectorXd& innovation, const Eigen::MatrixXd& H,
                            const Eigen::MatrixXd& R, double gate);

  PoseEkfParams params_;
  double pose_gate_ = 0.0, range_bearing_gate_ = 0.0, bearing_gate_ = 0.0;  ///< NIS bounds
  Belief belief_;
  bool initialised_ = false;
};

}  // namespace whereami::ekf
