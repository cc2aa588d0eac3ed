// Odometry motion models: the sample mean and covariance of many particles moved by one
// odometry increment against the analytic moments, the increment's decomposition, and the
// parameters' parsing and validation.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "whereami/mcl/motion_model.hpp"

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using namespace whereami::mcl;

namespace {

// Particles per moment test: 5 standard errors of a sample variance are 5 sqrt(2 / N) = 1.6 %
// of the variance, tight enough to tell a variance from a standard deviation or a swapped
// alpha, and the whole file still runs in well under a second.
constexpr std::size_t kN = 200000;

// A particle start pose and an odometry frame deliberately unlike each other and the identity,
// so that a model that mixes up the frames shows.
const Pose2 kStart{1.0, 2.0, 0.7};
const Pose2 kOdomFrom{3.0, -1.0, -1.2};

struct Moments {
  Eigen::Vector3d mean;  ///< x, y and the mean yaw offset from the reference yaw
  Eigen::Matrix3d cov;
};

struct Truth {
  Eigen::Vector3d mean;  ///< x, y, yaw
  Eigen::Matrix3d cov;
};

MotionModelParams alphas(OdomModelType type, double a1, double a2, double a3, double a4,
                         double a5 = 0.0) {
  MotionModelParams p;
  p.type = type;
  p.alpha1 = a1;
  p.alpha2 = a2;
  p.alpha3 = a3;
  p.alpha4 = a4;
  p.alpha5 = a5;
  return p;
}

// Moves kN particles, all at kStart, by the odometry increment kOdomFrom -> kOdomFrom ⊕ rel and
// returns the moments of their end poses (yaw as the wrapped offset from `yaw_ref`).
Moments sampleMoments(const MotionModelParams& params, const Pose2& rel, double yaw_ref,
                      std::uint64_t seed) {
  ParticleSet set;
  set.resize(kN);
  for (std::size_t i = 0; i < kN; ++i) set.set(i, kStart, 1.0 / kN);
  Rng rng(seed);
  sampleMotion(params, kOdomFrom, kOdomFrom.compose(rel), &set, rng);
  Moments m;
  m.mean.setZero();
  for (std::size_t i = 0; i < kN; ++i) {
    m.mean += Eigen::Vector3d(set.x[i], set.y[i], normalizeAngle(set.yaw[i] - yaw_ref));
  }
  m.mean /= static_cast<double>(kN);
  m.cov.setZero();
  for (std::size_t i = 0; i < kN; ++i) {
    const Eigen::Vector3d d =
        Eigen::Vector3d(set.x[i], set.y[i], normalizeAngle(set.yaw[i] - yaw_ref)) - m.mean;
    m.cov += d * d.transpose();
  }
  m.cov /= static_cast<double>(kN - 1);
  return m;
}

// Each moment within 5 standard errors of the truth: sqrt(S_ii / N) for a mean, and
// sqrt((S_ii S_jj + S_ij^2) / N) for a covariance entry of a Gaussian sample. `cov_allowance`
// adds an absolute margin where the truth is only a first-order approximation; a small floor
// absorbs rounding where the truth is exact and deterministic (a zero variance).
void expectMoments(const Moments& m, const Truth& t, double cov_allowance = 0.0) {
  const double n = static_cast<double>(kN);
  for (int i = 0; i < 3; ++i) {
    const double truth = i < 2 ? t.mean(i) : 0.0;  // yaw is measured from the true mean yaw
    EXPECT_NEAR(m.mean(i), truth, 5.0 * std::sqrt(t.cov(i, i) / n) + 1e-9) << "mean " << i;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double se = std::sqrt((t.cov(i, i) * t.cov(j, j) + t.cov(i, j) * t.cov(i, j)) / n);
      EXPECT_NEAR(m.cov(i, j), t.cov(i, j), 5.0 * se + cov_allowance + 1e-12)
          << "cov " << i << "," << j;
    }
  }
}

// Only a displacement along the unit direction `heading` with variance `var`; yaw exact.
Truth alongHeading(double dist, double heading, double var, double yaw) {
  Truth t;
  const Eigen::Vector3d u(std::cos(heading), std::sin(heading), 0.0);
  t.mean = Eigen::Vector3d(kStart.x, kStart.y, yaw) + dist * u;
  t.cov = var * u * u.transpose();
  return t;
}

