// The SE(2) EKF (pose_ekf.hpp). The mean is moved by the exact odometry increment; only the
// noise goes through the rot1 / trans / rot2 decomposition, so a sub-centimetre step (where
// mcl::decompose takes rot1 = 0) or a reversing one still moves the mean where odometry says.
#include "whereami/ekf/pose_ekf.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace whereami::ekf {

using geometry::normalizeAngle;
using geometry::Pose2;

namespace {

bool finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

// A rotation's size as the MCL's diff-corrected model counts it for noise: its distance from 0
// or from pi, whichever is smaller (reversing makes rot1 near pi).
double rotationForNoise(double a) {
  return std::min(std::fabs(normalizeAngle(a)), std::fabs(normalizeAngle(a - M_PI)));
}

// The sensor's position in the map, and its derivative with respect to the base's yaw.
void sensorPosition(const Eigen::Vector3d& state, const Pose2& sensor_in_base, Eigen::Vector2d* p,
                    Eigen::Vector2d* dp_dyaw) {
  const double c = std::cos(state(2)), s = std::sin(state(2));
  const double ox = c * sensor_in_base.x - s * sensor_in_base.y;
  const double oy = s * sensor_in_base.x + c * sensor_in_base.y;
  *p = Eigen::Vector2d(state(0) + ox, state(1) + oy);
  *dp_dyaw = Eigen::Vector2d(-oy, ox);
}

UpdateResult failure(const char* reason, int dof) {
  UpdateResult r;
  r.status = UpdateStatus::kFailed;
  r.dof = dof;
  r.reason = reason;
  return r;
}

}  // namespace

void validate(const PoseEkfParams& p) {
  mcl::validate(p.motion);
  if (p.motion.type != mcl::OdomModelType::kDiffCorrected) {
    throw std::invalid_argument("odom_model_type must be diff-corrected for the EKF");
  }
  if (!(p.position_noise_density >= 0.0) || !std::isfinite(p.position_noise_density)) {
    throw std::invalid_argument("position_noise_density must be a finite number >= 0");
  }
  if (!(p.yaw_noise_density >= 0.0) || !std::isfinite(p.yaw_noise_density)) {
    throw std::invalid_argument("yaw_noise_density must be a finite number >= 0");
  }
  if (!(p.pose_gate_probability > 0.0 && p.pose_gate_probability <= 1.0)) {
    throw std::invalid_argument("pose_gate_probability must be in (0, 1]");
  }
  if (!(p.landmark_gate_probability > 0.0 && p.landmark_gate_probability <= 1.0)) {
    throw std::invalid_argument("landmark_gate_probability must be in (0, 1]");
  }
  if (!(p.min_landmark_distance > 0.0) || !std::isfinite(p.min_landmark_distance)) {
    throw std::invalid_argument("min_landmark_distance must be a finite number > 0");
  }
}

Eigen::Vector3d moveByDelta(const Eigen::Vector3d& state, const Pose2& delta) {
  const double c = std::cos(state(2)), s = std::sin(state(2));
  return {state(0) + c * delta.x - s * delta.y, state(1) + s * delta.x + c * delta.y,
          normalizeAngle(state(2) + delta.yaw)};
}

Eigen::Matrix3d motionStateJacobian(const Eigen::Vector3d& state, const Pose2& delta) {
  const double c = std::cos(state(2)), s = std::sin(state(2));
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  G(0, 2) = -s * delta.x - c * delta.y;
  G(1, 2) = c * delta.x - s * delta.y;
  return G;
}

Eigen::Vector3d moveByIncrement(const Eigen::Vector3d& state, const mcl::OdometryIncrement& u) {
  const double heading = state(2) + u.rot1;
  return {state(0) + u.trans * std::cos(heading), state(1) + u.trans * std::sin(heading),
          normalizeAngle(heading + u.rot2)};
}

Eigen::Matrix3d motionControlJacobian(const Eigen::Vector3d& state,
                                      const mcl::OdometryIncrement& u) {
  const double heading = state(2) + u.rot1;
  const double c = std::cos(heading), s = std::sin(heading);
  Eigen::Matrix3d V;
  V << -u.trans * s, c, 0.0,  //
      u.trans * c, s, 0.0,    //
      1.0, 0.0, 1.0;
  return V;
}

