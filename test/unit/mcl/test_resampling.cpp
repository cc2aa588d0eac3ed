// Systematic resampling (unbiased, low variance) and the KLD-sampling particle count.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "whereami/mcl/kld.hpp"
#include "whereami/mcl/resampling.hpp"

using namespace whereami::mcl;

namespace {

// Particle i at (i, 10 i, 0.1 i) so that a drawn copy tells which particle it came from.
ParticleSet numbered(const std::vector<double>& weights) {
  ParticleSet set;
  set.resize(weights.size());
  for (std::size_t i = 0; i < weights.size(); ++i) {
    set.set(i, {static_cast<double>(i), 10.0 * i, 0.1 * i}, weights[i]);
  }
  return set;
}

// One particle in each of `k` distinct bins (a row along x at bin centres), equal weights.
ParticleSet oneParticlePerBin(std::size_t k, const BinSize& bins) {
  ParticleSet set;
  set.resize(k);
  for (std::size_t i = 0; i < k; ++i) {
    set.set(i, {(i + 0.5) * bins.x, 0.5 * bins.y, 0.5 * bins.yaw}, 1.0 / k);
  }
  return set;
}

}  // namespace

TEST(SystematicResample, UnbiasedAndLowVariance) {
  // 12 random weights, two of them zero, resampled to n = 37 (not the input size).
  Rng wrng(1);
  std::vector<double> w(12);
  for (auto& v : w) v = uniform(wrng, 0.0, 1.0);
  w[0] = 0.0;
  w[7] = 0.0;
  double sum = 0.0;
  for (double v : w) sum += v;
  for (auto& v : w) v /= sum;
  const ParticleSet in = numbered(w);
  const std::size_t n = 37;
  const int reps = 20000;
  std::vector<double> mean(w.size(), 0.0);
  Rng rng(2);
  ParticleSet out;
  for (int r = 0; r < reps; ++r) {
    systematicResample(in, n, rng, &out);
    ASSERT_EQ(out.size(), n);
    std::vector<int> count(w.size(), 0);
    for (std::size_t m = 0; m < n; ++m) {
      const auto i = static_cast<std::size_t>(out.x[m]);
      ASSERT_LT(i, w.size());
      ASSERT_EQ(out.y[m], in.y[i]);
      ASSERT_EQ(out.yaw[m], in.yaw[i]);
      ASSERT_EQ(out.weight[m], 1.0 / n);
      ++count[i];
    }
    for (std::size_t i = 0; i < w.size(); ++i) {
      // Low variance: every single draw gives floor or ceil of n w_i (n w_i is never an
      // integer here, so the two differ).
      const double nw = n * w[i];
      ASSERT_TRUE(count[i] == std::floor(nw) || count[i] == std::ceil(nw))
          << "particle " << i << " count " << count[i] << " n w " << nw;
      mean[i] += count[i];
    }
  }
  for (std::size_t i = 0; i < w.size(); ++i) {
    // Unbiased: E[count] = n w_i. The count is floor(n w_i) + Bernoulli(f), f = frac(n w_i),
    // so its standard error over the repetitions is sqrt(f (1 - f) / reps); allow 5.
    const double nw = n * w[i], f = nw - std::floor(nw);
    EXPECT_NEAR(mean[i] / reps, nw, 5.0 * std::sqrt(f * (1.0 - f) / reps) + 1e-12) << i;
  }
}

TEST(SystematicResample, EdgeCases) {
  Rng rng(3);
  ParticleSet out;
  // One particle carries all the weight.
  systematicResample(numbered({0.0, 0.0, 1.0, 0.0}), 10, rng, &out);
  ASSERT_EQ(out.size(), 10u);
  for (std::size_t m = 0; m < 10; ++m) EXPECT_EQ(out.x[m], 2.0);
  // Zero particles wanted.
  systematicResample(numbered({0.5, 0.5}), 0, rng, &out);
  EXPECT_TRUE(out.empty());
}

TEST(KldSampleCount, OneTightClusterGivesMinParticles) {
  KldParams p;  // max 5000, bins 0.5 m / 10 degrees
  p.min_particles = 100;
  ParticleSet set;
  set.resize(1000);
  Rng rng(4);
  for (std::size_t i = 0; i < set.size(); ++i) {
    set.set(i, {uniform(rng, 0.2, 0.3), uniform(rng, 0.2, 0.3), uniform(rng, 0.03, 0.07)}, 1e-3);
  }
  BinSet bins;
  std::size_t occupied = 0;
  EXPECT_EQ(kldSampleCount(set, p, rng, &bins, &occupied), 100u);
  EXPECT_EQ(occupied, 1u);  // Fox's bound for one bin is 0: the minimum applies
}

