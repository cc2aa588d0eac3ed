// The SE(2) EKF: every analytic Jacobian against central differences (angles wrapped, states
// near yaw = ±pi included), the prediction's mean and covariance (exact odometry, sub-centimetre
// and reversing steps, the MCL's sampler), each measurement's update, gating and refused input,
// reset validation, and a seeded Monte Carlo consistency check (mean NEES ≈ 3, NIS ≈ dof).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/ekf/pose_ekf.hpp"
#include "whereami/mcl/motion_model.hpp"
#include "whereami/mcl/particle_set.hpp"
#include "whereami/mcl/random.hpp"

using namespace whereami::ekf;
using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using whereami::mcl::gaussian;
using whereami::mcl::OdometryIncrement;
using whereami::mcl::ParticleSet;
using whereami::mcl::Rng;
using whereami::mcl::uniform;

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Central differences of f at x; the outputs flagged in `angle_rows` are wrapped before
// dividing, so a yaw or bearing that crosses ±pi between the two evaluations is still right.
Eigen::MatrixXd numericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                const Eigen::VectorXd& x, const std::vector<int>& angle_rows) {
  constexpr double h = 1e-6;
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    Eigen::VectorXd d = f(xp) - f(xm);
    for (int row : angle_rows) d(row) = normalizeAngle(d(row));
    J.col(j) = d / (2.0 * h);
  }
  return J;
}

void expectJacobianNear(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric,
                        const std::string& what) {
  ASSERT_EQ(analytic.rows(), numeric.rows());
  ASSERT_EQ(analytic.cols(), numeric.cols());
  for (Eigen::Index i = 0; i < analytic.rows(); ++i) {
    for (Eigen::Index j = 0; j < analytic.cols(); ++j) {
      EXPECT_NEAR(analytic(i, j), numeric(i, j), 1e-6 * (1.0 + std::fabs(numeric(i, j))))
          << what << " (" << i << "," << j << ")\nanalytic\n"
          << analytic << "\nnumeric\n"
          << numeric;
    }
  }
}

// Random states, half of them with the yaw within 1e-7 of +pi or -pi.
std::vector<Eigen::Vector3d> testStates(Rng& rng) {
  std::vector<Eigen::Vector3d> states;
  const double yaws[] = {M_PI - 1e-7, -M_PI + 1e-7, M_PI, 0.0};
  for (double yaw : yaws) states.emplace_back(uniform(rng, -5, 5), uniform(rng, -5, 5), yaw);
  for (int i = 0; i < 4; ++i) {
    states.emplace_back(uniform(rng, -5, 5), uniform(rng, -5, 5), uniform(rng, -M_PI, M_PI));
  }
  return states;
}

Eigen::Vector3d vec(const Pose2& p) { return {p.x, p.y, p.yaw}; }
Pose2 pose(const Eigen::Vector3d& v) { return {v(0), v(1), v(2)}; }

// A state error with the yaw wrapped.
Eigen::Vector3d error(const Pose2& truth, const Pose2& estimate) {
  return {truth.x - estimate.x, truth.y - estimate.y, normalizeAngle(truth.yaw - estimate.yaw)};
}

// Range and bearing written independently of predictRangeBearing (through Pose2), so the
// simulated measurements do not share a bug with the model under test.
Eigen::Vector2d trueRangeBearing(const Pose2& base_in_map, const Pose2& sensor_in_base,
                                 const Eigen::Vector2d& landmark) {
  const Pose2 sensor_in_map = base_in_map.compose(sensor_in_base);
  const Pose2 landmark_in_sensor =
      sensor_in_map.inverse().compose({landmark.x(), landmark.y(), 0.0});
  return {std::hypot(landmark_in_sensor.x, landmark_in_sensor.y),
          std::atan2(landmark_in_sensor.y, landmark_in_sensor.x)};
}

PoseEkfParams noisyParams() {
  PoseEkfParams p;
  p.motion.alpha1 = 0.05;
  p.motion.alpha2 = 0.02;
  p.motion.alpha3 = 0.05;
  p.motion.alpha4 = 0.01;
  p.position_noise_density = 0.0;
  p.yaw_noise_density = 0.0;
  return p;
}

const Eigen::Matrix3d kSmallCov = Eigen::Vector3d(0.01, 0.01, 0.01).asDiagonal();

}  // namespace

// --- Jacobians against central differences. ---

