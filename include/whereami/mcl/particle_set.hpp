// The particle set of the Monte Carlo localiser, laid out as a structure of arrays: the
// sensor update streams x, y and yaw through the cache and vectorises, and resampling copies
// four flat arrays. Weights are kept normalised (they sum to 1) between updates.
#pragma once

#include <cstddef>
#include <vector>

#include "whereami/geometry/pose2.hpp"

namespace whereami::mcl {

struct ParticleSet {
  std::vector<double> x;       ///< m, map frame
  std::vector<double> y;       ///< m, map frame
  std::vector<double> yaw;     ///< rad, map frame, in (-pi, pi]
  std::vector<double> weight;  ///< normalised: sums to 1

  std::size_t size() const { return x.size(); }
  bool empty() const { return x.empty(); }

  void resize(std::size_t n) {
    x.resize(n);
    y.resize(n);
    yaw.resize(n);
    weight.resize(n);
  }
  void reserve(std::size_t n) {
    x.reserve(n);
    y.reserve(n);
    yaw.reserve(n);
    weight.reserve(n);
  }
  void set(std::size_t i, const geometry::Pose2& p, double w) {
    x[i] = p.x;
    y[i] = p.y;
    yaw[i] = p.yaw;
    weight[i] = w;
  }
  geometry::Pose2 pose(std::size_t i) const { return {x[i], y[i], yaw[i]}; }

  /// Every weight 1/n.
  void setUniformWeights() {
    const double w = empty() ? 0.0 : 1.0 / static_cast<double>(size());
    for (auto& v : weight) v = w;
  }
  /// Scale the weights to sum to 1; returns the sum before scaling (0: weights reset uniform).
  double normalise();
  /// Effective sample size 1 / sum(w^2) of the normalised weights.
  double effectiveSampleSize() const;
};

}  // namespace whereami::mcl
