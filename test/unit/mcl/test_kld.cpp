// KLD sampling helpers: the normal quantile, kld_z's meaning, Fox's bound, the pose-space bins
// and the bin set.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "whereami/mcl/kld.hpp"
#include "whereami/mcl/random.hpp"

using namespace whereami::mcl;

TEST(NormalQuantile, KnownValues) {
  // Reference values: Python's statistics.NormalDist().inv_cdf (Wichura's AS 241).
  EXPECT_NEAR(normalQuantile(0.5), 0.0, 1e-12);
  EXPECT_NEAR(normalQuantile(0.99), 2.326347874040841, 1e-9);
  EXPECT_NEAR(normalQuantile(0.975), 1.959963984540054, 1e-9);
  EXPECT_NEAR(normalQuantile(0.9), 1.2815515655446008, 1e-9);
  EXPECT_NEAR(normalQuantile(0.7), 0.5244005127080407, 1e-9);
  EXPECT_NEAR(normalQuantile(1e-10), -6.361340902404056, 1e-7);
}

TEST(NormalQuantile, IsAntisymmetric) {
  for (double p : {0.501, 0.6, 0.75, 0.9, 0.99, 0.999, 0.999999}) {
    EXPECT_NEAR(normalQuantile(p), -normalQuantile(1.0 - p), 1e-9) << p;
    EXPECT_GT(normalQuantile(p), 0.0) << p;
  }
}

