// Pose estimate from the particle set: particles binned as for KLD sampling, bins that touch
// (26-neighbourhood, yaw wrapping round) joined into clusters, and each cluster's weight,
// weighted mean (circular mean for yaw) and covariance computed. The heaviest cluster is the
// estimate, so a multi-modal set reports its best hypothesis rather than a meaningless mean.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/mcl/kld.hpp"
#include "whereami/mcl/particle_set.hpp"

namespace whereami::mcl {

struct Cluster {
  double weight = 0.0;    ///< sum of its particles' normalised weights
  std::size_t count = 0;  ///< particles
  geometry::Pose2 mean;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< (x, y, yaw), m^2 / rad^2
};

/// Clusters of `set`, heaviest first. `bins` is working storage.
std::vector<Cluster> clusterParticles(const ParticleSet& set, const BinSize& size, BinSet* bins);

/// Weighted mean and covariance of the whole set (circular statistics for yaw).
Cluster wholeSetStatistics(const ParticleSet& set);

}  // namespace whereami::mcl
