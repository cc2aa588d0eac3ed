#include "whereami/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace whereami::sim {
namespace {

DiffDriveParams driveParams(const RobotModel& robot, const SimulatorParams& p) {
  DiffDriveParams d;
  d.wheel_radius = robot.wheel_radius;
  d.wheel_separation = robot.wheel_separation;
  d.max_wheel_speed = robot.max_wheel_speed;
  // The motors' torque bounds the wheel's angular acceleration: tau = (I_wheel + m r^2 / 2) a,
  // each wheel carrying half the robot's mass.
  const double r = robot.wheel_radius;
  const double torque_accel = robot.max_wheel_torque / (robot.mass * r * r / 2.0);
  d.max_wheel_accel = std::min(p.max_wheel_accel, torque_accel);
  return d;
}

/// A sensor `rate` must divide the physics rate (the sensor is due every n-th step), or its
/// messages would come at another rate than asked for.
void checkDivides(double physics_rate, double rate, const char* name) {
  const auto fail = [&](const std::string& problem) {
    std::ostringstream s;
    s << name << " " << rate << " Hz " << problem;
    throw std::invalid_argument(s.str());
  };
  if (!(rate > 0.0) || !std::isfinite(rate)) fail("must be positive and finite");
  const double ratio = physics_rate / rate;
  if (ratio < 1.0 - 1e-6) {
    std::ostringstream s;
    s << "exceeds physics_rate " << physics_rate << " Hz";
    fail(s.str());
  }
  if (std::abs(ratio - std::round(ratio)) > 1e-6) {
    std::ostringstream s;
    s << "does not divide physics_rate " << physics_rate << " Hz (" << physics_rate << " / " << rate
      << " = " << ratio << " steps); use physics_rate / n, e.g. "
      << physics_rate / std::floor(ratio) << " or " << physics_rate / std::ceil(ratio) << " Hz";
    fail(s.str());
  }
}

std::uint64_t every(double physics_rate, double rate) {
  return static_cast<std::uint64_t>(std::llround(physics_rate / rate));
}

/// `p`, once validated (so the members built from it are built from valid parameters only).
const SimulatorParams& validated(const SimulatorParams& p) {
  validate(p);
  return p;
}

}  // namespace

void validate(const SimulatorParams& p) {
  if (!(p.physics_rate >= 50.0) || !std::isfinite(p.physics_rate))
    throw std::invalid_argument("physics_rate must be finite and >= 50 Hz");
  checkDivides(p.physics_rate, p.odom_rate, "odom_rate");
  checkDivides(p.physics_rate, p.laser.rate, "laser rate");
  checkDivides(p.physics_rate, p.camera_rate, "camera_rate");
  if (!(p.max_wheel_accel > 0.0)) throw std::invalid_argument("max_wheel_accel must be positive");
  validate(p.odometry);
  validate(p.laser);
  validate(p.physics);
}

Simulator::Simulator(const Scene& scene, const RobotModel& robot, const SimulatorParams& params,
                     const geometry::Pose2& spawn)
    : params_(validated(params)),
      robot_(robot),
      scene_(scene),
      spawn_(spawn),
      physics_(std::in_place, scene, robot, params.physics),
      drive_(driveParams(robot, params)),
      odometry_(driveParams(robot, params), params.odometry),
      odom_every_(every(params.physics_rate, params.odom_rate)),
      laser_every_(every(params.physics_rate, params.laser.rate)),
      camera_every_(every(params.physics_rate, params.camera_rate)) {
  physics_->setPose(spawn_);
  seedStreams();
}

void Simulator::seedStreams() {
  std::seed_seq odom_seed{params_.seed, std::uint64_t{2}};
  odom_rng_.seed(odom_seed);
}

bool Simulator::command(double v, double w) {
  if (!drive_.setCommand(v, w)) return false;
  last_command_step_ = steps_;
  return true;
}

unsigned Simulator::step() {
  const double dt = stepSize();
  if (params_.cmd_timeout > 0.0 &&
      static_cast<double>(steps_ - last_command_step_) * dt > params_.cmd_timeout) {
    drive_.stop();
  }
  drive_.step(dt);
  physics_->moveSolids(dt);
  physics_->step(drive_.bodySpeed(), drive_.bodyYawRate(), dt);
  const double dl = drive_.leftSpeed() * dt, dr = drive_.rightSpeed() * dt;
  left_angle_ += dl;
  right_angle_ += dr;
  odometry_.update(dl, dr, dt, odom_rng_);
  if (physics_->inContact() && !was_in_contact_) ++collisions_;
  was_in_contact_ = physics_->inContact();
  ++steps_;

  // Sensors are due on the step count since the start or the last reset, like everything else
  // a reset restarts.
  const std::uint64_t k = steps_ - epoch_;
  unsigned due = 0;
  if (k % odom_every_ == 0) due |= kOdom;
  if (k % laser_every_ == 0) due |= kLaser;
  if (k % camera_every_ == 0) due |= kCamera;
  return due;
}

void Simulator::trueTwist(double* v, double* w) const {
  const Eigen::Vector3d vel = physics_->velocity();
  const double yaw = physics_->pose().yaw;
  *v = vel.x() * std::cos(yaw) + vel.y() * std::sin(yaw);
  *w = vel.z();
}

Eigen::Isometry3d Simulator::planar(const geometry::Pose2& p) {
  return Eigen::Translation3d(p.x, p.y, 0.0) * Eigen::AngleAxisd(p.yaw, Eigen::Vector3d::UnitZ());
}

void Simulator::scan(std::vector<float>* ranges) {
  // The noise of a scan depends on the seed and the step it is taken at (counted from the
  // start or the last reset) only, so scans that are skipped (nobody subscribed) never shift
  // the noise of later ones, and a reset replays the same noise.
  std::seed_seq seed{params_.seed, std::uint64_t{1}, steps_ - epoch_};
  std::mt19937_64 rng(seed);
  simulateScan(*physics_, params_.laser, laserInMap(), rng, ranges);
}

Eigen::Isometry3d Simulator::laserInMap() const {
  return planar(physics_->pose()) * robot_.laser_in_base;
}

Eigen::Isometry3d Simulator::cameraInMap() const {
  return planar(physics_->pose()) * robot_.camera_in_base;
}

bool Simulator::teleport(const geometry::Pose2& pose, std::string* why) {
  const auto refuse = [why](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.yaw))
    return refuse("pose must be finite");
  if (const auto solid = physics_->overlap(pose)) {
    std::ostringstream s;
    s << "pose (" << pose.x << ", " << pose.y << ", " << pose.yaw << ") overlaps solid '" << *solid
      << "'";
    return refuse(s.str());
  }
  physics_->setPose(pose);
  drive_.reset();
  was_in_contact_ = false;
  return true;
}

void Simulator::reset() {
  epoch_ = steps_;
  last_command_step_ = steps_;
  physics_.emplace(scene_, robot_, params_.physics);
  physics_->setPose(spawn_);
  drive_.reset();
  odometry_.reset();
  left_angle_ = right_angle_ = 0.0;
  collisions_ = 0;
  was_in_contact_ = false;
  seedStreams();
}

}  // namespace whereami::sim
