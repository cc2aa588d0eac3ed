// The random generator type of the localiser. It is always passed in by the caller (never a
// global), so a seed fixes every draw. Gaussian draws are our own ziggurat (below), not
// libstdc++'s normal_distribution: about ten times cheaper (sampling the motion model is a
// third of an update), and the same numbers on any standard library.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace whereami::mcl {

using Rng = std::mt19937_64;

namespace detail {

/// The ziggurat of the standard normal density's right half, cut into kLayers strips of equal
/// area (Marsaglia & Tsang 2000, 128 strips, base strip's edge r = 3.4426...): edge[i] is strip
/// i's outer x (edge[0], the base strip's width as if it were a rectangle of the common area,
/// tail included; edge[kLayers] = 0), inner[i] = edge[i + 1] / edge[i] the share of strip i that
/// lies under the curve whatever its height.
struct Ziggurat {
  static constexpr int kLayers = 128;
  static constexpr double kR = 3.442619855899;           ///< the base strip's edge
  static constexpr double kArea = 9.91256303526217e-3;   ///< every strip's area, f(x) = e^{-x^2/2}
  double edge[kLayers + 1];
  double inner[kLayers];
  Ziggurat();
};
const Ziggurat& ziggurat();

/// A uniform draw in (0, 1), never 0 (it is taken the log of).
inline double openUnit(Rng& rng) { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; }

/// A draw from the normal tail beyond kR (Marsaglia 1964).
double normalTail(Rng& rng, bool negative);

}  // namespace detail

/// A standard normal draw. One 64-bit draw per try: its low 7 bits pick the strip, its top 53
/// the position in it (disjoint bits, so the two are independent); 98.8 % of tries end in the
/// first comparison.
inline double standardNormal(Rng& rng) {
  const detail::Ziggurat& z = detail::ziggurat();
  for (;;) {
    const std::uint64_t bits = rng();
    const unsigned i = static_cast<unsigned>(bits & (detail::Ziggurat::kLayers - 1));
    const double u = static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0;  // [-1, 1)
    if (std::fabs(u) < z.inner[i]) return u * z.edge[i];
    if (i == 0) return detail::normalTail(rng, u < 0.0);
    // The wedge between the strip's inner and outer edges: under the curve or not.
    const double x = u * z.edge[i];
    const double below = std::exp(-0.5 * (z.edge[i] * z.edge[i] - x * x));      // f(edge[i]) / f(x)
    const double above = std::exp(-0.5 * (z.edge[i + 1] * z.edge[i + 1] - x * x));  // f(edge[i+1]) / f(x)
    if (above + detail::openUnit(rng) * (below - above) < 1.0) return x;
  }
}

/// A zero-mean Gaussian draw with standard deviation `stddev` (0 when stddev <= 0).
inline double gaussian(Rng& rng, double stddev) {
  if (!(stddev > 0.0)) return 0.0;
  return stddev * standardNormal(rng);
}

/// A uniform draw in [lo, hi).
inline double uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace whereami::mcl
