#include "whereami/mcl/clustering.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace whereami::mcl {

using geometry::normalizeAngle;

namespace {

std::size_t findRoot(std::vector<std::size_t>& parent, std::size_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

struct Sums {
  double w = 0.0, wx = 0.0, wy = 0.0, wc = 0.0, ws = 0.0;
  std::size_t n = 0;
};

// Weighted mean and covariance of the particles for which label[i] == c, for every c.
std::vector<Cluster> statistics(const ParticleSet& set, const std::vector<std::size_t>& label,
                                std::size_t clusters) {
  std::vector<Sums> sums(clusters);
  for (std::size_t i = 0; i < set.size(); ++i) {
    Sums& s = sums[label[i]];
    const double w = set.weight[i];
    s.w += w;
    s.wx += w * set.x[i];
    s.wy += w * set.y[i];
    double sin_yaw, cos_yaw;
    geometry::sinCos(set.yaw[i], &sin_yaw, &cos_yaw);
    s.wc += w * cos_yaw;
    s.ws += w * sin_yaw;
    ++s.n;
  }
  std::vector<Cluster> out(clusters);
  for (std::size_t c = 0; c < clusters; ++c) {
    const Sums& s = sums[c];
    out[c].weight = s.w;
    out[c].count = s.n;
    if (s.w > 0.0) {
      out[c].mean = {s.wx / s.w, s.wy / s.w, std::atan2(s.ws, s.wc)};
    } else if (s.n > 0) {
      out[c].mean = {0.0, 0.0, 0.0};
    }
  }
  for (std::size_t i = 0; i < set.size(); ++i) {
    Cluster& c = out[label[i]];
    const Eigen::Vector3d d(set.x[i] - c.mean.x, set.y[i] - c.mean.y,
                            normalizeAngle(set.yaw[i] - c.mean.yaw));
    c.covariance += set.weight[i] * d * d.transpose();
  }
  for (auto& c : out) {
    if (c.weight > 0.0) c.covariance /= c.weight;
  }
  return out;
}

}  // namespace

std::vector<Cluster> clusterParticles(const ParticleSet& set, const BinSize& size, BinSet* bins) {
  if (set.empty()) return {};
  bins->reset(std::min<std::size_t>(set.size(), 1u << 16));
  std::vector<std::size_t> bin_of(set.size());
  const BinKeyer key(size);
  for (std::size_t i = 0; i < set.size(); ++i) {
    bin_of[i] = bins->id(key(set.x[i], set.y[i], set.yaw[i]));
  }
  const std::size_t nb = bins->size();
  std::vector<std::size_t> parent(nb);
  std::iota(parent.begin(), parent.end(), 0);
  const auto keys = bins->keys();
  for (std::size_t b = 0; b < nb; ++b) {
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int da = -1; da <= 1; ++da) {
          if (dx == 0 && dy == 0 && da == 0) continue;
          const long other = bins->find(neighbourKey(keys[b], dx, dy, da, size));
          if (other < 0) continue;
          const std::size_t ra = findRoot(parent, b),
                            rb = findRoot(parent, static_cast<std::size_t>(other));
          if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
        }
      }
    }
  }
  // Dense cluster labels.
  std::vector<std::size_t> cluster_of_root(nb, static_cast<std::size_t>(-1));
  std::size_t clusters = 0;
  std::vector<std::size_t> label(set.size());
  for (std::size_t i = 0; i < set.size(); ++i) {
    const std::size_t r = findRoot(parent, bin_of[i]);
    if (cluster_of_root[r] == static_cast<std::size_t>(-1)) cluster_of_root[r] = clusters++;
    label[i] = cluster_of_root[r];
  }
  auto out = statistics(set, label, clusters);
  std::stable_sort(out.begin(), out.end(),
                   [](const Cluster& a, const Cluster& b) { return a.weight > b.weight; });
  return out;
}

Cluster wholeSetStatistics(const ParticleSet& set) {
  if (set.empty()) return {};
  std::vector<std::size_t> label(set.size(), 0);
  return statistics(set, label, 1)[0];
}

}  // namespace whereami::mcl