// Position exact (the start), yaw Gaussian around `yaw` with variance `var`.
Truth yawOnly(double yaw, double var) {
  Truth t;
  t.mean = Eigen::Vector3d(kStart.x, kStart.y, yaw);
  t.cov.setZero();
  t.cov(2, 2) = var;
  return t;
}

// First-order propagation of the diff models' three independent noises (rot1, trans, rot2
// with standard deviations s1, st, s2) through x' = x + T cos(h), y' = y + T sin(h),
// yaw' = yaw + R1 + R2, h = yaw + R1. The mean is exact: T and R1 are independent and
// E[cos(h0 - e)] = cos(h0) exp(-s1^2 / 2) for e ~ N(0, s1^2).
Truth diffFirstOrder(const OdometryIncrement& inc, double s1, double st, double s2) {
  const double h = kStart.yaw + inc.rot1, c = std::cos(h), s = std::sin(h);
  const double shrink = std::exp(-0.5 * s1 * s1);
  Truth t;
  t.mean = Eigen::Vector3d(kStart.x + inc.trans * c * shrink, kStart.y + inc.trans * s * shrink,
                           kStart.yaw + inc.rot1 + inc.rot2);
  Eigen::Matrix3d j;            // d(x', y', yaw') / d(rot1, trans, rot2)
  j << -inc.trans * s, c, 0.0,  //
      inc.trans * c, s, 0.0,    //
      1.0, 0.0, 1.0;
  const Eigen::Vector3d var(s1 * s1, st * st, s2 * s2);
  t.cov = j * var.asDiagonal() * j.transpose();
  return t;
}

// The omni models are linear in their noises: displacement (t + e_t) along the bearing b plus
// e_s across it, yaw + rot + e_r; the moments are exact.
Truth omniExact(double trans, double bearing, double rot, double st, double ss, double sr) {
  const double b = kStart.yaw + bearing;
  const Eigen::Vector2d u(std::cos(b), std::sin(b)), v(-std::sin(b), std::cos(b));
  Truth t;
  t.mean = Eigen::Vector3d(kStart.x + trans * u.x(), kStart.y + trans * u.y(), kStart.yaw + rot);
  t.cov.setZero();
  t.cov.topLeftCorner<2, 2>() = st * st * u * u.transpose() + ss * ss * v * v.transpose();
  t.cov(2, 2) = sr * sr;
  return t;
}

}  // namespace

// --- Exact cases: one noise source at a time. ---

TEST(MotionModel, DiffCorrectedPureTranslationHasVarianceAlpha3TransSquared) {
  const double d = 0.5, a3 = 0.2;  // x ~ N(d, a3 d^2) along the heading: var 0.05
  const auto m =
      sampleMoments(alphas(OdomModelType::kDiffCorrected, 0, 0, a3, 0), {d, 0, 0}, kStart.yaw, 1);
  expectMoments(m, alongHeading(d, kStart.yaw, a3 * d * d, kStart.yaw));
}

TEST(MotionModel, DiffLegacyPureTranslationHasStddevAlpha3TransSquared) {
  const double d = 0.5, a3 = 0.2;  // amcl's legacy model: stddev a3 d^2 = 0.05, var 0.0025
  const auto m = sampleMoments(alphas(OdomModelType::kDiff, 0, 0, a3, 0), {d, 0, 0}, kStart.yaw, 2);
  expectMoments(m, alongHeading(d, kStart.yaw, std::pow(a3 * d * d, 2), kStart.yaw));
}

TEST(MotionModel, DiffCorrectedPureRotationHasVarianceAlpha1RotSquared) {
  // No translation: rot1 = 0, rot2 = theta; only rot2 is noisy, var a1 theta^2 = 0.192.
  const double th = 0.8, a1 = 0.3;
  const auto m = sampleMoments(alphas(OdomModelType::kDiffCorrected, a1, 0, 0, 0), {0, 0, th},
                               kStart.yaw + th, 3);
  expectMoments(m, yawOnly(kStart.yaw + th, a1 * th * th));
}

