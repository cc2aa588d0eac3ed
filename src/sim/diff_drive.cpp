#include "whereami/sim/diff_drive.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace whereami::sim {

bool DiffDrive::setCommand(double v, double w) {
  if (!std::isfinite(v) || !std::isfinite(w)) return false;
  const double r = p_.wheel_radius, half = p_.wheel_separation / 2.0;
  double left = (v - w * half) / r, right = (v + w * half) / r;
  const double peak = std::max(std::abs(left), std::abs(right));
  clamped_ = peak > p_.max_wheel_speed;
  if (clamped_) {
    left *= p_.max_wheel_speed / peak;
    right *= p_.max_wheel_speed / peak;
  }
  target_left_ = left;
  target_right_ = right;
  return true;
}

void DiffDrive::step(double dt) {
  const double max_change = p_.max_wheel_accel * dt;
  left_ += std::clamp(target_left_ - left_, -max_change, max_change);
  right_ += std::clamp(target_right_ - right_, -max_change, max_change);
}

geometry::Pose2 integrateMidpoint(const geometry::Pose2& pose, double ds, double dtheta) {
  const double mid = pose.yaw + 0.5 * dtheta;
  return {pose.x + ds * std::cos(mid), pose.y + ds * std::sin(mid),
          geometry::normalizeAngle(pose.yaw + dtheta)};
}

void validate(const OdometryErrors& e) {
  const auto check = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("odometry: ") + what);
  };
  check(e.slip_stddev >= 0.0 && std::isfinite(e.slip_stddev), "slip_stddev must be >= 0");
  check(e.slip_burst_rate >= 0.0 && std::isfinite(e.slip_burst_rate),
        "slip_burst_rate must be >= 0");
  check(e.slip_burst_duration > 0.0 && std::isfinite(e.slip_burst_duration),
        "slip_burst_duration must be > 0");
  check(e.slip_burst_gain > -1.0 && std::isfinite(e.slip_burst_gain),
        "slip_burst_gain must be > -1");
  for (double r : {e.left_radius_error, e.right_radius_error, e.separation_error}) {
    check(r > -1.0 && std::isfinite(r), "radius and separation errors must be > -1");
  }
}

void WheelOdometry::update(double dphi_left, double dphi_right, double dt, std::mt19937_64& rng) {
  if (errors_.slip_burst_rate > 0.0) {
    // (Draws only when bursts are on: a world without them keeps its random stream.)
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double start = u(rng), side = u(rng);
    const bool driving = dphi_left != 0.0 || dphi_right != 0.0;
    if (burst_left_ <= 0.0 && driving && start < errors_.slip_burst_rate * dt) {
      burst_left_ = errors_.slip_burst_duration;
      burst_on_left_ = side < 0.5;
    }
    if (burst_left_ > 0.0) {
      (burst_on_left_ ? dphi_left : dphi_right) *= 1.0 + errors_.slip_burst_gain;
      burst_left_ -= dt;
    }
  }
  if (errors_.slip_stddev > 0.0) {
    std::normal_distribution<double> n(0.0, 1.0);
    dphi_left += errors_.slip_stddev * std::sqrt(std::abs(dphi_left)) * n(rng);
    dphi_right += errors_.slip_stddev * std::sqrt(std::abs(dphi_right)) * n(rng);
  }
  const double rl = nominal_.wheel_radius * (1.0 + errors_.left_radius_error);
  const double rr = nominal_.wheel_radius * (1.0 + errors_.right_radius_error);
  const double sep = nominal_.wheel_separation * (1.0 + errors_.separation_error);
  const double ds = (rl * dphi_left + rr * dphi_right) / 2.0;
  const double dtheta = (rr * dphi_right - rl * dphi_left) / sep;

  // Covariance, first order: x' = x + ds cos(phi), y' = y + ds sin(phi), yaw' = yaw + dtheta
  // with phi = yaw + dtheta / 2; each increment's slip variance slip^2 |dphi|.
  const double ql = errors_.slip_stddev * errors_.slip_stddev * std::abs(dphi_left);
  const double qr = errors_.slip_stddev * errors_.slip_stddev * std::abs(dphi_right);
  const double phi = pose_.yaw + dtheta / 2.0, c = std::cos(phi), sn = std::sin(phi);
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 2) = -ds * sn;
  F(1, 2) = ds * c;
  Eigen::Matrix<double, 3, 2> by_motion;  // d(x', y', yaw') / d(ds, dtheta)
  by_motion << c, -ds * sn / 2.0, sn, ds * c / 2.0, 0.0, 1.0;
  Eigen::Matrix2d by_wheels;  // d(ds, dtheta) / d(dphi_left, dphi_right)
  by_wheels << rl / 2.0, rr / 2.0, -rl / sep, rr / sep;
  const Eigen::Matrix<double, 3, 2> G = by_motion * by_wheels;
  pose_cov_ = F * pose_cov_ * F.transpose() + G * Eigen::Vector2d(ql, qr).asDiagonal() * G.transpose();

  pose_ = integrateMidpoint(pose_, ds, dtheta);
  if (dt > 0.0) {
    v_ = ds / dt;
    w_ = dtheta / dt;
    v_var_ = (rl * rl * ql + rr * rr * qr) / (4.0 * dt * dt);
    w_var_ = (rl * rl * ql + rr * rr * qr) / (sep * sep * dt * dt);
  }
}

void WheelOdometry::reset(const geometry::Pose2& pose) {
  pose_ = pose;
  v_ = w_ = 0.0;
  pose_cov_.setZero();
  v_var_ = w_var_ = 0.0;
  burst_left_ = 0.0;
}

}  // namespace whereami::sim