TEST(PoseEkfJacobians, MotionStateJacobianG) {
  Rng rng(1);
  const Pose2 deltas[] = {{0.3, 0.05, 0.2}, {-0.25, 0.02, -0.1}, {0.004, -0.003, 1.2}, {0, 0, 0}};
  for (const Eigen::Vector3d& x : testStates(rng)) {
    for (const Pose2& delta : deltas) {
      const auto f = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd {
        return moveByDelta(s, delta);
      };
      expectJacobianNear(motionStateJacobian(x, delta), numericJacobian(f, x, {2}), "G");
    }
  }
}

TEST(PoseEkfJacobians, MotionControlJacobianV) {
  Rng rng(2);
  const OdometryIncrement incs[] = {
      {0.2, 0.3, -0.1}, {M_PI - 0.05, 0.25, -M_PI + 0.1}, {0.0, 0.005, 0.7}, {-1.0, 2.0, 1.5}};
  for (const Eigen::Vector3d& x : testStates(rng)) {
    for (const OdometryIncrement& u : incs) {
      const auto f = [&](const Eigen::VectorXd& c) -> Eigen::VectorXd {
        return moveByIncrement(x, {c(0), c(1), c(2)});
      };
      expectJacobianNear(motionControlJacobian(x, u),
                         numericJacobian(f, Eigen::Vector3d(u.rot1, u.trans, u.rot2), {2}), "V");
    }
  }
}

TEST(PoseEkfJacobians, ExactMotionIsTheDecomposedMotionAboveACentimetre) {
  // moveByDelta (what the mean uses) and g(x, u) of the decomposed increment (what the noise is
  // linearised around) agree, values and state Jacobians, forwards and in reverse.
  Rng rng(3);
  const Pose2 odom_from{2.0, -1.0, 0.4};
  const Pose2 deltas[] = {{0.3, 0.05, 0.2}, {-0.25, 0.02, -0.1}, {0.02, 0.3, 3.0}};
  for (const Eigen::Vector3d& x : testStates(rng)) {
    for (const Pose2& delta : deltas) {
      const Pose2 odom_to = odom_from.compose(delta);
      const Pose2 rel = odom_from.inverse().compose(odom_to);
      const OdometryIncrement u = whereami::mcl::decompose(odom_from, odom_to);
      const Eigen::Vector3d a = moveByDelta(x, rel), b = moveByIncrement(x, u);
      EXPECT_NEAR(a(0), b(0), 1e-12);
      EXPECT_NEAR(a(1), b(1), 1e-12);
      EXPECT_NEAR(normalizeAngle(a(2) - b(2)), 0.0, 1e-12);
      const auto g = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd {
        return moveByIncrement(s, u);
      };
      expectJacobianNear(motionStateJacobian(x, rel), numericJacobian(g, x, {2}), "G vs g");
    }
  }
}

TEST(PoseEkfJacobians, RangeBearingJacobian) {
  Rng rng(4);
  const Pose2 sensors[] = {{0, 0, 0}, {0.3, -0.1, 0.5}, {-0.2, 0.15, M_PI}, {0.1, 0.2, -2.0}};
  for (const Eigen::Vector3d& x : testStates(rng)) {
    for (const Pose2& sensor : sensors) {
      for (int k = 0; k < 3; ++k) {
        const double r = uniform(rng, 0.5, 6.0), a = uniform(rng, -M_PI, M_PI);
        const Eigen::Vector2d landmark(x(0) + r * std::cos(a), x(1) + r * std::sin(a));
        const auto f = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd {
          return predictRangeBearing(s, sensor, landmark);
        };
        expectJacobianNear(rangeBearingJacobian(x, sensor, landmark), numericJacobian(f, x, {1}),
                           "range-bearing H");
      }
    }
  }
}

TEST(PoseEkfJacobians, BearingJacobianIncludingLandmarksBehindTheSensor) {
  Rng rng(5);
  const Pose2 sensor{0.25, -0.05, 0.3};
  for (const Eigen::Vector3d& x : testStates(rng)) {
    // Straight behind the sensor (bearing at ±pi) and at random.
    Eigen::Vector2d sensor_xy;
    pose(x).transformPoint(sensor.x, sensor.y, &sensor_xy.x(), &sensor_xy.y());
    const double back = x(2) + sensor.yaw + M_PI;
    const Eigen::Vector2d landmarks[] = {
        sensor_xy + 2.0 * Eigen::Vector2d(std::cos(back), std::sin(back)),
        Eigen::Vector2d(x(0) + uniform(rng, -4, 4), x(1) + uniform(rng, 1, 4))};
    for (const Eigen::Vector2d& landmark : landmarks) {
      const auto f = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd {
        return predictRangeBearing(s, sensor, landmark).tail<1>();
      };
      expectJacobianNear(bearingJacobian(x, sensor, landmark), numericJacobian(f, x, {0}),
                         "bearing H");
    }
  }
}