TEST(MotionModel, DiffLegacyPureRotationHasStddevAlpha1RotSquared) {
  const double th = 0.8, a1 = 0.3;  // stddev a1 theta^2 = 0.192
  const auto m =
      sampleMoments(alphas(OdomModelType::kDiff, a1, 0, 0, 0), {0, 0, th}, kStart.yaw + th, 4);
  expectMoments(m, yawOnly(kStart.yaw + th, std::pow(a1 * th * th, 2)));
}

TEST(MotionModel, DiffCorrectedRotationFromTranslationAlpha2) {
  // A straight drive with only alpha2: rot1 and rot2 each get var a2 d^2, so yaw var 2 a2 d^2.
  const double d = 0.5, a2 = 0.04;
  const auto m =
      sampleMoments(alphas(OdomModelType::kDiffCorrected, 0, a2, 0, 0), {d, 0, 0}, kStart.yaw, 5);
  EXPECT_NEAR(m.cov(2, 2), 2 * a2 * d * d, 5 * 2 * a2 * d * d * std::sqrt(2.0 / kN));
  EXPECT_NEAR(m.mean(2), 0.0, 5 * std::sqrt(2 * a2 * d * d / kN));
}

TEST(MotionModel, DiffCorrectedTranslationFromRotationAlpha4) {
  // A translation below 1 cm is a turn (rot1 = 0); with only alpha4 the translation gets
  // var a4 (rot1^2 + rot2^2) = a4 theta^2 along the start heading, the yaw is exact.
  const double th = 0.6, a4 = 0.05;
  const auto m = sampleMoments(alphas(OdomModelType::kDiffCorrected, 0, 0, 0, a4), {0, 0, th},
                               kStart.yaw + th, 6);
  expectMoments(m, alongHeading(0.0, kStart.yaw, a4 * th * th, kStart.yaw + th));
}

TEST(MotionModel, OmniCorrectedPureTranslationHasVarianceAlpha3TransSquared) {
  const double d = 0.5, a3 = 0.2;
  const auto m =
      sampleMoments(alphas(OdomModelType::kOmniCorrected, 0, 0, a3, 0), {d, 0, 0}, kStart.yaw, 7);
  expectMoments(m, alongHeading(d, kStart.yaw, a3 * d * d, kStart.yaw));
}

TEST(MotionModel, OmniLegacyPureTranslationHasStddevAlpha3TransSquared) {
  const double d = 0.5, a3 = 0.2;
  const auto m = sampleMoments(alphas(OdomModelType::kOmni, 0, 0, a3, 0), {d, 0, 0}, kStart.yaw, 8);
  expectMoments(m, alongHeading(d, kStart.yaw, std::pow(a3 * d * d, 2), kStart.yaw));
}

TEST(MotionModel, OmniCorrectedPureRotationHasVarianceAlpha1RotSquared) {
  const double th = 0.8, a1 = 0.3;
  const auto m = sampleMoments(alphas(OdomModelType::kOmniCorrected, a1, 0, 0, 0), {0, 0, th},
                               kStart.yaw + th, 9);
  expectMoments(m, yawOnly(kStart.yaw + th, a1 * th * th));
}

TEST(MotionModel, OmniLegacyPureRotationUsesAlpha4ForTheRotation) {
  // amcl's legacy omni model: rotation stddev a4 rot^2 + a2 trans^2.
  const double th = 0.8, a4 = 0.3;
  const auto m =
      sampleMoments(alphas(OdomModelType::kOmni, 0, 0, 0, a4), {0, 0, th}, kStart.yaw + th, 10);
  expectMoments(m, yawOnly(kStart.yaw + th, std::pow(a4 * th * th, 2)));
}

TEST(MotionModel, OmniLegacyPureRotationWithAlpha1MovesThePositionOnly) {
  // Legacy omni: translation and strafe stddev both a1 rot^2, the yaw exact.
  const double th = 0.8, a1 = 0.3, sd = a1 * th * th;
  const auto m =
      sampleMoments(alphas(OdomModelType::kOmni, a1, 0, 0, 0), {0, 0, th}, kStart.yaw + th, 11);
  expectMoments(m, omniExact(0.0, 0.0, th, sd, sd, 0.0));
}