Eigen::Matrix3d controlNoise(const mcl::MotionModelParams& p, const mcl::OdometryIncrement& u) {
  const double r1 = rotationForNoise(u.rot1), r2 = rotationForNoise(u.rot2), t = u.trans;
  return Eigen::Vector3d(p.alpha1 * r1 * r1 + p.alpha2 * t * t,
                         p.alpha3 * t * t + p.alpha4 * (r1 * r1 + r2 * r2),
                         p.alpha1 * r2 * r2 + p.alpha2 * t * t)
      .asDiagonal();
}

Eigen::Vector2d predictRangeBearing(const Eigen::Vector3d& state, const Pose2& sensor_in_base,
                                    const Eigen::Vector2d& landmark_in_map) {
  Eigen::Vector2d sensor, unused;
  sensorPosition(state, sensor_in_base, &sensor, &unused);
  const Eigen::Vector2d d = landmark_in_map - sensor;
  return {d.norm(), normalizeAngle(std::atan2(d.y(), d.x()) - state(2) - sensor_in_base.yaw)};
}

Eigen::Matrix<double, 2, 3> rangeBearingJacobian(const Eigen::Vector3d& state,
                                                 const Pose2& sensor_in_base,
                                                 const Eigen::Vector2d& landmark_in_map) {
  Eigen::Vector2d sensor, ds;  // ds = d sensor / d yaw; d sensor / d (x, y) = I
  sensorPosition(state, sensor_in_base, &sensor, &ds);
  const Eigen::Vector2d d = landmark_in_map - sensor;
  const double q = d.squaredNorm(), r = std::sqrt(q);
  Eigen::Matrix<double, 2, 3> H;
  H << -d.x() / r, -d.y() / r, -d.dot(ds) / r,  //
      d.y() / q, -d.x() / q, (d.y() * ds.x() - d.x() * ds.y()) / q - 1.0;
  return H;
}

Eigen::Matrix<double, 1, 3> bearingJacobian(const Eigen::Vector3d& state,
                                            const Pose2& sensor_in_base,
                                            const Eigen::Vector2d& landmark_in_map) {
  return rangeBearingJacobian(state, sensor_in_base, landmark_in_map).row(1);
}

Eigen::Matrix3d poseMeasurementJacobian() { return Eigen::Matrix3d::Identity(); }

PoseEkf::PoseEkf(const PoseEkfParams& params) {
  setParams(params);
  belief_.mean = Eigen::Vector3d::Zero();
  belief_.covariance = Eigen::Matrix3d::Identity();
}

void PoseEkf::setParams(const PoseEkfParams& params) {
  validate(params);
  params_ = params;
  pose_gate_ = chiSquareQuantile(params.pose_gate_probability, 3);
  range_bearing_gate_ = chiSquareQuantile(params.landmark_gate_probability, 2);
  bearing_gate_ = chiSquareQuantile(params.landmark_gate_probability, 1);
}

void PoseEkf::reset(const Pose2& base_in_map, const Eigen::Matrix3d& covariance) {
  if (!finite(base_in_map)) throw std::invalid_argument("initial pose must be finite");
  if (!isSymmetricPositiveDefinite(covariance)) {
    throw std::invalid_argument(
        "initial covariance must be finite, symmetric and positive definite");
  }
  belief_.mean = Eigen::Vector3d(base_in_map.x, base_in_map.y, normalizeAngle(base_in_map.yaw));
  belief_.covariance = 0.5 * (covariance + covariance.transpose());
  initialised_ = true;
}

bool PoseEkf::predict(const Pose2& base_in_odom_from, const Pose2& base_in_odom_to, double dt) {
  if (!initialised_ || !finite(base_in_odom_from) || !finite(base_in_odom_to) || !(dt >= 0.0) ||
      !std::isfinite(dt)) {
    return false;
  }
  const Eigen::Vector3d x = belief_.mean;
  const Pose2 delta = base_in_odom_from.inverse().compose(base_in_odom_to);
  const mcl::OdometryIncrement u = mcl::decompose(base_in_odom_from, base_in_odom_to);
  const Eigen::Matrix3d V = motionControlJacobian(x, u);
  Eigen::Matrix3d Q = V * controlNoise(params_.motion, u) * V.transpose();
  Q.diagonal() += Eigen::Vector3d(params_.position_noise_density, params_.position_noise_density,
                                  params_.yaw_noise_density) *
                  dt;

  Eigen::MatrixXd covariance = belief_.covariance;
  predictCovariance(motionStateJacobian(x, delta), Q, &covariance);
  const Eigen::Vector3d mean = moveByDelta(x, delta);
  if (!mean.allFinite() || !covariance.allFinite()) return false;
  belief_.mean = mean;
  belief_.covariance = covariance;
  return true;
}

