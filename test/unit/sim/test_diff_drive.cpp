// Wheel limits and odometry error models.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "whereami/sim/diff_drive.hpp"

using namespace whereami::sim;
using whereami::geometry::Pose2;

namespace {
DiffDriveParams params() {
  DiffDriveParams p;
  p.wheel_radius = 0.1;
  p.wheel_separation = 0.26;
  p.max_wheel_speed = 20.0;
  p.max_wheel_accel = 10.0;
  return p;
}
void settle(DiffDrive* d) {
  for (int i = 0; i < 10000; ++i) d->step(0.001);
}
}  // namespace

TEST(DiffDrive, InverseKinematics) {
  DiffDrive d(params());
  ASSERT_TRUE(d.setCommand(0.5, 1.0));
  settle(&d);
  EXPECT_NEAR(d.leftSpeed(), (0.5 - 0.13) / 0.1, 1e-9);
  EXPECT_NEAR(d.rightSpeed(), (0.5 + 0.13) / 0.1, 1e-9);
  EXPECT_NEAR(d.bodySpeed(), 0.5, 1e-9);
  EXPECT_NEAR(d.bodyYawRate(), 1.0, 1e-9);
  EXPECT_FALSE(d.lastCommandClamped());
}

TEST(DiffDrive, ExcessiveSpeedIsClampedKeepingTheCurvature) {
  DiffDrive d(params());
  ASSERT_TRUE(d.setCommand(1.0, 10.0));  // right wheel would need 23 rad/s
  EXPECT_TRUE(d.lastCommandClamped());
  settle(&d);
  EXPECT_NEAR(std::max(std::abs(d.leftSpeed()), std::abs(d.rightSpeed())), 20.0, 1e-9);
  EXPECT_NEAR(d.bodyYawRate() / d.bodySpeed(), 10.0, 1e-9);
}

TEST(DiffDrive, AccelerationIsLimited) {
  DiffDrive d(params());
  d.setCommand(1.0, 0.0);  // 10 rad/s on both wheels
  d.step(0.1);             // 10 rad/s^2 * 0.1 s
  EXPECT_NEAR(d.leftSpeed(), 1.0, 1e-12);
  EXPECT_NEAR(d.rightSpeed(), 1.0, 1e-12);
}

TEST(DiffDrive, NonFiniteCommandsAreRejected) {
  DiffDrive d(params());
  d.setCommand(0.2, 0.0);
  EXPECT_FALSE(d.setCommand(NAN, 0.0));
  EXPECT_FALSE(d.setCommand(0.0, INFINITY));
  settle(&d);
  EXPECT_NEAR(d.bodySpeed(), 0.2, 1e-9);
}

TEST(WheelOdometry, ErrorFreeOdometryIntegratesExactly) {
  WheelOdometry odo(params(), OdometryErrors{});
  std::mt19937_64 rng(1);
  for (int i = 0; i < 1000; ++i) odo.update(0.01, 0.01, 0.01, rng);  // 10 rad each: 1 m
  EXPECT_NEAR(odo.pose().x, 1.0, 1e-12);
  EXPECT_NEAR(odo.pose().y, 0.0, 1e-12);
  EXPECT_NEAR(odo.speed(), 0.1, 1e-12);
}

TEST(WheelOdometry, SystematicRadiusErrorCurvesAStraightDrive) {
  OdometryErrors e;
  e.right_radius_error = 0.01;  // the odometry believes the right wheel 1 % larger
  WheelOdometry odo(params(), e);
  std::mt19937_64 rng(1);
  for (int i = 0; i < 1000; ++i) odo.update(0.01, 0.01, 0.01, rng);
  // dtheta per unit rotation = r * 0.01 / L -> after 10 rad: 0.1 * 0.01 * 10 / 0.26
  EXPECT_NEAR(odo.pose().yaw, 0.1 * 0.01 * 10 / 0.26, 1e-12);
  EXPECT_GT(odo.pose().y, 0.0);  // drifts left
}

TEST(WheelOdometry, SlipVarianceGrowsWithRotationNotWithStepCount) {
  OdometryErrors e;
  e.slip_stddev = 0.05;
  const auto variance_of_x = [&](int steps) {
    std::mt19937_64 rng(42);
    const int runs = 3000;
    double sum = 0, sum2 = 0;
    for (int r = 0; r < runs; ++r) {
      WheelOdometry odo(params(), e);
      for (int i = 0; i < steps; ++i) odo.update(10.0 / steps, 10.0 / steps, 0.01, rng);
      sum += odo.pose().x;
      sum2 += odo.pose().x * odo.pose().x;
    }
    return sum2 / runs - (sum / runs) * (sum / runs);
  };
  // var(x) = (r/2)^2 * 2 wheels * slip^2 * 10 rad = 1.25e-4 m^2
  const double expected = 0.05 * 0.05 * 2 * 0.05 * 0.05 * 10;
  EXPECT_NEAR(variance_of_x(50), expected, 0.12 * expected);
  EXPECT_NEAR(variance_of_x(500), expected, 0.12 * expected);
}

