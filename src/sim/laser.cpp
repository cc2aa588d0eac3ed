#include "whereami/sim/laser.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "whereami/sim/physics.hpp"

namespace whereami::sim {

void validate(const LaserParams& p) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("laser: " + what); };
  if (p.beams < 1) fail("beams must be at least 1");
  if (!(p.angle_max >= p.angle_min)) fail("angle_max must not be below angle_min");
  if (p.angle_max - p.angle_min > 2 * M_PI + 1e-9) fail("the field of view exceeds 2 pi");
  if (!(p.range_min >= 0.0) || !(p.range_max > p.range_min))
    fail("need 0 <= range_min < range_max");
  if (!(p.rate > 0.0)) fail("rate must be positive");
  if (!(p.noise_stddev >= 0.0)) fail("noise_stddev must be >= 0");
  if (!(p.dropout_probability >= 0.0 && p.dropout_probability <= 1.0))
    fail("dropout_probability must be in [0, 1]");
  if (!(p.no_return_probability >= 0.0 && p.no_return_probability <= 1.0))
    fail("no_return_probability must be in [0, 1]");
  if (!(p.spurious_probability >= 0.0 && p.spurious_probability <= 1.0))
    fail("spurious_probability must be in [0, 1]");
}

void simulateScan(const Physics& physics, const LaserParams& p,
                  const Eigen::Isometry3d& laser_in_map, std::mt19937_64& rng,
                  std::vector<float>* ranges) {
  ranges->resize(static_cast<std::size_t>(p.beams));
  const Eigen::Vector3d origin = laser_in_map.translation();
  const Eigen::Matrix3d rot = laser_in_map.rotation();
  const double inc = p.increment();
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int i = 0; i < p.beams; ++i) {
    const double a = p.angle_min + i * inc;
    const Eigen::Vector3d dir = rot * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
    const double fraction = physics.rayCast(origin, origin + dir * p.range_max);
    // Draw the noise for every beam, hit or not, so one beam's outcome never shifts the
    // random stream of the others.
    const double n = noise(rng);
    const bool dropped = p.dropout_probability > 0.0 && uniform(rng) < p.dropout_probability;
    // (Each effect draws only when it is on, so a world without it keeps its random stream.)
    const bool no_return =
        p.no_return_probability > 0.0 && uniform(rng) < p.no_return_probability;
    const bool spurious = p.spurious_probability > 0.0 && uniform(rng) < p.spurious_probability;
    const double spurious_at = p.spurious_probability > 0.0 ? uniform(rng) : 0.0;
    float r;
    if (dropped) {
      r = std::numeric_limits<float>::quiet_NaN();
    } else if (spurious) {
      const double reach = fraction > 1.0 ? p.range_max : fraction * p.range_max;
      r = static_cast<float>(p.range_min + spurious_at * std::max(0.0, reach - p.range_min));
    } else if (fraction > 1.0 || no_return) {
      r = p.max_range_as_inf ? kInf : static_cast<float>(p.range_max);
    } else {
      const double d = fraction * p.range_max + p.noise_stddev * n;
      if (d < p.range_min) {
        r = -kInf;
      } else if (d > p.range_max) {
        r = p.max_range_as_inf ? kInf : static_cast<float>(p.range_max);
      } else {
        r = static_cast<float>(d);
      }
    }
    (*ranges)[static_cast<std::size_t>(i)] = r;
  }
}

}  // namespace whereami::sim