UpdateResult PoseEkf::finishUpdate(const Eigen::VectorXd& innovation, const Eigen::MatrixXd& H,
                                   const Eigen::MatrixXd& R, double gate) {
  UpdateResult r = update(innovation, H, R, gate, &belief_);
  if (r.accepted()) belief_.mean(2) = normalizeAngle(belief_.mean(2));
  return r;
}

UpdateResult PoseEkf::updatePose(const Pose2& measured_base_in_map,
                                 const Eigen::Matrix3d& covariance) {
  if (!initialised_) return failure("filter not initialised", 3);
  if (!finite(measured_base_in_map)) return failure("non-finite measurement", 3);
  if (!isSymmetricPositiveDefinite(covariance)) {
    return failure("measurement covariance not symmetric positive definite", 3);
  }
  const Eigen::Vector3d innovation(measured_base_in_map.x - belief_.mean(0),
                                   measured_base_in_map.y - belief_.mean(1),
                                   normalizeAngle(measured_base_in_map.yaw - belief_.mean(2)));
  return finishUpdate(innovation, poseMeasurementJacobian(), covariance, pose_gate_);
}

UpdateResult PoseEkf::updateRangeBearing(const Eigen::Vector2d& landmark_in_map, double range,
                                         double bearing, const Eigen::Matrix2d& covariance,
                                         const Pose2& sensor_in_base) {
  if (!initialised_) return failure("filter not initialised", 2);
  if (!landmark_in_map.allFinite() || !std::isfinite(range) || !std::isfinite(bearing) ||
      !finite(sensor_in_base)) {
    return failure("non-finite measurement", 2);
  }
  if (range < 0.0) return failure("negative range", 2);
  if (!isSymmetricPositiveDefinite(covariance)) {
    return failure("measurement covariance not symmetric positive definite", 2);
  }
  const Eigen::Vector3d x = belief_.mean;
  const Eigen::Vector2d expected = predictRangeBearing(x, sensor_in_base, landmark_in_map);
  if (expected(0) < params_.min_landmark_distance) {
    return failure("landmark too close to the sensor", 2);
  }
  const Eigen::Vector2d innovation(range - expected(0), normalizeAngle(bearing - expected(1)));
  return finishUpdate(innovation, rangeBearingJacobian(x, sensor_in_base, landmark_in_map),
                      covariance, range_bearing_gate_);
}

UpdateResult PoseEkf::updateBearing(const Eigen::Vector2d& landmark_in_map, double bearing,
                                    double variance, const Pose2& sensor_in_base) {
  if (!initialised_) return failure("filter not initialised", 1);
  if (!landmark_in_map.allFinite() || !std::isfinite(bearing) || !finite(sensor_in_base)) {
    return failure("non-finite measurement", 1);
  }
  if (!(variance > 0.0) || !std::isfinite(variance)) {
    return failure("bearing variance not a finite number > 0", 1);
  }
  const Eigen::Vector3d x = belief_.mean;
  const Eigen::Vector2d expected = predictRangeBearing(x, sensor_in_base, landmark_in_map);
  if (expected(0) < params_.min_landmark_distance) {
    return failure("landmark too close to the sensor", 1);
  }
  Eigen::VectorXd innovation(1);
  innovation(0) = normalizeAngle(bearing - expected(1));
  Eigen::MatrixXd R(1, 1);
  R(0, 0) = variance;
  return finishUpdate(innovation, bearingJacobian(x, sensor_in_base, landmark_in_map), R,
                      bearing_gate_);
}

Pose2 PoseEkf::pose() const { return {belief_.mean(0), belief_.mean(1), belief_.mean(2)}; }

}  // namespace whereami::ekf
