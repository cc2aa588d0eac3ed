// Laser sensor models of the localiser, with ROS amcl's parameter meanings
// (Probabilistic Robotics, tables 6.1 and 6.3):
//
//   likelihood_field       per beam pz = z_hit exp(-d^2 / 2 sigma_hit^2) + z_rand / range_max,
//                          d the distance from the beam's end point to the nearest occupied
//                          cell (capped at laser_likelihood_max_dist; off the map: the cap);
//                          the weight is multiplied by 1 + sum(pz^3), amcl's robust combination.
//                          Max-range and invalid beams are skipped.
//   likelihood_field_prob  the same pz combined as a true product, exp(sum(log pz)), with
//                          optional beam skipping: beams whose end point lies within
//                          beam_skip_distance of an obstacle for fewer than beam_skip_threshold
//                          of the particles (unmapped obstacles) are left out, unless more than
//                          beam_skip_error_threshold of the beams would be (then all are used).
//   beam                   ray-cast expected range r*, per beam pz = z_hit N(r; r*, sigma_hit)
//                          (unnormalised) + z_short lambda e^{-lambda r} when r < r* + z_max
//                          when r is a max reading + z_rand / range_max when it is not; weight
//                          multiplied by 1 + sum(pz^3). Ray casts march the distance field.
//
// A scan reaches the models as a PlanarScan: its beams already in the robot base frame (the
// node derives them from tf, so any mount, upside-down too, works), NaN / out-of-range beams
// already classified, and subsampled to laser_max_beams.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/particle_set.hpp"
#include "whereami/util/thread_pool.hpp"

namespace whereami::mcl {

enum class LaserModelType { kBeam, kLikelihoodField, kLikelihoodFieldProb };
bool parseLaserModelType(const std::string& name, LaserModelType* type);
std::string toString(LaserModelType type);

struct LaserModelParams {
  LaserModelType type = LaserModelType::kLikelihoodFieldProb;
  double z_hit = 0.95;        ///< weight of the Gaussian hit term (laser_z_hit)
  double z_short = 0.1;       ///< weight of the short-reading term, beam model (laser_z_short)
  double z_max = 0.05;        ///< weight of the max-reading term, beam model (laser_z_max)
  double z_rand = 0.05;       ///< weight of the uniform random term (laser_z_rand)
  double sigma_hit = 0.2;     ///< m, std dev of the hit term (laser_sigma_hit)
  double lambda_short = 0.1;  ///< 1/m, exponential rate of short readings (laser_lambda_short)
  double likelihood_max_dist = 2.0;  ///< m, distance-field cap (laser_likelihood_max_dist)
  /// likelihood_field_prob: the beams of a scan are far from independent (they share the
  /// pose error, the map's errors, unmapped objects), so the log-likelihood summed over the B
  /// beams used is scaled by independent_beams / B: the weight is that of this many
  /// independent beams. It keeps one scan from collapsing a spread set onto a few particles
  /// (premature convergence in global localisation). <= 0: no scaling (amcl's product).
  double independent_beams = 10.0;
  bool do_beamskip = true;                 ///< likelihood_field_prob only
  double beam_skip_distance = 0.25;        ///< m
  double beam_skip_threshold = 0.3;        ///< weight fraction of particles agreeing with a beam
  double beam_skip_error_threshold = 0.9;  ///< fraction of skipped beams that disables skipping
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const LaserModelParams& params);

/// One laser scan in the robot's base frame, ready for the sensor models.
struct PlanarScan {
  double origin_x = 0.0, origin_y = 0.0;  ///< m, laser origin in the base frame
  double range_max = 30.0;                ///< m, readings at or beyond are max readings
  std::vector<double> range;              ///< m, used beams; range_max for a max reading
  std::vector<double> bearing;            ///< rad, each beam's direction in the base frame
  std::size_t maxReadings() const;
};

struct ScanBuildParams {
  double range_min = 0.0;   ///< m, readings below are invalid (and skipped)
  double range_max = 30.0;  ///< m, readings at or beyond (or +inf) are max readings
  int max_beams = 60;       ///< beams used per scan (amcl's laser_max_beams); <= 1: all
};

/// Build a PlanarScan from raw ranges at bearings `angle_min + i * increment` of a laser at
/// planar position (x, y) with yaw `yaw` in the base frame; `flipped` mirrors the bearings
/// (a laser mounted upside down). Subsamples to max_beams with amcl's step; NaN, -inf and
/// readings below range_min are dropped; +inf and readings >= range_max become max readings.
/// `dropped` (optional) receives the count of invalid beams among those considered.
PlanarScan buildPlanarScan(const std::vector<float>& ranges, double angle_min, double increment,
                           double x, double y, double yaw, bool flipped,
                           const ScanBuildParams& params, std::size_t* dropped = nullptr);

class SensorModel {
 public:
  SensorModel(const LaserModelParams& params, const LikelihoodMap* map);
  void setParams(const LaserModelParams& params);
  const LaserModelParams& params() const { return params_; }
  void setMap(const LikelihoodMap* map) {
    map_ = map;
    tables_stale_ = true;  // a new map may reuse the old one's address
  }