TEST(PoseEkfJacobians, PoseMeasurementJacobian) {
  // The pose innovation nu(x) = z ⊖ x (yaw wrapped) has d nu / d x = -H.
  Rng rng(6);
  for (const Eigen::Vector3d& x : testStates(rng)) {
    const Eigen::Vector3d z(x(0) + 0.1, x(1) - 0.2, normalizeAngle(x(2) + 0.05));
    const auto nu = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd {
      return Eigen::Vector3d(z(0) - s(0), z(1) - s(1), normalizeAngle(z(2) - s(2)));
    };
    expectJacobianNear(-poseMeasurementJacobian(), numericJacobian(nu, x, {2}), "pose H");
  }
}

TEST(PoseEkfModels, RangeBearingFromAnOffsetSensor) {
  // Base at the origin facing +y; the sensor 0.5 m ahead of it (at map (0, 0.5)), facing the
  // same way.
  const Eigen::Vector3d x(0.0, 0.0, M_PI / 2);
  const Pose2 sensor{0.5, 0.0, 0.0};
  Eigen::Vector2d z = predictRangeBearing(x, sensor, Eigen::Vector2d(0.0, 2.5));
  EXPECT_NEAR(z(0), 2.0, 1e-12);
  EXPECT_NEAR(z(1), 0.0, 1e-12);
  z = predictRangeBearing(x, sensor, Eigen::Vector2d(-1.0, 0.5));  // to the sensor's left
  EXPECT_NEAR(z(0), 1.0, 1e-12);
  EXPECT_NEAR(z(1), M_PI / 2, 1e-12);
  // A sensor looking backwards sees the first landmark at bearing pi.
  z = predictRangeBearing(x, {0.5, 0.0, M_PI}, Eigen::Vector2d(0.0, 2.5));
  EXPECT_NEAR(std::fabs(z(1)), M_PI, 1e-12);
}

// --- Prediction. ---

TEST(PoseEkfPredict, MeanFollowsTheOdometryIncrementExactly) {
  PoseEkf ekf(noisyParams());
  const Pose2 start{1.0, 2.0, M_PI - 0.05};
  const Pose2 odom0{-3.0, 4.0, -2.0};
  const Pose2 deltas[] = {
      {0.3, 0.02, 0.2},      // forwards, crossing yaw = pi
      {-0.2, 0.0, 0.1},      // reversing
      {0.003, -0.004, 0.5},  // a pivot with sub-centimetre drift (rot1 taken as 0 for noise)
      {0.0, 0.0, -1.0},      // a pure turn
  };
  for (const Pose2& delta : deltas) {
    ekf.reset(start, kSmallCov);
    ASSERT_TRUE(ekf.predict(odom0, odom0.compose(delta), 0.1));
    const Pose2 expected = start.compose(delta);
    const Pose2 got = ekf.pose();
    EXPECT_NEAR(got.x, expected.x, 1e-12);
    EXPECT_NEAR(got.y, expected.y, 1e-12);
    EXPECT_NEAR(normalizeAngle(got.yaw - expected.yaw), 0.0, 1e-12);
    EXPECT_GT(got.yaw, -M_PI);
    EXPECT_LE(got.yaw, M_PI);
  }
}

TEST(PoseEkfPredict, ManySubCentimetreReversingStepsMoveTheMeanBackwards) {
  // At 50 Hz odometry every step is below the centimetre where rot1 is undefined: the mean must
  // still go where odometry went (here 0.25 m backwards), not along the heading.
  PoseEkf ekf(noisyParams());
  ekf.reset({0.0, 0.0, 0.0}, kSmallCov);
  Pose2 odom{5.0, 5.0, 1.0};
  for (int i = 0; i < 50; ++i) {
    const Pose2 next = odom.compose({-0.005, 0.0, 0.0});
    ASSERT_TRUE(ekf.predict(odom, next, 0.02));
    odom = next;
  }
  EXPECT_NEAR(ekf.pose().x, -0.25, 1e-9);
  EXPECT_NEAR(ekf.pose().y, 0.0, 1e-9);
  EXPECT_TRUE(isSymmetricPositiveDefinite(ekf.covariance()));
}

