// The random generator type of the localiser. It is always passed in by the caller (never a
// global), so a seed fixes every draw. The distributions used are libstdc++'s, which are
// deterministic for a given generator state.
#pragma once

#include <cstdint>
#include <random>

namespace whereami::mcl {

using Rng = std::mt19937_64;

/// A zero-mean Gaussian draw with standard deviation `stddev` (0 when stddev <= 0).
inline double gaussian(Rng& rng, double stddev) {
  if (!(stddev > 0.0)) return 0.0;
  return std::normal_distribution<double>(0.0, stddev)(rng);
}

/// A uniform draw in [lo, hi).
inline double uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace whereami::mcl
