// A planar laser range finder simulated by ray casts against the physics world from the
// laser's 3D pose: only solids that reach the scan plane are seen. Range conventions follow
// REP 117: +inf for no return within range_max, -inf for a return closer than range_min,
// NaN for a dropped (erroneous) beam.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace whereami::sim {

class Physics;

struct LaserParams {
  int beams = 360;                 ///< beams per scan
  double angle_min = -M_PI / 2;    ///< rad, first beam, counter-clockwise from the laser's x
  double angle_max = M_PI / 2;     ///< rad, last beam
  double range_min = 0.10;         ///< m
  double range_max = 30.0;         ///< m
  double rate = 10.0;              ///< Hz, scans per second
  double noise_stddev = 0.01;      ///< m, Gaussian range noise
  double dropout_probability = 0;  ///< probability a beam returns NaN
  /// Probability a beam that hits something returns nothing (+inf or range_max): glass, black
  /// surfaces.
  double no_return_probability = 0;
  /// Probability a beam returns a spurious short reading, uniform between range_min and what
  /// it would have read (dust, a hand, a reflection).
  double spurious_probability = 0;
  bool max_range_as_inf = true;    ///< no return: +inf (REP 117), or range_max when false

  double increment() const { return beams > 1 ? (angle_max - angle_min) / (beams - 1) : 0.0; }
};

/// Validate; throws std::invalid_argument naming the offending parameter.
void validate(const LaserParams& params);

/// One scan from `laser_in_map` into `ranges` (resized to params.beams).
void simulateScan(const Physics& physics, const LaserParams& params,
                  const Eigen::Isometry3d& laser_in_map, std::mt19937_64& rng,
                  std::vector<float>* ranges);

}  // namespace whereami::sim
