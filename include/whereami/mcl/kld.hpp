// KLD sampling (Fox, "Adapting the sample size in particle filters through KLD-sampling",
// IJRR 2003): the number of particles that bounds, with probability 1 - delta, the
// Kullback-Leibler divergence between the sampled and the true posterior by epsilon, given
// the k histogram bins the posterior occupies:
//   n = (k - 1) / (2 epsilon) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z_{1-delta})^3
// (the Wilson-Hilferty approximation of the chi-square quantile).
//
// amcl's `kld_z` is documented as the quantile z_{1-delta} but shipped as 0.99, the
// probability, and used as-is (so its bound is far smaller than intended). Here a kld_z in
// (0, 1) is read as the probability 1 - delta and turned into its quantile (0.99 -> 2.326);
// a kld_z >= 1 is taken to be the quantile itself.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace whereami::mcl {

/// The standard normal quantile Phi^-1(p), p in (0, 1), to ~1e-12.
double normalQuantile(double p);

/// The quantile z_{1-delta} that `kld_z` denotes (see above).
double kldQuantile(double kld_z);

/// Fox's bound for k occupied bins (k <= 1 gives 0), as a real number of particles.
double kldBound(std::size_t k, double epsilon, double z_quantile);

/// Histogram bins of the pose space, keyed by (floor(x / bx), floor(y / by), yaw bin).
struct BinSize {
  double x = 0.5;                    ///< m
  double y = 0.5;                    ///< m
  double yaw = 10.0 * M_PI / 180.0;  ///< rad
};
std::uint64_t binKey(double x, double y, double yaw, const BinSize& size);
/// binKey for many poses of one bin size: the number of yaw bins worked out once, not per pose.
class BinKeyer {
 public:
  explicit BinKeyer(const BinSize& size);
  std::uint64_t operator()(double x, double y, double yaw) const;

 private:
  BinSize size_;
  int yaw_bins_;
};
/// The key of the bin offset by (dx, dy, dyaw) bins from `key` (yaw wraps round).
std::uint64_t neighbourKey(std::uint64_t key, int dx, int dy, int dyaw, const BinSize& size);

/// A set of bin keys (open addressing, linear probing), cleared in O(capacity / 8).
class BinSet {
 public:
  explicit BinSet(std::size_t expected = 1024) { reset(expected); }
  void reset(std::size_t expected);
  /// Inserts; returns true when the key was new.
  bool insert(std::uint64_t key);
  /// The dense id of `key`, or -1 when absent.
  long find(std::uint64_t key) const;
  /// Inserts if needed and returns the key's dense id (0, 1, 2, ... in insertion order).
  std::size_t id(std::uint64_t key);
  std::size_t size() const { return count_; }
  const std::vector<std::uint64_t>& keys() const { return order_; }

 private:
  static constexpr std::uint64_t kEmpty = ~0ull;
  std::size_t slot(std::uint64_t key) const;
  void grow();
  std::vector<std::uint64_t> table_;
  std::vector<std::uint32_t> ids_;
  std::vector<std::uint64_t> order_;
  std::size_t mask_ = 0, count_ = 0;
};

}  // namespace whereami::mcl