TEST(NormalQuantile, RejectsProbabilitiesOutsideTheOpenUnitInterval) {
  for (double p : {0.0, 1.0, -0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_THROW(normalQuantile(p), std::invalid_argument) << p;
  }
}

// Regression: a logistic starting guess for p below ~1e-29 lay so deep in the tail that the
// normal pdf underflowed and the guess itself came back (-40.6 for 1e-30); the tails now start
// from -sqrt(-2 log p).
TEST(NormalQuantile, DeepTailsAsDocumented) {
  EXPECT_NEAR(normalQuantile(1e-30), -11.464024688443617, 1e-6);
  EXPECT_NEAR(normalQuantile(1e-100), -21.27345356096532, 1e-6);  // mpmath
}

TEST(KldQuantile, ProbabilitiesBecomeQuantilesAndQuantilesStay) {
  EXPECT_DOUBLE_EQ(kldQuantile(0.99), normalQuantile(0.99));
  EXPECT_DOUBLE_EQ(kldQuantile(0.5), 0.0);
  EXPECT_DOUBLE_EQ(kldQuantile(2.5), 2.5);
  EXPECT_DOUBLE_EQ(kldQuantile(1.0), 1.0);
  for (double z : {0.0, -0.5, -3.0, std::numeric_limits<double>::quiet_NaN(),
                   std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(kldQuantile(z), std::invalid_argument) << z;
  }
}

TEST(KldBound, MatchesFoxsFormula) {
  // n = (k - 1) / (2 eps) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z)^3, written out
  // here independently of the implementation.
  for (double eps : {0.01, 0.05, 0.2}) {
    for (double z : {1.0, 2.326347874040841, 3.0}) {
      for (std::size_t k : {2u, 3u, 10u, 57u, 1000u, 100000u}) {
        const double dof = static_cast<double>(k) - 1.0;
        const double expected =
            dof / (2.0 * eps) *
            std::pow(1.0 - 2.0 / (9.0 * dof) + std::sqrt(2.0 / (9.0 * dof)) * z, 3.0);
        EXPECT_NEAR(kldBound(k, eps, z), expected, 1e-9 * expected) << k << " " << eps;
      }
    }
  }
  EXPECT_EQ(kldBound(0, 0.01, 2.33), 0.0);
  EXPECT_EQ(kldBound(1, 0.01, 2.33), 0.0);
}

TEST(KldBound, ApproximatesTheChiSquareQuantile) {
  // The bound is chi^2_{k-1, 1-delta} / (2 eps). chi^2_{100, 0.99} = 135.8067 and
  // chi^2_{10, 0.99} = 23.2093 (mpmath); Wilson-Hilferty is within 1e-4 and 2e-3 of them.
  const double z = normalQuantile(0.99);
  EXPECT_NEAR(kldBound(101, 0.05, z) * 2 * 0.05, 135.806723, 135.8 * 2e-4);
  EXPECT_NEAR(kldBound(11, 0.05, z) * 2 * 0.05, 23.209251, 23.2 * 2e-3);
  // Increasing in k.
  double last = 0.0;
  for (std::size_t k = 2; k < 200; ++k) {
    const double b = kldBound(k, 0.05, z);
    EXPECT_GT(b, last) << k;
    last = b;
  }
}

TEST(BinKey, PositionBinsAreFloorOfCoordinateOverSize) {
  const BinSize s;  // 0.5 m, 0.5 m, 10 degrees
  EXPECT_EQ(binKey(0.01, 0.2, 0.0, s), binKey(0.49, 0.01, 0.05, s));
  EXPECT_NE(binKey(0.49, 0.2, 0.0, s), binKey(0.51, 0.2, 0.0, s));
  EXPECT_NE(binKey(0.01, 0.2, 0.0, s), binKey(-0.01, 0.2, 0.0, s));  // floor, not truncation
  EXPECT_NE(binKey(0.2, 0.01, 0.0, s), binKey(0.2, -0.01, 0.0, s));
  EXPECT_EQ(neighbourKey(binKey(0.01, 0.2, 0.0, s), -1, 0, 0, s), binKey(-0.01, 0.2, 0.0, s));
  EXPECT_EQ(neighbourKey(binKey(0.2, -0.01, 0.0, s), 0, 1, 0, s), binKey(0.2, 0.01, 0.0, s));
  // x and y are not interchangeable, far coordinates are fine.
  EXPECT_NE(binKey(1.0, 0.0, 0.0, s), binKey(0.0, 1.0, 0.0, s));
  EXPECT_NE(binKey(-1000.0, 2000.0, 0.0, s), binKey(-1000.0, -2000.0, 0.0, s));
  EXPECT_EQ(neighbourKey(binKey(-1000.2, 2000.2, 1.0, s), 2, -3, 0, s),
            binKey(-1000.2 + 1.0, 2000.2 - 1.5, 1.0, s));
}

TEST(BinKey, YawWrapsRound) {
  const BinSize s;  // 36 yaw bins of 10 degrees
  EXPECT_EQ(binKey(0, 0, M_PI, s), binKey(0, 0, -M_PI, s));
  EXPECT_EQ(binKey(0, 0, 3 * M_PI, s), binKey(0, 0, M_PI, s));
  EXPECT_EQ(binKey(0, 0, 0.1 + 2 * M_PI, s), binKey(0, 0, 0.1, s));
  // 36 distinct bins over a turn, bin centres -pi + (k + 1/2) 10 degrees.
  const double w = 10.0 * M_PI / 180.0;
  std::vector<std::uint64_t> keys;
  for (int k = 0; k < 36; ++k) keys.push_back(binKey(0, 0, -M_PI + (k + 0.5) * w, s));
  for (int a = 0; a < 36; ++a) {
    for (int b = a + 1; b < 36; ++b) EXPECT_NE(keys[a], keys[b]) << a << " " << b;
    // neighbourKey steps one bin, wrapping from the last to the first and back.
    EXPECT_EQ(neighbourKey(keys[a], 0, 0, 1, s), keys[(a + 1) % 36]) << a;
    EXPECT_EQ(neighbourKey(keys[a], 0, 0, -1, s), keys[(a + 35) % 36]) << a;
  }
  // Just below pi and just above -pi are neighbours across the wrap.
  EXPECT_EQ(neighbourKey(binKey(0, 0, M_PI - 1e-6, s), 0, 0, 1, s), binKey(0, 0, -M_PI + 1e-6, s));
  EXPECT_EQ(neighbourKey(binKey(0, 0, -M_PI + 1e-6, s), 0, 0, -1, s), binKey(0, 0, M_PI - 1e-6, s));
}

TEST(BinSet, InsertFindAndDenseIds) {
  BinSet set(8);
  EXPECT_EQ(set.size(), 0u);
  EXPECT_EQ(set.find(42), -1);
  EXPECT_TRUE(set.insert(42));
  EXPECT_FALSE(set.insert(42));
  EXPECT_EQ(set.id(7), 1u);
  EXPECT_EQ(set.id(42), 0u);
  EXPECT_EQ(set.find(7), 1);
  EXPECT_EQ(set.find(42), 0);
  EXPECT_EQ(set.find(8), -1);
  EXPECT_EQ(set.size(), 2u);
  EXPECT_EQ(set.keys(), (std::vector<std::uint64_t>{42, 7}));
  set.reset(8);
  EXPECT_EQ(set.size(), 0u);
  EXPECT_EQ(set.find(42), -1);
  EXPECT_TRUE(set.keys().empty());
}

TEST(BinSet, GrowsPastItsInitialCapacity) {
  BinSet set(4);  // 64 slots
  Rng rng(1);
  std::vector<std::uint64_t> keys;
  for (int i = 0; i < 20000; ++i) {
    const std::uint64_t k = rng() >> 1;  // arbitrary 63-bit keys (never the empty marker)
    if (set.find(k) >= 0) continue;
    ASSERT_EQ(set.id(k), keys.size());
    keys.push_back(k);
  }
  ASSERT_EQ(set.size(), keys.size());
  EXPECT_EQ(set.keys(), keys);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    ASSERT_EQ(set.find(keys[i]), static_cast<long>(i));
    ASSERT_FALSE(set.insert(keys[i]));
  }
  // Sequential keys (the worst case for a poor hash with linear probing) as well.
  BinSet seq(1);
  for (std::uint64_t k = 0; k < 5000; ++k) ASSERT_TRUE(seq.insert(k));
  for (std::uint64_t k = 0; k < 5000; ++k) ASSERT_EQ(seq.find(k), static_cast<long>(k));
  EXPECT_EQ(seq.find(5000), -1);
}
