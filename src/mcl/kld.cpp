#include "whereami/mcl/kld.hpp"

#include <cmath>
#include <stdexcept>

namespace whereami::mcl {

double normalQuantile(double p) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("normalQuantile: p must be in (0, 1)");
  // Newton's method on Phi(z) - p, Phi(z) = erfc(-z / sqrt 2) / 2, from a logistic guess;
  // converges in a handful of steps for p in (1e-300, 1 - 1e-16).
  // Start in the tails from the asymptote sqrt(-2 log q), where a logistic guess would be so
  // far out that the density underflows.
  double z = std::log(p / (1.0 - p)) / 1.702;
  if (p < 1e-6) z = -std::sqrt(-2.0 * std::log(p));
  if (p > 1.0 - 1e-6) z = std::sqrt(-2.0 * std::log1p(-p));
  for (int i = 0; i < 60; ++i) {
    const double cdf = 0.5 * std::erfc(-z / std::sqrt(2.0));
    const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI);
    if (!(pdf > 0.0)) break;
    double step = (cdf - p) / pdf;
    if (step > 1.0) step = 1.0;
    if (step < -1.0) step = -1.0;
    z -= step;
    if (std::fabs(step) < 1e-14 * (1.0 + std::fabs(z))) break;
  }
  return z;
}

double kldQuantile(double kld_z) {
  if (!(kld_z > 0.0) || !std::isfinite(kld_z)) {
    throw std::invalid_argument("kld_z must be a probability in (0, 1) or a quantile >= 1");
  }
  return kld_z < 1.0 ? normalQuantile(kld_z) : kld_z;
}

double kldBound(std::size_t k, double epsilon, double z) {
  if (k <= 1) return 0.0;
  const double km1 = static_cast<double>(k - 1);
  const double a = 2.0 / (9.0 * km1);
  const double b = 1.0 - a + std::sqrt(a) * z;
  return km1 / (2.0 * epsilon) * b * b * b;
}

namespace {
constexpr int kBits = 21;
constexpr std::int64_t kOffset = 1 << 20;
constexpr std::uint64_t kMask = (1ull << kBits) - 1;

int yawBins(const BinSize& size) {
  return std::max(1, static_cast<int>(std::lround(2.0 * M_PI / size.yaw)));
}

std::uint64_t pack(std::int64_t ix, std::int64_t iy, std::int64_t iyaw) {
  return ((static_cast<std::uint64_t>(ix + kOffset) & kMask) << (2 * kBits)) |
         ((static_cast<std::uint64_t>(iy + kOffset) & kMask) << kBits) |
         (static_cast<std::uint64_t>(iyaw) & kMask);
}
}  // namespace

std::uint64_t binKey(double x, double y, double yaw, const BinSize& size) {
  return BinKeyer(size)(x, y, yaw);
}

BinKeyer::BinKeyer(const BinSize& size) : size_(size), yaw_bins_(yawBins(size)) {}

std::uint64_t BinKeyer::operator()(double x, double y, double yaw) const {
  const BinSize& size = size_;
  const int ny = yaw_bins_;
  // Yaw bins partition the full turn, so a hypothesis facing west is one bin, not two.
  double a = yaw + M_PI;
  if (!(a >= 0.0 && a < 2.0 * M_PI)) {  // in range, fmod would give a itself: the same bits
    a = std::fmod(a, 2.0 * M_PI);
    if (a < 0.0) a += 2.0 * M_PI;
  }
  int iyaw = static_cast<int>(a / (2.0 * M_PI) * ny);
  if (iyaw >= ny) iyaw = ny - 1;
  return pack(static_cast<std::int64_t>(std::floor(x / size.x)),
              static_cast<std::int64_t>(std::floor(y / size.y)), iyaw);
}

std::uint64_t neighbourKey(std::uint64_t key, int dx, int dy, int dyaw, const BinSize& size) {
  const int ny = yawBins(size);
  const std::int64_t ix = static_cast<std::int64_t>((key >> (2 * kBits)) & kMask) - kOffset;
  const std::int64_t iy = static_cast<std::int64_t>((key >> kBits) & kMask) - kOffset;
  const std::int64_t iyaw = static_cast<std::int64_t>(key & kMask);
  return pack(ix + dx, iy + dy, ((iyaw + dyaw) % ny + ny) % ny);
}

void BinSet::reset(std::size_t expected) {
  std::size_t cap = 64;
  while (cap < 2 * expected) cap <<= 1;
  if (table_.size() != cap) {
    table_.assign(cap, kEmpty);
    ids_.assign(cap, 0);
  } else {
    std::fill(table_.begin(), table_.end(), kEmpty);
  }
  mask_ = cap - 1;
  count_ = 0;
  order_.clear();
}

std::size_t BinSet::slot(std::uint64_t key) const {
  // splitmix64 finaliser as the hash
  std::uint64_t h = key + 0x9e3779b97f4a7c15ull;
  h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ull;
  h = (h ^ (h >> 27)) * 0x94d049bb133111ebull;
  h ^= h >> 31;
  std::size_t i = static_cast<std::size_t>(h) & mask_;
  while (table_[i] != kEmpty && table_[i] != key) i = (i + 1) & mask_;
  return i;
}

void BinSet::grow() {
  std::vector<std::uint64_t> keys = order_;
  reset(2 * table_.size());
  for (auto k : keys) id(k);
}

std::size_t BinSet::id(std::uint64_t key) {
  std::size_t i = slot(key);
  if (table_[i] == key) return ids_[i];
  if (2 * (count_ + 1) > table_.size()) {
    grow();
    i = slot(key);
  }
  table_[i] = key;
  ids_[i] = static_cast<std::uint32_t>(count_);
  order_.push_back(key);
  return count_++;
}

bool BinSet::insert(std::uint64_t key) {
  const std::size_t before = count_;
  id(key);
  return count_ > before;
}

long BinSet::find(std::uint64_t key) const {
  const std::size_t i = slot(key);
  return table_[i] == key ? static_cast<long>(ids_[i]) : -1;
}

}  // namespace whereami::mcl
