// Clustering of the particle set into pose hypotheses and their statistics.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <random>

#include "whereami/mcl/clustering.hpp"
#include "whereami/mcl/random.hpp"

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
using namespace whereami::mcl;

namespace {

// Append n particles drawn from N(mean, cov) (yaw wrapped), each of weight w.
void addGaussian(ParticleSet* set, std::size_t n, const Pose2& mean, const Eigen::Matrix3d& cov,
                 double w, Rng& rng) {
  const Eigen::Matrix3d l = cov.llt().matrixL();
  std::normal_distribution<double> normal;
  const std::size_t start = set->size();
  set->resize(start + n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = l * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    set->set(start + i, {mean.x + d.x(), mean.y + d.y(), normalizeAngle(mean.yaw + d.z())}, w);
  }
}

Eigen::Matrix3d diag(double sx, double sy, double syaw) {
  return Eigen::Vector3d(sx * sx, sy * sy, syaw * syaw).asDiagonal();
}

// 5 standard errors of a sample covariance entry of n Gaussian draws.
double covTolerance(const Eigen::Matrix3d& c, int i, int j, std::size_t n) {
  return 5.0 * std::sqrt((c(i, i) * c(j, j) + c(i, j) * c(i, j)) / static_cast<double>(n));
}

}  // namespace

TEST(Clustering, TwoSeparatedBlobsHeavierFirst) {
  // 300 particles at (4, 3, -2) and 700 at (1, 1, 0.5), every weight 1/1000: weights 0.3 and
  // 0.7. Spreads (0.05 m, 0.03 rad) are under a bin (0.5 m, 0.17 rad) even at 5 sigma, so each
  // blob's bins touch; the blobs are 6 bins apart.
  Rng rng(1);
  ParticleSet set;
  const Eigen::Matrix3d c = diag(0.05, 0.05, 0.03);
  addGaussian(&set, 300, {4.0, 3.0, -2.0}, c, 1e-3, rng);
  addGaussian(&set, 700, {1.0, 1.0, 0.5}, c, 1e-3, rng);
  BinSet bins;
  const auto clusters = clusterParticles(set, BinSize{}, &bins);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_NEAR(clusters[0].weight, 0.7, 1e-12);
  EXPECT_NEAR(clusters[1].weight, 0.3, 1e-12);
  EXPECT_EQ(clusters[0].count, 700u);
  EXPECT_EQ(clusters[1].count, 300u);
  // Sample means: within 5 sigma / sqrt(n).
  EXPECT_NEAR(clusters[0].mean.x, 1.0, 5 * 0.05 / std::sqrt(700.0));
  EXPECT_NEAR(clusters[0].mean.y, 1.0, 5 * 0.05 / std::sqrt(700.0));
  EXPECT_NEAR(clusters[0].mean.yaw, 0.5, 5 * 0.03 / std::sqrt(700.0));
  EXPECT_NEAR(clusters[1].mean.x, 4.0, 5 * 0.05 / std::sqrt(300.0));
  EXPECT_NEAR(clusters[1].mean.y, 3.0, 5 * 0.05 / std::sqrt(300.0));
  EXPECT_NEAR(clusters[1].mean.yaw, -2.0, 5 * 0.03 / std::sqrt(300.0));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(clusters[0].covariance(i, i), c(i, i), covTolerance(c, i, i, 700));
    EXPECT_NEAR(clusters[1].covariance(i, i), c(i, i), covTolerance(c, i, i, 300));
  }
}

TEST(Clustering, ABlobAcrossYawPlusMinusPiIsOneCluster) {
  // Yaw pi +- 0.05 rad: half the particles near +pi, half near -pi; the yaw bins wrap round.
  Rng rng(2);
  ParticleSet set;
  const Eigen::Matrix3d c = diag(0.05, 0.05, 0.05);
  addGaussian(&set, 1000, {2.0, 2.0, M_PI}, c, 1e-3, rng);
  int positive = 0;
  for (double y : set.yaw) positive += y > 0.0;
  ASSERT_GT(positive, 400);
  ASSERT_LT(positive, 600);
  BinSet bins;
  const auto clusters = clusterParticles(set, BinSize{}, &bins);
  ASSERT_EQ(clusters.size(), 1u);
  EXPECT_NEAR(clusters[0].weight, 1.0, 1e-12);
  // The circular mean is near pi (not near 0, the arithmetic mean of +-pi).
  EXPECT_NEAR(normalizeAngle(clusters[0].mean.yaw - M_PI), 0.0, 5 * 0.05 / std::sqrt(1000.0));
  EXPECT_NEAR(clusters[0].covariance(2, 2), 0.0025, covTolerance(c, 2, 2, 1000));
}