TEST(KldSampleCount, GrowsWithTheBinsAndMatchesFoxsBound) {
  KldParams p;
  p.min_particles = 10;
  p.max_particles = 200000;
  const double z = kldQuantile(p.z);
  Rng rng(5);
  BinSet bins;
  std::size_t last = 0;
  for (std::size_t k : {5u, 20u, 100u, 300u}) {
    const ParticleSet set = oneParticlePerBin(k, p.bins);
    std::size_t occupied = 0;
    const std::size_t n = kldSampleCount(set, p, rng, &bins, &occupied);
    // The count stops at the first prefix that meets the bound for the bins it filled; with
    // every bin filled long before, that is ceil(kldBound(k)).
    EXPECT_EQ(occupied, k);
    EXPECT_NEAR(static_cast<double>(n), kldBound(k, p.epsilon, z), 2.0) << k;
    EXPECT_GT(n, last) << k;
    last = n;
  }
}

TEST(KldSampleCount, IsClampedToMinAndMax) {
  KldParams p;
  p.min_particles = 100;
  p.max_particles = 5000;
  Rng rng(6);
  BinSet bins;
  // 2000 bins need ~1.2e5 particles: capped at max_particles.
  ASSERT_GT(kldBound(2000, p.epsilon, kldQuantile(p.z)), 5000.0);
  EXPECT_EQ(kldSampleCount(oneParticlePerBin(2000, p.bins), p, rng, &bins), 5000u);
  // 3 bins need ~460: raised to a min_particles of 2000.
  p.min_particles = 2000;
  EXPECT_EQ(kldSampleCount(oneParticlePerBin(3, p.bins), p, rng, &bins), 2000u);
  // An empty set: the minimum.
  std::size_t occupied = 7;
  EXPECT_EQ(kldSampleCount(ParticleSet{}, p, rng, &bins, &occupied), 2000u);
  EXPECT_EQ(occupied, 0u);
}

TEST(KldSampleCount, AFixedCountSkipsTheBinsButDrawsTheSameRandomNumbers) {
  // min_particles = max_particles: the count is that, with or without filling the bins, and
  // the filter's random numbers go on as if the bins had been filled.
  KldParams p;
  p.min_particles = p.max_particles = 800;
  const ParticleSet set = oneParticlePerBin(300, p.bins);
  BinSet bins;
  Rng skipped(8), counted(8);
  std::size_t occupied = 0;
  EXPECT_EQ(kldSampleCount(set, p, skipped, &bins), 800u);
  EXPECT_EQ(kldSampleCount(set, p, counted, &bins, &occupied), 800u);
  EXPECT_EQ(occupied, 300u);
  EXPECT_EQ(skipped(), counted());
}

TEST(KldSampleCount, CountsWeightNotParticles) {
  // 500 particles in 500 bins, but all the weight on the last one: one bin is occupied.
  KldParams p;
  ParticleSet set = oneParticlePerBin(500, p.bins);
  for (auto& w : set.weight) w = 0.0;
  set.weight.back() = 1.0;
  Rng rng(7);
  BinSet bins;
  std::size_t occupied = 0;
  EXPECT_EQ(kldSampleCount(set, p, rng, &bins, &occupied), p.min_particles);
  EXPECT_EQ(occupied, 1u);
}

TEST(CountBins, CountsDistinctBinsWhateverTheWeight) {
  // x in 3 bins, y in 2, yaw in 2 (0.05 and 0.25 rad with 10-degree bins): 12 bins, each
  // holding several particles, some of zero weight.
  const BinSize s;
  ParticleSet set;
  for (double x : {0.1, 0.6, 1.1}) {
    for (double y : {0.1, 0.7}) {
      for (double yaw : {0.05, 0.25}) {
        for (int r = 0; r < 3; ++r) {
          set.resize(set.size() + 1);
          set.set(set.size() - 1, {x + 0.1 * r, y + 0.1 * r, yaw + 0.01 * r}, r == 0 ? 0.0 : 1.0);
        }
      }
    }
  }
  BinSet bins;
  EXPECT_EQ(countBins(set, s, &bins), 12u);
  EXPECT_EQ(countBins(ParticleSet{}, s, &bins), 0u);
}
