#include "whereami/mcl/random.hpp"

namespace whereami::mcl::detail {

Ziggurat::Ziggurat() {
  // Strip i >= 2 sits on strip i - 1: its bottom is f(edge[i - 1]), its top that plus the
  // common area over the width edge[i - 1], and its edge where the curve reaches the top.
  double f = std::exp(-0.5 * kR * kR);
  edge[0] = kArea / f;
  edge[1] = kR;
  for (int i = 2; i < kLayers; ++i) {
    edge[i] = std::sqrt(-2.0 * std::log(kArea / edge[i - 1] + f));
    f = std::exp(-0.5 * edge[i] * edge[i]);
  }
  edge[kLayers] = 0.0;
  for (int i = 0; i < kLayers; ++i) inner[i] = edge[i + 1] / edge[i];
}

const Ziggurat& ziggurat() {
  static const Ziggurat z;
  return z;
}

double normalTail(Rng& rng, bool negative) {
  for (;;) {
    const double x = -std::log(openUnit(rng)) / Ziggurat::kR;
    const double y = -std::log(openUnit(rng));
    if (2.0 * y >= x * x) return negative ? -(Ziggurat::kR + x) : Ziggurat::kR + x;
  }
}

}  // namespace whereami::mcl::detail