  /// The measurement likelihood p(scan | particle) of every particle into `likelihood`
  /// (resized), as the chosen model defines it. For likelihood_field_prob it is stored as
  /// a log-likelihood and `log_domain` is set true.
  /// Beam skipping applies only when `converged` (as amcl: while the set is spread, most
  /// beams disagree with most particles and skipping would discard the evidence).
  /// `mean_pz` (optional) receives each particle's arithmetic mean of the per-beam pz over
  /// the beams used: a bounded, outlier-tolerant agreement score in (0, 1] that the filter's
  /// recovery statistic averages (a few occluded beams lower it a little; a wrong pose, a lot).
  /// `all_beams` (optional) receives the likelihood on every beam, as without skipping (in
  /// the same domain as `likelihood`; equal to it when no beam was skipped).
  void evaluate(const PlanarScan& scan, const ParticleSet& particles, bool converged,
                std::vector<double>* likelihood, bool* log_domain,
                std::vector<double>* mean_pz = nullptr,
                std::vector<double>* all_beams = nullptr) const;

  /// Particles are scored in blocks of this many, spread over the pool's threads (if any).
  static constexpr std::size_t kBlock = 512;

  /// Score the particles on `pool`'s threads (nullptr: on the caller's). The results are the
  /// same bits whatever the pool's size. The pool must outlive the model's use of it.
  void setThreadPool(util::ThreadPool* pool) { pool_ = pool; }

  /// Beams left out by the last beam-skipping evaluation (likelihood_field_prob).
  std::size_t lastSkippedBeams() const { return last_skipped_; }

  /// The per-beam probability pz of an end point at distance `d` (m) from the nearest
  /// obstacle (likelihood-field models), for tests.
  double fieldBeamProbability(double d, double range_max) const;
  /// The per-beam probability pz of reading `r` where the map predicts `expected` (beam).
  double beamProbability(double r, double expected, double range_max) const;

 private:
  void evaluateField(const PlanarScan& scan, const ParticleSet& particles, std::vector<double>* out,
                     std::vector<double>* mean_pz) const;
  void evaluateFieldProb(const PlanarScan& scan, const ParticleSet& particles, bool converged,
                         std::vector<double>* all_beams, std::vector<double>* out,
                         std::vector<double>* mean_pz) const;
  /// The likelihood-field terms (pz^3 and log pz) of every distance the map holds, and each
  /// cell's index into them; rebuilt when the map, the parameters or the scan's range_max
  /// change.
  void refreshTables(double range_max) const;
  /// body(begin, end) over the particles [0, n) in blocks of kBlock, on the pool if there is
  /// one. A block's outputs are its own; sums across blocks are taken in block order.
  void forEachBlock(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body) const;
  void evaluateBeam(const PlanarScan& scan, const ParticleSet& particles, std::vector<double>* out,
                    std::vector<double>* mean_pz) const;

  LaserModelParams params_;
  const LikelihoodMap* map_;
  mutable std::size_t last_skipped_ = 0;
  mutable const LikelihoodMap* table_map_ = nullptr;
  mutable double table_range_max_ = -1.0;
  mutable bool tables_stale_ = true;
  /// The likelihood-field terms of one distance, side by side: one load per beam end point.
  struct CellTerms {
    float log_pz;  ///< log pz (likelihood_field_prob)
    float pz;      ///< pz (the agreement score)
    float cube;    ///< pz^3 (likelihood_field)
    float dist;    ///< m to the nearest obstacle (beam skipping)
  };
  /// The terms of each distinct distance up to max(likelihood_max_dist, beam_skip_distance),
  /// and first the terms of every distance beyond it (and of an end point off the grid). The
  /// distance transform's values are few (a cell's distance is sqrt(i^2 + j^2) cells, less
  /// half a cell), so this table is a few kilobytes and stays in the L1 cache.
  mutable std::vector<CellTerms> terms_;
  /// Each cell's index into terms_, in rows padded to a power of two, and one more entry (0)
  /// for an end point off the grid: two bytes a cell (four when the table has more than 65,536
  /// entries), so that the cells a scan's end points fall on stay in the L2 cache of a
  /// building-sized map too.
  mutable std::vector<std::uint16_t> term_of_cell16_;
  mutable int term_shift_ = 0;  ///< cell (cx, cy)'s entry is (cy << term_shift_) + cx
  mutable std::vector<std::uint32_t> term_of_cell32_;
  util::ThreadPool* pool_ = nullptr;
};

}  // namespace whereami::mcl
