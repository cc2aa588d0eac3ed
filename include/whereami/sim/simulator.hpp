// The simulation loop without ROS: physics, wheels, encoders, and when each sensor is due.
// Time advances in fixed physics steps; the same seed and the same commands at the same
// steps give the same run, bit for bit.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/sim/diff_drive.hpp"
#include "whereami/sim/laser.hpp"
#include "whereami/sim/physics.hpp"
#include "whereami/sim/robot_model.hpp"
#include "whereami/sim/scene.hpp"

namespace whereami::sim {

struct SimulatorParams {
  double physics_rate = 500.0;    ///< Hz, physics steps per simulated second
  double odom_rate = 50.0;        ///< Hz, odometry / joint state publication
  double camera_rate = 10.0;      ///< Hz
  double cmd_timeout = 0.5;       ///< s without cmd_vel after which the wheels stop; <= 0: never
  double max_wheel_accel = 10.0;  ///< rad/s^2 (also bounded by the URDF's torque limit)
  OdometryErrors odometry;
  LaserParams laser;
  PhysicsParams physics;
  std::uint64_t seed = 1;
};

/// Validate; throws std::invalid_argument naming the offending parameter. Every sensor rate
/// (odom_rate, laser.rate, camera_rate) must divide physics_rate (the ratio within 1e-6 of a
/// whole number of steps), so that each is met exactly.
void validate(const SimulatorParams& params);

class Simulator {
 public:
  enum Due : unsigned { kOdom = 1u, kLaser = 2u, kCamera = 4u };

  Simulator(const Scene& scene, const RobotModel& robot, const SimulatorParams& params,
            const geometry::Pose2& spawn);

  /// Command body speed (m/s) and yaw rate (rad/s) from now on. Non-finite: ignored, false.
  bool command(double v, double w);
  bool lastCommandClamped() const { return drive_.lastCommandClamped(); }

  /// Advance one physics step; returns the sensors due at the new time (a Due bit mask).
  unsigned step();

  double time() const { return static_cast<double>(steps_) / params_.physics_rate; }
  double stepSize() const { return 1.0 / params_.physics_rate; }
  std::uint64_t steps() const { return steps_; }

  geometry::Pose2 truePose() const { return physics_->pose(); }
  /// True body speed (m/s, along the heading) and yaw rate (rad/s) from the physics.
  void trueTwist(double* v, double* w) const;
  const WheelOdometry& odometry() const { return odometry_; }
  double leftWheelAngle() const { return left_angle_; }    ///< rad, true
  double rightWheelAngle() const { return right_angle_; }  ///< rad, true
  double leftWheelSpeed() const { return drive_.leftSpeed(); }
  double rightWheelSpeed() const { return drive_.rightSpeed(); }

  /// A laser scan at the current time. Its noise is a function of the seed and the current
  /// step (counted from the start or the last reset) alone: taking or skipping other scans
  /// does not change it.
  void scan(std::vector<float>* ranges);
  Eigen::Isometry3d laserInMap() const;
  Eigen::Isometry3d cameraInMap() const;

  /// Move the robot (not its odometry) to `pose`, at rest: the kidnapped robot. Refused, with
  /// nothing changed, for a non-finite pose or one where the robot would overlap a solid:
  /// returns false and says why in `*why` (when given).
  bool teleport(const geometry::Pose2& pose, std::string* why = nullptr);
  /// Back to the spawn pose at rest, odometry zeroed, every noise stream (laser range noise
  /// and dropouts, odometry slip), the counters and the sensors' schedule restarted: the same
  /// commands at the same steps after the reset give the same run as from the start, bit for
  /// bit. Time keeps running forward (so sim time never jumps back).
  void reset();

  bool inContact() const { return physics_->inContact(); }
  const std::string& contactWith() const { return physics_->contactWith(); }
  std::uint64_t collisions() const { return collisions_; }  ///< contact onsets so far

  const SimulatorParams& params() const { return params_; }
  const RobotModel& robot() const { return robot_; }

 private:
  static Eigen::Isometry3d planar(const geometry::Pose2& p);
  void seedStreams();

  SimulatorParams params_;
  RobotModel robot_;
  Scene scene_;  ///< kept to rebuild the physics on a reset
  geometry::Pose2 spawn_;
  /// Always set; rebuilt on a reset, so none of Bullet's caches (contact points warm-starting
  /// the solver, its broadphase trees) carry over from before.
  std::optional<Physics> physics_;
  DiffDrive drive_;
  WheelOdometry odometry_;
  std::mt19937_64 odom_rng_;
  std::uint64_t steps_ = 0;
  std::uint64_t epoch_ = 0;  ///< steps_ at the last reset (0: none)
  std::uint64_t last_command_step_ = 0;
  std::uint64_t odom_every_, laser_every_, camera_every_;
  double left_angle_ = 0.0, right_angle_ = 0.0;
  std::uint64_t collisions_ = 0;
  bool was_in_contact_ = false;
};

}  // namespace whereami::sim
