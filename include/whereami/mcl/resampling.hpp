// Resampling of the particle set: systematic (low-variance) resampling in O(N + n)
// (Probabilistic Robotics, table 4.4), and the KLD-sampling count of how many particles the
// next set needs. The count visits the teeth of a systematic comb in van der Corput order,
// so that every prefix of the visit is itself spread evenly over the weights; it stops as
// soon as the prefix meets Fox's bound for the bins it has filled.
#pragma once

#include <cstddef>

#include "whereami/mcl/kld.hpp"
#include "whereami/mcl/particle_set.hpp"
#include "whereami/mcl/random.hpp"

namespace whereami::mcl {

/// Draw `n` particles from `in` (normalised weights) into `out` with systematic resampling;
/// `out` gets uniform weights. `in` and `out` must be different sets.
void systematicResample(const ParticleSet& in, std::size_t n, Rng& rng, ParticleSet* out);

struct KldParams {
  std::size_t min_particles = 500;
  std::size_t max_particles = 5000;
  double epsilon = 0.01;  ///< kld_err
  double z = 0.99;        ///< kld_z (see kld.hpp)
  BinSize bins;
};

/// How many particles resampling `set` needs under KLD sampling, in [min, max]. `bins` is
/// working storage. `occupied` (optional) receives the number of bins the count filled; without
/// it, a set of fixed size (min == max) is not counted at all.
std::size_t kldSampleCount(const ParticleSet& set, const KldParams& params, Rng& rng, BinSet* bins,
                           std::size_t* occupied = nullptr);

/// Number of occupied bins of `set` (every particle counts, whatever its weight).
std::size_t countBins(const ParticleSet& set, const BinSize& size, BinSet* bins);

}  // namespace whereami::mcl
