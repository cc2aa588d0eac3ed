#include "whereami/mcl/resampling.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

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

// The bit reversal of m in `bits` bits: 0, 1/2, 1/4, 3/4, ... of the comb when scaled. The
// whole word reversed by swapping halves, quarters, ... (six steps, not a step per bit: a bit
// loop was a third of the count's time), then shifted down to `bits` bits.
std::size_t reverseBits(std::size_t m, int bits) {
  if (bits == 0) return 0;
  std::uint64_t r = m;
  r = ((r >> 1) & 0x5555555555555555ull) | ((r & 0x5555555555555555ull) << 1);
  r = ((r >> 2) & 0x3333333333333333ull) | ((r & 0x3333333333333333ull) << 2);
  r = ((r >> 4) & 0x0f0f0f0f0f0f0f0full) | ((r & 0x0f0f0f0f0f0f0f0full) << 4);
  r = ((r >> 8) & 0x00ff00ff00ff00ffull) | ((r & 0x00ff00ff00ff00ffull) << 8);
  r = ((r >> 16) & 0x0000ffff0000ffffull) | ((r & 0x0000ffff0000ffffull) << 16);
  r = (r >> 32) | (r << 32);
  return static_cast<std::size_t>(r >> (64 - bits));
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
  if (lo == hi && !occupied) {
    // A fixed count (min_particles = max_particles): the count is known without the bins.
    // The draw the comb would take is still taken, so the filter's random numbers are the same.
    uniform(rng, 0.0, 1.0);
    return lo;
  }
  std::vector<double> cdf(set.size());
  double sum = 0.0;
  for (std::size_t i = 0; i < set.size(); ++i) cdf[i] = (sum += set.weight[i]);

  bins->reset(std::min<std::size_t>(hi, 4096));
  int bits = 0;
  while ((std::size_t{1} << bits) < hi) ++bits;
  const double u0 = uniform(rng, 0.0, 1.0);
  // The particle under a tooth: the first i with cdf[i] >= u. For the usual sizes, every
  // tooth's in one pass over the teeth in order (they rise with their number), which finds
  // what a binary search per tooth would, without its cache misses; a max_particles far above
  // the set's size (most teeth never drawn) keeps the binary search.
  const auto tooth_u = [&](std::size_t tooth) {
    return (static_cast<double>(tooth) + u0) / static_cast<double>(hi) * sum;
  };
  std::vector<std::uint32_t> under;
  if (hi <= std::max<std::size_t>(65536, 4 * set.size())) {
    under.resize(hi);
    for (std::size_t tooth = 0, i = 0; tooth < hi; ++tooth) {
      const double u = tooth_u(tooth);
      while (i < set.size() && cdf[i] < u) ++i;
      under[tooth] = static_cast<std::uint32_t>(std::min(i, set.size() - 1));
    }
  }
  const auto particle_under = [&](std::size_t tooth) -> std::size_t {
    if (!under.empty()) return under[tooth];
    const auto it = std::lower_bound(cdf.begin(), cdf.end(), tooth_u(tooth));
    return std::min(static_cast<std::size_t>(it - cdf.begin()), set.size() - 1);
  };
  const BinKeyer key(params.bins);
  std::size_t count = 0, k_cached = 0;
  double needed = 0.0;
  for (std::size_t m = 0; m < (std::size_t{1} << bits) && count < hi; ++m) {
    const std::size_t tooth = reverseBits(m, bits);
    if (tooth >= hi) continue;
    const std::size_t i = particle_under(tooth);
    bins->insert(key(set.x[i], set.y[i], set.yaw[i]));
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
  const BinKeyer key(size);
  for (std::size_t i = 0; i < set.size(); ++i) bins->insert(key(set.x[i], set.y[i], set.yaw[i]));
  return bins->size();
}

}  // namespace whereami::mcl
