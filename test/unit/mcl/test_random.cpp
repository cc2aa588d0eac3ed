// mcl::standardNormal, the ziggurat: its tables, moments, distribution (Kolmogorov-Smirnov)
// and tails against the normal's, on a seeded generator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "whereami/mcl/random.hpp"

using namespace whereami::mcl;

namespace {
double normalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
}  // namespace

TEST(Ziggurat, StripsHaveTheCommonAreaAndTheTopOneEndsAtThePeak) {
  const auto& z = detail::ziggurat();
  const auto f = [](double x) { return std::exp(-0.5 * x * x); };
  // The base strip: the rectangle under f(r) plus the tail beyond r.
  const double tail = std::sqrt(M_PI / 2.0) * std::erfc(detail::Ziggurat::kR / std::sqrt(2.0));
  EXPECT_NEAR(detail::Ziggurat::kR * f(detail::Ziggurat::kR) + tail, detail::Ziggurat::kArea,
              1e-12);
  for (int i = 1; i < detail::Ziggurat::kLayers - 1; ++i) {
    EXPECT_GT(z.edge[i], z.edge[i + 1]) << i;
    EXPECT_NEAR(z.edge[i] * (f(z.edge[i + 1]) - f(z.edge[i])), detail::Ziggurat::kArea, 1e-12)
        << "strip " << i;
  }
  // The top strip, of width edge[127], reaches from f(edge[127]) to the peak f(0) = 1.
  const int top = detail::Ziggurat::kLayers - 1;
  EXPECT_NEAR(z.edge[top] * (1.0 - f(z.edge[top])), detail::Ziggurat::kArea, 1e-9);
}

TEST(Ziggurat, DrawsAreStandardNormal) {
  Rng rng(2026);
  const int n = 1000000;
  std::vector<double> d(n);
  double sum = 0.0, sum2 = 0.0, sum3 = 0.0, sum4 = 0.0;
  int beyond2 = 0, beyond3 = 0, beyond4 = 0;
  for (int k = 0; k < n; ++k) {
    const double x = standardNormal(rng);
    d[k] = x;
    sum += x;
    sum2 += x * x;
    sum3 += x * x * x;
    sum4 += x * x * x * x;
    beyond2 += std::fabs(x) > 2.0;
    beyond3 += std::fabs(x) > 3.0;
    beyond4 += std::fabs(x) > detail::Ziggurat::kR + 0.5;  // only the tail sampler goes here
  }
  // Moments within ~5 standard errors.
  EXPECT_NEAR(sum / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(sum2 / n, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(sum3 / n, 0.0, 5.0 * std::sqrt(15.0 / n));
  EXPECT_NEAR(sum4 / n, 3.0, 5.0 * std::sqrt(96.0 / n));
  // Tails: counts against the normal's probabilities (binomial, 5 sd).
  const auto expect_count = [&](int count, double p, const char* what) {
    const double mean = n * p, sd = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(count, mean, 5.0 * sd + 1.0) << what;
  };
  expect_count(beyond2, 2.0 * (1.0 - normalCdf(2.0)), "|x| > 2");
  expect_count(beyond3, 2.0 * (1.0 - normalCdf(3.0)), "|x| > 3");
  expect_count(beyond4, 2.0 * (1.0 - normalCdf(detail::Ziggurat::kR + 0.5)), "|x| > r + 0.5");
  // Kolmogorov-Smirnov: the largest gap between the empirical and the normal CDF, against the
  // 0.1 % critical value 1.95 / sqrt(n).
  std::sort(d.begin(), d.end());
  double ks = 0.0;
  for (int k = 0; k < n; ++k) {
    const double c = normalCdf(d[k]);
    ks = std::max({ks, std::fabs(c - static_cast<double>(k) / n),
                   std::fabs(c - static_cast<double>(k + 1) / n)});
  }
  EXPECT_LT(ks, 1.95 / std::sqrt(n));
  // Symmetric: as many below zero as above.
  const auto negative = std::lower_bound(d.begin(), d.end(), 0.0) - d.begin();
  EXPECT_NEAR(static_cast<double>(negative), n / 2.0, 5.0 * std::sqrt(n / 4.0));
}

TEST(Ziggurat, GaussianScalesAndZeroSpreadIsZero) {
  Rng a(5), b(5);
  EXPECT_EQ(gaussian(a, 0.0), 0.0);
  EXPECT_EQ(gaussian(a, -1.0), 0.0);
  Rng c(9), e(9);
  EXPECT_DOUBLE_EQ(gaussian(c, 0.25), 0.25 * standardNormal(e));
}