TEST(PoseEkfPredict, CovarianceMatchesTheMclSamplerMoments) {
  // One prediction from an (almost) known pose against the moments of the MCL's diff-corrected
  // sampler: a units slip (standard deviation for variance) or a wrong V would be off by far
  // more than the 5 % allowed for sampling error and linearisation.
  const PoseEkfParams params = noisyParams();
  const Pose2 start{1.0, -2.0, 2.5};
  const Pose2 odom0{0.5, 0.5, -0.7};
  const Pose2 deltas[] = {{0.5, 0.1, 0.3}, {-0.4, 0.05, -0.2}};
  for (const Pose2& delta : deltas) {
    PoseEkf ekf(params);
    ekf.reset(start, 1e-12 * Eigen::Matrix3d::Identity());
    ASSERT_TRUE(ekf.predict(odom0, odom0.compose(delta), 0.0));
    const Eigen::Matrix3d P = ekf.covariance();

    constexpr std::size_t kN = 200000;
    ParticleSet set;
    set.resize(kN);
    for (std::size_t i = 0; i < kN; ++i) set.set(i, start, 1.0 / kN);
    Rng rng(42);
    whereami::mcl::sampleMotion(params.motion, odom0, odom0.compose(delta), &set, rng);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    const Pose2 ref = ekf.pose();
    for (std::size_t i = 0; i < kN; ++i) mean += error(set.pose(i), ref);
    mean /= kN;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < kN; ++i) {
      const Eigen::Vector3d d = error(set.pose(i), ref) - mean;
      cov += d * d.transpose();
    }
    cov /= kN - 1;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        EXPECT_NEAR(P(i, j), cov(i, j), 0.05 * std::sqrt(cov(i, i) * cov(j, j)))
            << "delta.x " << delta.x << " (" << i << "," << j << ")";
      }
    }
  }
}