TEST(MotionModel, OmniStrafeNoiseIsAcrossTheDirectionOfTravel) {
  // A sideways move (bearing +pi/2 in the robot frame) with only alpha5: the noise is along
  // the robot's heading, var a5 d^2 (corrected) or stddev a5 d^2 (legacy).
  const double d = 0.6, a5 = 0.1;
  const auto mc = sampleMoments(alphas(OdomModelType::kOmniCorrected, 0, 0, 0, 0, a5), {0, d, 0},
                                kStart.yaw, 12);
  expectMoments(mc, omniExact(d, M_PI / 2, 0.0, 0.0, std::sqrt(a5) * d, 0.0));
  const auto ml =
      sampleMoments(alphas(OdomModelType::kOmni, 0, 0, 0, 0, a5), {0, d, 0}, kStart.yaw, 13);
  expectMoments(ml, omniExact(d, M_PI / 2, 0.0, 0.0, a5 * d * d, 0.0));
}

// --- A general increment: all noises at once. ---

TEST(MotionModel, DiffCorrectedGeneralIncrementMatchesFirstOrderPropagation) {
  const Pose2 rel{0.4, 0.15, 0.5};
  const OdometryIncrement inc = decompose(kOdomFrom, kOdomFrom.compose(rel));
  const double a1 = 0.005, a2 = 0.0025, a3 = 0.03, a4 = 0.01;
  const double r1 = inc.rot1, r2 = inc.rot2, t = inc.trans;
  const double s1 = std::sqrt(a1 * r1 * r1 + a2 * t * t);
  const double st = std::sqrt(a3 * t * t + a4 * (r1 * r1 + r2 * r2));
  const double s2 = std::sqrt(a1 * r2 * r2 + a2 * t * t);
  const Truth truth = diffFirstOrder(inc, s1, st, s2);
  const auto m =
      sampleMoments(alphas(OdomModelType::kDiffCorrected, a1, a2, a3, a4), rel, truth.mean(2), 14);
  // The linearisation neglects terms of relative size ~s1^2 (~0.1 %): allow 2 s1^2 of the
  // largest variance on top of the statistical error.
  expectMoments(m, truth, 2 * s1 * s1 * truth.cov.diagonal().maxCoeff());
}

TEST(MotionModel, DiffLegacyGeneralIncrementMatchesFirstOrderPropagation) {
  const Pose2 rel{0.4, 0.15, 0.5};
  const OdometryIncrement inc = decompose(kOdomFrom, kOdomFrom.compose(rel));
  const double a1 = 0.1, a2 = 0.1, a3 = 0.3, a4 = 0.2;
  const double r1 = inc.rot1, r2 = inc.rot2, t = inc.trans;
  const double s1 = a1 * r1 * r1 + a2 * t * t;  // the expressions are the stddevs
  const double st = a3 * t * t + a4 * (r1 * r1 + r2 * r2);
  const double s2 = a1 * r2 * r2 + a2 * t * t;
  const Truth truth = diffFirstOrder(inc, s1, st, s2);
  const auto m =
      sampleMoments(alphas(OdomModelType::kDiff, a1, a2, a3, a4), rel, truth.mean(2), 15);
  expectMoments(m, truth, 2 * s1 * s1 * truth.cov.diagonal().maxCoeff());
}

TEST(MotionModel, OmniCorrectedGeneralIncrementIsExact) {
  const Pose2 rel{0.4, 0.15, 0.5};
  const double t = std::hypot(rel.x, rel.y), bearing = std::atan2(rel.y, rel.x), r = rel.yaw;
  const double a1 = 0.02, a2 = 0.01, a3 = 0.03, a4 = 0.01, a5 = 0.02;
  // Variances: trans a3 t^2 + a4 r^2, rotation a1 r^2 + a2 t^2, strafe a4 r^2 + a5 t^2.
  const Truth truth =
      omniExact(t, bearing, r, std::sqrt(a3 * t * t + a4 * r * r),
                std::sqrt(a4 * r * r + a5 * t * t), std::sqrt(a1 * r * r + a2 * t * t));
  const auto m = sampleMoments(alphas(OdomModelType::kOmniCorrected, a1, a2, a3, a4, a5), rel,
                               truth.mean(2), 16);
  expectMoments(m, truth);
}

