#include "whereami/mcl/particle_set.hpp"

#include <cmath>

namespace whereami::mcl {

double ParticleSet::normalise() {
  double sum = 0.0;
  for (double w : weight) sum += w;
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    setUniformWeights();
    return 0.0;
  }
  const double inv = 1.0 / sum;
  for (auto& w : weight) w *= inv;
  return sum;
}

double ParticleSet::effectiveSampleSize() const {
  double s2 = 0.0;
  for (double w : weight) s2 += w * w;
  return s2 > 0.0 ? 1.0 / s2 : 0.0;
}

}  // namespace whereami::mcl