TEST(PoseEkfPredict, ReversingIsAsNoisyAsDrivingForwardsMirrored) {
  // Same distance forwards and backwards: the same position and yaw spread, but a heading
  // error pushes a reversing robot to the other side, so the position-yaw correlation flips.
  PoseEkf fwd(noisyParams()), back(noisyParams());
  const Pose2 start{0.0, 0.0, 0.3}, odom0{0.0, 0.0, 0.0};
  fwd.reset(start, kSmallCov);
  back.reset(start, kSmallCov);
  ASSERT_TRUE(fwd.predict(odom0, {0.4, 0.0, 0.0}, 0.0));
  ASSERT_TRUE(back.predict(odom0, {-0.4, 0.0, 0.0}, 0.0));
  const Eigen::Matrix3d F = fwd.covariance() - kSmallCov, B = back.covariance() - kSmallCov;
  EXPECT_GT(F(0, 0), 1e-4);  // the motion added noise at all
  EXPECT_NEAR((F.topLeftCorner<2, 2>() - B.topLeftCorner<2, 2>()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(F(2, 2), B(2, 2), 1e-15);
  EXPECT_GT(std::fabs(F(0, 2)) + std::fabs(F(1, 2)), 1e-5);
  EXPECT_NEAR(F(0, 2), -B(0, 2), 1e-12);
  EXPECT_NEAR(F(1, 2), -B(1, 2), 1e-12);
}

TEST(PoseEkfPredict, StandingStillAddsOnlyTheNoiseDensities) {
  PoseEkfParams params;
  params.position_noise_density = 1e-3;
  params.yaw_noise_density = 2e-3;
  PoseEkf ekf(params);
  ekf.reset({1.0, 1.0, 1.0}, kSmallCov);
  const Pose2 odom{3.0, 3.0, 3.0};
  ASSERT_TRUE(ekf.predict(odom, odom, 2.0));
  const Eigen::Matrix3d expected =
      kSmallCov + Eigen::Vector3d(2e-3, 2e-3, 4e-3).asDiagonal().toDenseMatrix();
  EXPECT_NEAR((ekf.covariance() - expected).norm(), 0.0, 1e-15);
  EXPECT_NEAR(ekf.pose().x, 1.0, 1e-15);
}

TEST(PoseEkfPredict, RefusesBadInputAndKeepsTheState) {
  PoseEkf ekf;
  const Pose2 a{0, 0, 0}, b{0.1, 0, 0};
  EXPECT_FALSE(ekf.predict(a, b, 0.1));  // not initialised
  ekf.reset({1.0, 2.0, 0.5}, kSmallCov);
  const Eigen::Vector3d mean = ekf.mean();
  const Eigen::Matrix3d cov = ekf.covariance();
  EXPECT_FALSE(ekf.predict({kNan, 0, 0}, b, 0.1));
  EXPECT_FALSE(ekf.predict(a, {0, kInf, 0}, 0.1));
  EXPECT_FALSE(ekf.predict(a, b, -0.1));
  EXPECT_FALSE(ekf.predict(a, b, kNan));
  EXPECT_FALSE(ekf.predict(a, b, kInf));
  EXPECT_EQ(ekf.mean(), mean);
  EXPECT_EQ(ekf.covariance(), cov);
}

// --- Measurement updates. ---

TEST(PoseEkfUpdate, PoseUpdateWrapsTheYawInnovation) {
  PoseEkf ekf;
  ekf.reset({1.0, 1.0, M_PI - 0.05}, kSmallCov);
  // 0.1 rad further round, across the wrap: the innovation is +0.1, not -2 pi + 0.1.
  const UpdateResult r = ekf.updatePose({1.0, 1.0, -M_PI + 0.05}, kSmallCov);
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_EQ(r.dof, 3);
  EXPECT_NEAR(r.innovation(2), 0.1, 1e-12);
  EXPECT_NEAR(r.nis, 0.1 * 0.1 / 0.02, 1e-12);
  // Equal variances: the estimate lands halfway, at yaw = pi, kept in (-pi, pi].
  EXPECT_NEAR(std::fabs(ekf.pose().yaw), M_PI, 1e-12);
  EXPECT_GT(ekf.pose().yaw, -M_PI);
  EXPECT_LE(ekf.pose().yaw, M_PI);
  EXPECT_NEAR(ekf.covariance()(2, 2), 0.005, 1e-12);
}

TEST(PoseEkfUpdate, PoseUpdateFusesByTheCovariances) {
  PoseEkf ekf;
  ekf.reset({0.0, 0.0, 0.0}, Eigen::Vector3d(0.04, 0.01, 0.01).asDiagonal());
  const UpdateResult r =
      ekf.updatePose({0.1, 0.1, 0.0}, Eigen::Vector3d(0.01, 0.04, 0.01).asDiagonal());
  ASSERT_TRUE(r.accepted());
  EXPECT_NEAR(ekf.pose().x, 0.08, 1e-12);  // gain 0.04 / 0.05
  EXPECT_NEAR(ekf.pose().y, 0.02, 1e-12);  // gain 0.01 / 0.05
  EXPECT_NEAR(ekf.covariance()(0, 0), 0.008, 1e-12);
}

TEST(PoseEkfUpdate, AnOutlierPoseIsGatedAndTheStateUntouched) {
  PoseEkf ekf;  // pose_gate_probability 0.999: NIS bound 16.27 for 3 dof
  ekf.reset({0.0, 0.0, 0.0}, kSmallCov);
  const Eigen::Vector3d mean = ekf.mean();
  const Eigen::Matrix3d cov = ekf.covariance();
  const UpdateResult r = ekf.updatePose({2.0, 0.0, 0.0}, kSmallCov);  // teleported 2 m
  EXPECT_EQ(r.status, UpdateStatus::kGated);
  EXPECT_NEAR(r.gate, chiSquareQuantile(0.999, 3), 1e-9);
  EXPECT_NEAR(r.nis, 4.0 / 0.02, 1e-9);
  EXPECT_EQ(ekf.mean(), mean);
  EXPECT_EQ(ekf.covariance(), cov);
}

TEST(PoseEkfUpdate, RefusesBadMeasurementsAndKeepsTheState) {
  PoseEkf ekf;
  EXPECT_EQ(ekf.updatePose({0, 0, 0}, kSmallCov).status, UpdateStatus::kFailed);  // uninitialised
  EXPECT_EQ(ekf.updateRangeBearing({1, 1}, 1.0, 0.0, Eigen::Matrix2d::Identity(), {}).status,
            UpdateStatus::kFailed);
  ekf.reset({0.0, 0.0, 0.0}, kSmallCov);
  const Eigen::Vector3d mean = ekf.mean();
  const Eigen::Matrix3d cov = ekf.covariance();
  Eigen::Matrix3d asymmetric = kSmallCov;
  asymmetric(0, 1) = 0.001;
  Eigen::Matrix3d indefinite = kSmallCov;
  indefinite(2, 2) = -0.01;
  const Eigen::Matrix2d r2 = Eigen::Vector2d(0.01, 0.001).asDiagonal();
  const UpdateResult results[] = {
      ekf.updatePose({kNan, 0, 0}, kSmallCov),
      ekf.updatePose({0, 0, kInf}, kSmallCov),
      ekf.updatePose({0.1, 0, 0}, asymmetric),
      ekf.updatePose({0.1, 0, 0}, indefinite),
      ekf.updatePose({0.1, 0, 0}, kNan * kSmallCov),
      ekf.updateRangeBearing({3, 0}, kNan, 0.0, r2, {}),
      ekf.updateRangeBearing({3, 0}, 3.0, 0.0, r2, {0, kNan, 0}),
      ekf.updateRangeBearing({kInf, 0}, 3.0, 0.0, r2, {}),
      ekf.updateRangeBearing({3, 0}, -1.0, 0.0, r2, {}),
      ekf.updateRangeBearing({3, 0}, 3.0, 0.0, -r2, {}),
      ekf.updateRangeBearing({0.05, 0}, 0.05, 0.0, r2, {}),  // nearer than min_landmark_distance
      ekf.updateBearing({3, 0}, kNan, 0.001, {}),
      ekf.updateBearing({3, 0}, 0.0, 0.0, {}),
      ekf.updateBearing({3, 0}, 0.0, kInf, {}),
      ekf.updateBearing({0.3, 0}, 0.0, 0.001, {0.25, 0, 0}),  // 5 cm from the sensor
  };
  for (const UpdateResult& r : results) {
    EXPECT_EQ(r.status, UpdateStatus::kFailed);
    EXPECT_STRNE(r.reason, "");
    EXPECT_TRUE(std::isnan(r.nis));
  }
  EXPECT_EQ(ekf.mean(), mean);
  EXPECT_EQ(ekf.covariance(), cov);
}

TEST(PoseEkfUpdate, RangeBearingOfAPerfectMeasurementKeepsTheMeanAndShrinksTheCovariance) {
  PoseEkf ekf;
  const Pose2 base{1.0, -1.0, 0.7}, sensor{0.3, -0.1, 0.5};
  const Eigen::Vector2d landmark(4.0, 2.0);
  ekf.reset(base, kSmallCov);
  const Eigen::Vector2d z = trueRangeBearing(base, sensor, landmark);
  const UpdateResult r = ekf.updateRangeBearing(landmark, z(0), z(1),
                                                Eigen::Vector2d(0.01, 0.001).asDiagonal(), sensor);
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_EQ(r.dof, 2);
  EXPECT_NEAR(r.nis, 0.0, 1e-20);
  EXPECT_NEAR((ekf.mean() - vec(base)).norm(), 0.0, 1e-12);
  EXPECT_LT(ekf.covariance().determinant(), 0.5 * kSmallCov.determinant());
  // The same reading taken as if from the base origin is inconsistent with this pose.
  PoseEkf wrong;
  wrong.reset(base, kSmallCov);
  EXPECT_GT(
      wrong.updateRangeBearing(landmark, z(0), z(1), Eigen::Vector2d(0.01, 0.001).asDiagonal(), {})
          .nis,
      1.0);
}

TEST(PoseEkfUpdate, BearingInnovationWrapsForALandmarkBehind) {
  PoseEkf ekf;
  const Pose2 base{0.0, 0.0, 0.0};
  ekf.reset(base, kSmallCov);
  // Landmark straight behind, slightly to the right: predicted bearing -pi + 0.01 ...
  const Eigen::Vector2d landmark(-3.0, -3.0 * std::tan(0.01));
  const double predicted = predictRangeBearing(vec(base), {}, landmark)(1);
  ASSERT_NEAR(predicted, -M_PI + 0.01, 1e-12);
  // ... measured just across, at pi - 0.01: an innovation of -0.02, not 2 pi - 0.02.
  UpdateResult r = ekf.updateBearing(landmark, M_PI - 0.01, 1e-4, {});
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_EQ(r.dof, 1);
  EXPECT_NEAR(r.innovation(0), -0.02, 1e-12);
  EXPECT_LT(r.nis, 5.0);
  r = ekf.updateRangeBearing(landmark, 3.0 / std::cos(0.01), M_PI - 0.01,
                             Eigen::Vector2d(0.01, 1e-4).asDiagonal(), {});
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_LT(std::fabs(r.innovation(1)), 0.05);
}

TEST(PoseEkfUpdate, LandmarksAloneBringAnOffsetEstimateToTheTruth) {
  PoseEkfParams params;
  params.landmark_gate_probability = 1.0;
  PoseEkf ekf(params);
  const Pose2 truth{1.0, 1.0, -2.5}, sensor{0.2, 0.1, -0.4};
  ekf.reset({1.3, 0.8, -2.4}, Eigen::Vector3d(0.1, 0.1, 0.05).asDiagonal());
  const Eigen::Vector2d landmarks[] = {{5, 1}, {-2, 4}, {0, -3}};
  for (int i = 0; i < 30; ++i) {
    for (const Eigen::Vector2d& lm : landmarks) {
      const Eigen::Vector2d z = trueRangeBearing(truth, sensor, lm);
      ASSERT_TRUE(
          ekf.updateRangeBearing(lm, z(0), z(1), Eigen::Vector2d(1e-3, 1e-4).asDiagonal(), sensor)
              .accepted());
    }
  }
  EXPECT_LT(error(truth, ekf.pose()).norm(), 1e-3);
}

// --- Reset and parameters. ---

TEST(PoseEkfReset, ValidatesThePoseAndCovariance) {
  PoseEkf ekf;
  EXPECT_FALSE(ekf.initialised());
  ekf.reset({1.0, 2.0, 4.0}, kSmallCov);  // yaw wrapped on the way in
  EXPECT_TRUE(ekf.initialised());
  EXPECT_NEAR(ekf.pose().yaw, 4.0 - 2.0 * M_PI, 1e-12);
  const Eigen::Vector3d mean = ekf.mean();

  Eigen::Matrix3d asymmetric = kSmallCov;
  asymmetric(1, 0) = 0.005;
  Eigen::Matrix3d singular = kSmallCov;
  singular(2, 2) = 0.0;
  Eigen::Matrix3d with_nan = kSmallCov;
  with_nan(0, 2) = with_nan(2, 0) = kNan;
  EXPECT_THROW(ekf.reset({kNan, 0, 0}, kSmallCov), std::invalid_argument);
  EXPECT_THROW(ekf.reset({0, 0, kInf}, kSmallCov), std::invalid_argument);
  EXPECT_THROW(ekf.reset({0, 0, 0}, asymmetric), std::invalid_argument);
  EXPECT_THROW(ekf.reset({0, 0, 0}, singular), std::invalid_argument);
  EXPECT_THROW(ekf.reset({0, 0, 0}, -kSmallCov), std::invalid_argument);
  EXPECT_THROW(ekf.reset({0, 0, 0}, with_nan), std::invalid_argument);
  EXPECT_EQ(ekf.mean(), mean);
  EXPECT_EQ(ekf.covariance(), kSmallCov);
}

TEST(PoseEkfParams, ValidationNamesTheParameter) {
  const auto expectNamed = [](const PoseEkfParams& p, const std::string& name) {
    try {
      validate(p);
      ADD_FAILURE() << name << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  EXPECT_NO_THROW(validate(PoseEkfParams{}));
  PoseEkfParams p;
  p.motion.alpha3 = -1.0;
  expectNamed(p, "odom_alpha3");
  p = {};
  p.motion.type = whereami::mcl::OdomModelType::kDiff;
  expectNamed(p, "odom_model_type");
  p = {};
  p.position_noise_density = kNan;
  expectNamed(p, "position_noise_density");
  p = {};
  p.yaw_noise_density = -1e-3;
  expectNamed(p, "yaw_noise_density");
  p = {};
  p.pose_gate_probability = 0.0;
  expectNamed(p, "pose_gate_probability");
  p = {};
  p.landmark_gate_probability = 1.5;
  expectNamed(p, "landmark_gate_probability");
  p = {};
  p.min_landmark_distance = 0.0;
  expectNamed(p, "min_landmark_distance");
  PoseEkf ekf;
  p = {};
  p.pose_gate_probability = kNan;
  EXPECT_THROW(ekf.setParams(p), std::invalid_argument);
  EXPECT_EQ(ekf.params().pose_gate_probability, PoseEkfParams{}.pose_gate_probability);
}

// --- Consistency. ---

TEST(PoseEkfConsistency, MeanNeesIsThreeAndMeanNisIsTheDof) {
  // A robot whose true motion is drawn by the MCL's sampler from the same noise model the EKF
  // assumes, seeing landmarks in range and bearing and in bearing only from an offset sensor,
  // and now and then a full pose. If the filter is consistent the NEES e^T P^-1 e is
  // chi-square with 3 dof and each NIS chi-square with its measurement's dof. The bounds are
  // loose (Monte Carlo and linearisation error); a wrong Jacobian sign, a wrong sensor offset,
  // or a standard deviation used as a variance moves these means by far more.
  PoseEkfParams params = noisyParams();
  params.pose_gate_probability = 1.0;  // gating would truncate the NIS statistics
  params.landmark_gate_probability = 1.0;
  const Pose2 sensor{0.2, -0.1, 0.4};
  const Eigen::Vector2d landmarks[] = {{4, 3}, {-3, 4}, {-4, -3}, {3, -4}, {0, 6}};
  const Eigen::Vector2d rb_sd(0.05, 0.03);  // m, rad
  const double bearing_sd = 0.03;           // rad
  const Eigen::Vector3d pose_sd(0.04, 0.04, 0.02);
  const Eigen::Matrix3d P0 = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.03 * 0.03).asDiagonal();
  const Eigen::Matrix3d L0 = Eigen::LLT<Eigen::Matrix3d>(P0).matrixL();

  Rng rng(2024);
  double nees = 0, nis_rb = 0, nis_b = 0, nis_pose = 0;
  int n_nees = 0, n_rb = 0, n_b = 0, n_pose = 0;
  PoseEkf ekf(params);
  for (int run = 0; run < 200; ++run) {
    Pose2 truth{uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -M_PI, M_PI)};
    const Eigen::Vector3d e0 =
        L0 * Eigen::Vector3d(gaussian(rng, 1), gaussian(rng, 1), gaussian(rng, 1));
    ekf.reset({truth.x + e0(0), truth.y + e0(1), truth.yaw + e0(2)}, P0);
    Pose2 odom{2.0, -1.0, 0.5};
    for (int step = 0; step < 60; ++step) {
      Pose2 delta{0.25, gaussian(rng, 0.02), gaussian(rng, 0.15)};
      if (step % 10 == 7) delta = {-0.2, 0.01, 0.1};  // reversing
      if (step % 10 == 3) delta = {0.0, 0.0, 0.4};    // turning on the spot
      const Pose2 next = odom.compose(delta);
      ParticleSet one;
      one.resize(1);
      one.set(0, truth, 1.0);
      whereami::mcl::sampleMotion(params.motion, odom, next, &one, rng);
      truth = one.pose(0);
      ASSERT_TRUE(ekf.predict(odom, next, 0.1));
      odom = next;

      for (int k : {step % 5, (step + 2) % 5}) {
        const Eigen::Vector2d z = trueRangeBearing(truth, sensor, landmarks[k]);
        if (z(0) < 0.5) continue;  // the walk can pass over a landmark: too close to linearise
        const UpdateResult r = ekf.updateRangeBearing(
            landmarks[k], z(0) + gaussian(rng, rb_sd(0)),
            normalizeAngle(z(1) + gaussian(rng, rb_sd(1))), rb_sd.cwiseAbs2().asDiagonal(), sensor);
        ASSERT_TRUE(r.accepted()) << r.reason;
        nis_rb += r.nis;
        ++n_rb;
      }
      if (step % 3 == 0) {
        const Eigen::Vector2d& lm = landmarks[(step + 1) % 5];
        const Eigen::Vector2d rb = trueRangeBearing(truth, sensor, lm);
        if (rb(0) < 0.5) continue;
        const double z = rb(1);
        const UpdateResult r = ekf.updateBearing(lm, normalizeAngle(z + gaussian(rng, bearing_sd)),
                                                 bearing_sd * bearing_sd, sensor);
        ASSERT_TRUE(r.accepted()) << r.reason;
        nis_b += r.nis;
        ++n_b;
      }
      if (step % 4 == 0) {
        const Pose2 z{truth.x + gaussian(rng, pose_sd(0)), truth.y + gaussian(rng, pose_sd(1)),
                      normalizeAngle(truth.yaw + gaussian(rng, pose_sd(2)))};
        const UpdateResult r = ekf.updatePose(z, pose_sd.cwiseAbs2().asDiagonal());
        ASSERT_TRUE(r.accepted()) << r.reason;
        nis_pose += r.nis;
        ++n_pose;
      }
      const Eigen::Vector3d e = error(truth, ekf.pose());
      nees += e.dot(ekf.covariance().inverse() * e);
      ++n_nees;
    }
  }
  nees /= n_nees;
  nis_rb /= n_rb;
  nis_b /= n_b;
  nis_pose /= n_pose;
  RecordProperty("mean_nees", std::to_string(nees));
  EXPECT_GT(nees, 2.6);
  EXPECT_LT(nees, 3.4);
  EXPECT_GT(nis_rb, 1.8);
  EXPECT_LT(nis_rb, 2.2);
  EXPECT_GT(nis_b, 0.85);
  EXPECT_LT(nis_b, 1.15);
  EXPECT_GT(nis_pose, 2.7);
  EXPECT_LT(nis_pose, 3.3);
  std::printf("mean NEES %.3f (3), NIS range-bearing %.3f (2), bearing %.3f (1), pose %.3f (3)\n",
              nees, nis_rb, nis_b, nis_pose);
}