TEST(MotionModel, OmniLegacyGeneralIncrementIsExact) {
  const Pose2 rel{0.4, 0.15, 0.5};
  const double t = std::hypot(rel.x, rel.y), bearing = std::atan2(rel.y, rel.x), r = rel.yaw;
  const double a1 = 0.1, a2 = 0.2, a3 = 0.3, a4 = 0.2, a5 = 0.2;
  // amcl's legacy omni stddevs: trans a3 t^2 + a1 r^2, rotation a4 r^2 + a2 t^2, strafe
  // a1 r^2 + a5 t^2.
  const Truth truth = omniExact(t, bearing, r, a3 * t * t + a1 * r * r, a1 * r * r + a5 * t * t,
                                a4 * r * r + a2 * t * t);
  const auto m =
      sampleMoments(alphas(OdomModelType::kOmni, a1, a2, a3, a4, a5), rel, truth.mean(2), 17);
  expectMoments(m, truth);
}

TEST(MotionModel, ZeroAlphasMoveEveryParticleExactly) {
  for (auto type : {OdomModelType::kDiff, OdomModelType::kDiffCorrected, OdomModelType::kOmni,
                    OdomModelType::kOmniCorrected}) {
    ParticleSet set;
    set.resize(3);
    set.set(0, kStart, 1.0);
    set.set(1, {-2.0, 0.5, 3.0}, 1.0);
    set.set(2, {0.0, 0.0, -M_PI / 2}, 1.0);
    const ParticleSet before = set;
    const Pose2 rel{0.4, 0.15, 0.5};
    Rng rng(18);
    sampleMotion(alphas(type, 0, 0, 0, 0, 0), kOdomFrom, kOdomFrom.compose(rel), &set, rng);
    for (std::size_t i = 0; i < set.size(); ++i) {
      // Each particle moves by the same increment in its own frame.
      const Pose2 expected = before.pose(i).compose(rel);
      EXPECT_NEAR(set.x[i], expected.x, 1e-12) << toString(type);
      EXPECT_NEAR(set.y[i], expected.y, 1e-12) << toString(type);
      EXPECT_NEAR(normalizeAngle(set.yaw[i] - expected.yaw), 0.0, 1e-12) << toString(type);
    }
  }
}

// --- decompose() and the backwards-driving noise. ---

TEST(Decompose, ForwardIncrement) {
  const Pose2 from{1.0, 1.0, 0.3};
  // Heading 0.3 + 0.2 for 0.5 m, then end at yaw 0.9: rot1 0.2, trans 0.5, rot2 0.4.
  const Pose2 to{1.0 + 0.5 * std::cos(0.5), 1.0 + 0.5 * std::sin(0.5), 0.9};
  const OdometryIncrement inc = decompose(from, to);
  EXPECT_NEAR(inc.rot1, 0.2, 1e-12);
  EXPECT_NEAR(inc.trans, 0.5, 1e-12);
  EXPECT_NEAR(inc.rot2, 0.4, 1e-12);
}

TEST(Decompose, BackwardsMotionHasRot1NearPi) {
  const Pose2 from{0.0, 0.0, 0.4};
  const OdometryIncrement inc = decompose(from, from.compose({-0.5, 0.0, 0.0}));
  EXPECT_NEAR(std::fabs(inc.rot1), M_PI, 1e-12);
  EXPECT_NEAR(inc.trans, 0.5, 1e-12);
  EXPECT_NEAR(normalizeAngle(inc.rot1 + inc.rot2), 0.0, 1e-12);  // no net turn
}