TEST(WheelOdometry, PropagatedCovarianceMatchesTheSpreadOfManyDrives) {
  // An arc (the right wheel turns 1.5x the left), 400 increments: the sample covariance of the
  // final pose over 4000 seeded drives against the covariance the odometry propagated.
  OdometryErrors e;
  e.slip_stddev = 0.05;
  std::mt19937_64 rng(7);
  const int runs = 4000;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum2 = Eigen::Matrix3d::Zero(), propagated = Eigen::Matrix3d::Zero();
  for (int r = 0; r < runs; ++r) {
    WheelOdometry odo(params(), e);
    for (int i = 0; i < 400; ++i) odo.update(0.02, 0.03, 0.01, rng);
    const Eigen::Vector3d p(odo.pose().x, odo.pose().y, odo.pose().yaw);
    sum += p;
    sum2 += p * p.transpose();
    propagated += odo.poseCovariance() / runs;
  }
  const Eigen::Vector3d mean = sum / runs;
  const Eigen::Matrix3d sample = sum2 / runs - mean * mean.transpose();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(propagated(i, i), sample(i, i), 0.1 * sample(i, i)) << "diagonal " << i;
    for (int j = 0; j < i; ++j) {
      EXPECT_NEAR(propagated(i, j), sample(i, j), 0.1 * std::sqrt(sample(i, i) * sample(j, j)))
          << "(" << i << ", " << j << ")";
    }
  }
  EXPECT_GT(std::abs(sample(1, 2)), 0.3 * std::sqrt(sample(1, 1) * sample(2, 2)))
      << "an arc correlates lateral position and yaw: the test would see a missing cross term";
  // Reset clears it; no slip, no covariance.
  WheelOdometry odo(params(), e);
  odo.update(0.1, 0.1, 0.01, rng);
  EXPECT_GT(odo.poseCovariance()(0, 0), 0.0);
  EXPECT_GT(odo.speedVariance(), 0.0);
  odo.reset();
  EXPECT_EQ(odo.poseCovariance(), Eigen::Matrix3d::Zero());
  WheelOdometry perfect(params(), OdometryErrors{});
  perfect.update(0.1, 0.2, 0.01, rng);
  EXPECT_EQ(perfect.poseCovariance(), Eigen::Matrix3d::Zero());
}

TEST(Integration, MidpointRule) {
  const Pose2 p = integrateMidpoint(Pose2{1.0, 2.0, 0.0}, 1.0, M_PI / 2);
  EXPECT_NEAR(p.x, 1.0 + std::cos(M_PI / 4), 1e-12);
  EXPECT_NEAR(p.y, 2.0 + std::sin(M_PI / 4), 1e-12);
  EXPECT_NEAR(p.yaw, M_PI / 2, 1e-12);
}

TEST(WheelOdometry, SlipBurstsComeAtTheirRateAndBendTheOdometry) {
  OdometryErrors e;
  e.slip_burst_rate = 0.2;  // a burst every 5 s of driving
  e.slip_burst_duration = 0.5;
  e.slip_burst_gain = 0.3;
  WheelOdometry odo(params(), e);
  std::mt19937_64 rng(3);
  const double dt = 0.002;
  int burst_steps = 0, bursts = 0;
  bool was = false;
  for (int i = 0; i < 500000; ++i) {  // 1000 s straight ahead
    odo.update(0.02, 0.02, dt, rng);
    burst_steps += odo.inSlipBurst();
    bursts += odo.inSlipBurst() && !was;
    was = odo.inSlipBurst();
  }
  // ~200 bursts (Poisson), each 0.5 s: about 10 % of the time in a burst.
  EXPECT_NEAR(bursts, 1000 * e.slip_burst_rate / (1.0 + e.slip_burst_rate * 0.5), 45);
  EXPECT_NEAR(burst_steps * dt / 1000.0, 0.09, 0.02);
  // A straight drive no longer reads straight: each burst turns the estimate.
  EXPECT_GT(std::fabs(odo.pose().yaw), 0.1);
  // At rest nothing starts.
  WheelOdometry still(params(), e);
  for (int i = 0; i < 100000; ++i) still.update(0.0, 0.0, dt, rng);
  EXPECT_FALSE(still.inSlipBurst());
  EXPECT_EQ(still.pose().x, 0.0);
}

TEST(WheelOdometry, BadErrorsAreRefusedNamingTheField) {
  OdometryErrors e;
  e.slip_burst_rate = -1.0;
  EXPECT_THROW(validate(e), std::invalid_argument);
  e = OdometryErrors{};
  e.slip_burst_duration = 0.0;
  EXPECT_THROW(validate(e), std::invalid_argument);
  e = OdometryErrors{};
  e.left_radius_error = -1.0;
  EXPECT_THROW(validate(e), std::invalid_argument);
  EXPECT_NO_THROW(validate(OdometryErrors{}));
}
