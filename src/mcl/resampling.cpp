#include "whereami/mcl/resampling.hpp"

#include <algorithm>
#include <cmath>

namespace whereami::mcl {

void systematicResample(const ParticleSet& in, std::size_t n, Rng& rng, ParticleSet* out) {
  out->resize(n);
  if (n == 0 || in.empty()) return;
  const double step = 1.0 / static_cast<double>(n);
  double target = uniform(rng, 0.0, step);
  double cumulative = in.weight[0];
  std::size_t i = 0;
  const std::size_t last = in.size() - 1;
  for (std::size_t m = 0; m < n; ++m) {
    while (cumulative < target && i < last) cumulative += in.weight[++i];
    out->x[m] = in.x[i];
    out->y[m] = in.y[i];
    out->yaw[m] = in.yaw[i];
    target += step;
  }
  out->setUniformWeights();
}

namespace {

// The bit reversal of m in `bits` bits: 0, 1/2, 1/4, 3/4, ... of the comb when scaled.
std::size_t reverseBits(std::size_t m, int bits) {
  std::size_t r = 0;
  for (int b = 0; b < bits; ++b) {
    r = (r << 1) | (m & 1u);
    m >>= 1;
  }
  return r;
}

}  // namespace

std::size_t kldSampleCount(const ParticleSet& set, const KldParams& params, Rng& rng, BinSet* bins,
                           std::size_t* occupied) {
  const std::size_t lo = std::max<std::size_t>(1, params.min_particles);
  const std::size_t hi = std::max(lo, params.max_particles);
  if (set.empty()) {
    if (occupied) *occupied = 0;
    return lo;
  }
  const double z = kldQuantile(params.z);
  std::vector<double> cdf(set.size());
  double sum = 0.0;
  for (std::size_t i = 0; i < set.size(); ++i) cdf[i] = (sum += set.weight[i]);

  bins->reset(std::min<std::size_t>(hi, 4096));
  int bits = 0;
  while ((std::size_t{1} << bits) < hi) ++bits;
  const double u0 = uniform(rng, 0.0, 1.0);
  std::size_t count = 0, k_cached = 0;
  double needed = 0.0;
  for (std::size_t m = 0; m < (std::size_t{1} << bits) && count < hi; ++m) {
    const std::size_t tooth = reverseBits(m, bits);
    if (tooth >= hi) continue;
    const double u = (static_cast<double>(tooth) + u0) / static_cast<double>(hi) * sum;
    std::size_t i =
        static_cast<std::size_t>(std::lower_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
    if (i >= set.size()) i = set.size() - 1;
    bins->insert(binKey(set.x[i], set.y[i], set.yaw[i], params.bins));
    ++count;
    if (bins->size() != k_cached) {
      k_cached = bins->size();
      needed = kldBound(k_cached, params.epsilon, z);
    }
    if (static_cast<double>(count) >= needed && count >= lo) break;
  }
  if (occupied) *occupied = bins->size();
  return std::clamp(count, lo, hi);
}

std::size_t countBins(const ParticleSet& set, const BinSize& size, BinSet* bins) {
  bins->reset(set.size());
  for (std::size_t i = 0; i < set.size(); ++i)
    bins->insert(binKey(set.x[i], set.y[i], set.yaw[i], size));
  return bins->size();
}

}  // namespace whereami::mcl