TEST(Decompose, BelowOneCentimetreTheFirstRotationIsZero) {
  const Pose2 from{0.0, 0.0, 0.5};
  // 9.2 mm towards 49 degrees: a turn, rot1 = 0 and rot2 the whole 0.4 rad.
  OdometryIncrement inc = decompose(from, {0.006, 0.007, 0.9});
  EXPECT_EQ(inc.rot1, 0.0);
  EXPECT_NEAR(inc.rot2, 0.4, 1e-12);
  EXPECT_NEAR(inc.trans, std::hypot(0.006, 0.007), 1e-15);
  // 1.1 cm: the direction of travel counts.
  inc = decompose(from, {0.011, 0.0, 0.9});
  EXPECT_NEAR(inc.rot1, -0.5, 1e-12);
  EXPECT_NEAR(inc.rot2, 0.9, 1e-12);
}

TEST(MotionModel, StraightBackwardsIsNoNoisierThanStraightForwards) {
  // Only the rotation-driven alphas: a straight drive (forwards or backwards, rot1 = 0 or pi)
  // has min(|a|, |a - pi|) = 0 for both rotations, so every particle moves exactly.
  for (double d : {0.5, -0.5}) {
    const auto m = sampleMoments(alphas(OdomModelType::kDiffCorrected, 0.5, 0, 0, 0.5), {d, 0, 0},
                                 kStart.yaw, 19);
    expectMoments(m, alongHeading(d, kStart.yaw, 0.0, kStart.yaw));
  }
}

TEST(MotionModel, BackwardsAtAnAngleUsesTheAngleFromStraightBackwards) {
  // Backwards towards 0.3 rad off straight back, ending at the start yaw: rot1 = 0.3 - pi,
  // rot2 = pi - 0.3; each enters the noise as 0.3, so yaw var = 2 a1 0.3^2 (yaw' is linear
  // in the rotation noises, so this is exact). Using |rot1| would give ~8 times more.
  const double a1 = 0.2, var = 2 * a1 * 0.09;
  const Pose2 rel{-0.5 * std::cos(0.3), -0.5 * std::sin(0.3), 0.0};
  const auto m =
      sampleMoments(alphas(OdomModelType::kDiffCorrected, a1, 0, 0, 0), rel, kStart.yaw, 20);
  EXPECT_NEAR(m.cov(2, 2), var, 5 * var * std::sqrt(2.0 / kN));
  EXPECT_NEAR(m.mean(2), 0.0, 5 * std::sqrt(var / kN));
}

// --- Names and validation. ---

TEST(MotionModelParams, ParseAndToStringRoundTrip) {
  for (auto type : {OdomModelType::kDiff, OdomModelType::kOmni, OdomModelType::kDiffCorrected,
                    OdomModelType::kOmniCorrected}) {
    OdomModelType parsed =
        type == OdomModelType::kDiff ? OdomModelType::kOmni : OdomModelType::kDiff;
    ASSERT_TRUE(parseOdomModelType(toString(type), &parsed)) << toString(type);
    EXPECT_EQ(parsed, type);
  }
  EXPECT_EQ(toString(OdomModelType::kDiffCorrected), "diff-corrected");
  EXPECT_EQ(toString(OdomModelType::kOmniCorrected), "omni-corrected");
  OdomModelType t = OdomModelType::kDiff;
  EXPECT_FALSE(parseOdomModelType("omni_corrected", &t));
  EXPECT_FALSE(parseOdomModelType("Diff", &t));
  EXPECT_FALSE(parseOdomModelType("", &t));
}

TEST(MotionModelParams, ValidateRejectsNegativeAndNonFiniteAlphas) {
  EXPECT_NO_THROW(validate(MotionModelParams{}));
  EXPECT_NO_THROW(validate(alphas(OdomModelType::kDiff, 0, 0, 0, 0, 0)));
  for (int i = 0; i < 5; ++i) {
    for (double bad : {-0.01, std::numeric_limits<double>::quiet_NaN(),
                       std::numeric_limits<double>::infinity()}) {
      MotionModelParams p;
      double* a[] = {&p.alpha1, &p.alpha2, &p.alpha3, &p.alpha4, &p.alpha5};
      *a[i] = bad;
      try {
        validate(p);
        ADD_FAILURE() << "alpha" << i + 1 << " = " << bad << " accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("odom_alpha" + std::to_string(i + 1)),
                  std::string::npos)
            << e.what();
      }
    }
  }
}