TEST(Clustering, CovarianceOfAKnownGaussian) {
  // Correlated x, y, yaw; bins of 2 m / 1 rad hold the whole cloud (5 sigma < a bin) in one
  // cluster. Both the cluster and the whole-set statistics estimate the true covariance.
  Eigen::Matrix3d cov;
  cov << 0.04, 0.012, 0.003,  //
      0.012, 0.01, -0.002,    //
      0.003, -0.002, 0.0025;
  const std::size_t n = 20000;
  Rng rng(3);
  ParticleSet set;
  addGaussian(&set, n, {-1.0, 0.5, 1.0}, cov, 1.0 / n, rng);
  BinSize big;
  big.x = big.y = 2.0;
  big.yaw = 1.0;
  BinSet bins;
  const auto clusters = clusterParticles(set, big, &bins);
  ASSERT_EQ(clusters.size(), 1u);
  const Cluster whole = wholeSetStatistics(set);
  for (const Cluster* c : {&clusters[0], &whole}) {
    EXPECT_NEAR(c->weight, 1.0, 1e-9);
    EXPECT_EQ(c->count, n);
    EXPECT_NEAR(c->mean.x, -1.0, 5 * 0.2 / std::sqrt(n));
    EXPECT_NEAR(c->mean.y, 0.5, 5 * 0.1 / std::sqrt(n));
    EXPECT_NEAR(c->mean.yaw, 1.0, 5 * 0.05 / std::sqrt(n));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        EXPECT_NEAR(c->covariance(i, j), cov(i, j), covTolerance(cov, i, j, n)) << i << j;
      }
    }
  }
}

TEST(Clustering, WholeSetStatisticsWeightedExactly) {
  // Two particles: (0, 0, 3.0) weight 0.25 and (4, 2, -3.0) weight 0.75.
  // mean x = 3, mean y = 1.5; var x = 0.25 * 9 + 0.75 * 1 = 3, var y = 0.25 * 2.25 + 0.75 *
  // 0.25 = 0.75, cov xy = 0.25 * (-3)(-1.5) + 0.75 * 1 * 0.5 = 1.5.
  // Yaw: the circular mean of 3.0 and -3.0 (weights 1/4, 3/4) is atan2(-0.5 sin 3, cos 3),
  // about -pi + 0.07; the deviations wrap across +-pi.
  ParticleSet set;
  set.resize(2);
  set.set(0, {0.0, 0.0, 3.0}, 0.25);
  set.set(1, {4.0, 2.0, -3.0}, 0.75);
  const Cluster c = wholeSetStatistics(set);
  const double mean_yaw = std::atan2(0.25 * std::sin(3.0) + 0.75 * std::sin(-3.0), std::cos(3.0));
  EXPECT_NEAR(c.weight, 1.0, 1e-15);
  EXPECT_EQ(c.count, 2u);
  EXPECT_NEAR(c.mean.x, 3.0, 1e-12);
  EXPECT_NEAR(c.mean.y, 1.5, 1e-12);
  EXPECT_NEAR(c.mean.yaw, mean_yaw, 1e-12);
  EXPECT_NEAR(c.covariance(0, 0), 3.0, 1e-12);
  EXPECT_NEAR(c.covariance(1, 1), 0.75, 1e-12);
  EXPECT_NEAR(c.covariance(0, 1), 1.5, 1e-12);
  EXPECT_NEAR(c.covariance(1, 0), 1.5, 1e-12);
  const double d0 = normalizeAngle(3.0 - mean_yaw), d1 = normalizeAngle(-3.0 - mean_yaw);
  EXPECT_LT(std::fabs(d0), 0.3);  // wrapped, not ~6 rad
  EXPECT_NEAR(c.covariance(2, 2), 0.25 * d0 * d0 + 0.75 * d1 * d1, 1e-12);
  EXPECT_NEAR(c.covariance(0, 2), 0.25 * (0.0 - 3.0) * d0 + 0.75 * (4.0 - 3.0) * d1, 1e-12);
}

TEST(Clustering, EmptySetAndTouchingBins) {
  BinSet bins;
  EXPECT_TRUE(clusterParticles(ParticleSet{}, BinSize{}, &bins).empty());
  // Three particles in diagonally touching bins form one cluster; a fourth two bins away
  // from all of them (in yaw only) is its own.
  const BinSize s;
  ParticleSet set;
  set.resize(4);
  set.set(0, {0.25, 0.25, 0.05}, 0.25);
  set.set(1, {0.75, 0.75, 0.05 + s.yaw}, 0.25);      // +1, +1, +1 bins
  set.set(2, {1.25, 0.25, 0.05}, 0.25);              // +2, 0, 0: touches particle 1 only
  set.set(3, {0.25, 0.25, 0.05 + 3 * s.yaw}, 0.25);  // +3 yaw bins from 0, 2 from 1
  const auto clusters = clusterParticles(set, s, &bins);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_EQ(clusters[0].count, 3u);
  EXPECT_NEAR(clusters[0].weight, 0.75, 1e-15);
  EXPECT_EQ(clusters[1].count, 1u);
  EXPECT_NEAR(clusters[1].mean.yaw, 0.05 + 3 * s.yaw, 1e-12);
}
