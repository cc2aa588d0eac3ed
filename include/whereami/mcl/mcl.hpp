// Adaptive Monte Carlo localisation (Probabilistic Robotics, table 8.3 augmented MCL, with
// KLD sampling, table 8.4): odometry prediction, laser correction, systematic resampling of
// a KLD-sized set with random particles injected from free space when the short-term average
// likelihood falls below the long-term one (w_fast / w_slow), and a clustered pose estimate.
// No ROS: the node feeds odometry poses and PlanarScans and reads the estimate.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/clustering.hpp"
#include "whereami/mcl/kld.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/mcl/motion_model.hpp"
#include "whereami/mcl/particle_set.hpp"
#include "whereami/mcl/random.hpp"
#include "whereami/mcl/resampling.hpp"
#include "whereami/mcl/sensor_model.hpp"

namespace whereami::mcl {

struct FilterParams {
  KldParams kld;                      ///< min/max_particles, kld_err, kld_z, bin sizes
  double update_min_d = 0.1;          ///< m of travel before a filter update
  double update_min_a = 0.2;          ///< rad of rotation before a filter update
  int resample_interval = 1;          ///< filter updates per resampling
  bool selective_resampling = false;  ///< resample only when N_eff < N / 2
  double recovery_alpha_slow = 0.01;  ///< long-term likelihood average rate; 0: no recovery
  double recovery_alpha_fast = 0.1;   ///< short-term likelihood average rate; 0: no recovery
  /// Recovery particles are drawn from this many uniform candidates each, in proportion to
  /// how well they explain the current scan (sensor resetting); 1: plain uniform injection.
  int recovery_candidates = 30;
  /// ... but only while the injection probability 1 - w_fast / w_slow is at least this.
  double recovery_reset_threshold = 0.15;
  /// Particles for global (re)initialisation; 0: max_particles.
  std::size_t global_particles = 20000;
  /// Converged: the best cluster holds at least this weight...
  double converged_min_weight = 0.75;
  /// ... its position standard deviation (largest axis) is at most this [m] ...
  double converged_max_xy_stddev = 0.2;
  /// ... and its yaw standard deviation at most this [rad].
  double converged_max_yaw_stddev = 0.15;
};

struct MclParams {
  FilterParams filter;
  MotionModelParams motion;
  LaserModelParams laser;
  /// Threads that score the particles against a scan (the caller's included), 1..kMaxThreads.
  /// The filter's results are the same bits for every count (the node's ~threads).
  int threads = 1;
};

constexpr int kMaxThreads = 64;

/// Throws std::invalid_argument naming the offending parameter.
void validate(const MclParams& params);

/// The most particles a filter holds (min_particles, max_particles, global_particles): up to
/// ~150 bytes each across the set, the resampling buffers and the KLD bins, so 0.1-0.3 GB at
/// this count (a global start at it: 107 MB resident, measured). A user's larger value (amcl takes any, and allocates until the kernel's OOM killer
/// ends it) is clamped by limitParticleCounts.
constexpr std::size_t kParticleLimit = 2000000;

/// Clamps min_particles, max_particles and global_particles to kParticleLimit. Returns one
/// line per parameter clamped, naming it and both values (empty: nothing changed).
std::vector<std::string> limitParticleCounts(FilterParams* filter);

struct Estimate {
  geometry::Pose2 pose;                                  ///< the best cluster's mean
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< of the best cluster
  double weight = 0.0;                                   ///< best cluster's weight
  std::size_t clusters = 0;
  bool converged = false;
  bool valid = false;  ///< false before the filter is initialised
};

struct UpdateResult {
  bool updated = false;  ///< a sensor update ran
  bool resampled = false;
  std::size_t injected = 0;  ///< random particles added by this resampling
  double w_avg = 0.0;        ///< the scan's average likelihood per beam (recovery statistic)
};

class Mcl {
 public:
  Mcl(const MclParams& params, std::uint64_t seed);

  /// Replace the parameters (validated first; throws std::invalid_argument and keeps the old
  /// ones on error). The particles are kept.
  void setParams(const MclParams& params);
  const MclParams& params() const { return params_; }

  /// Use a new map. Throws std::invalid_argument when it is empty or has no free cell; the old
  /// map is kept then. The particles are kept (call initialise or globalLocalisation).
  void setMap(const map::OccupancyGrid& grid);
  bool hasMap() const { return map_ != nullptr; }
  const LikelihoodMap& map() const { return *map_; }

  /// Particles drawn from N(mean, covariance) (max_particles of them, as amcl). False, with
  /// the reason and the filter unchanged, when the covariance is not symmetric positive
  /// semi-definite or has a non-finite entry, or the mean is off the map.
  bool initialise(const geometry::Pose2& mean, const Eigen::Matrix3d& covariance,
                  std::string* why = nullptr);
  /// Particles spread uniformly over the free cells (global localisation). Requires a map.
  void globalLocalisation();
  bool initialised() const { return !particles_.empty(); }

  /// One step: odometry pose now (odom frame) and the scan taken there. The filter updates
  /// when the robot moved update_min_d / turned update_min_a since the last update, on the
  /// first scan after (re)initialisation, or when `force` (a no-motion update).
  UpdateResult update(const geometry::Pose2& odom_pose, const PlanarScan& scan, bool force = false);
  /// Forget the odometry reference (after a time jump): the next pose is taken as the new
  /// reference without moving the particles.
  void resetOdometry() { have_odom_ = false; }

  const ParticleSet& particles() const { return particles_; }
  const Estimate& estimate() const { return estimate_; }
  const std::vector<Cluster>& clusters() const { return clusters_; }
  /// Long- and short-term averages of the per-beam measurement likelihood (augmented MCL).
  double wSlow() const { return w_slow_; }
  double wFast() const { return w_fast_; }
  /// The fraction of random particles the next resampling would inject.
  double injectionProbability() const;

 private:
  void refreshEstimate();
  void resetRecovery();
  void resample(const PlanarScan& scan, UpdateResult* result);
  /// Draws `count` recovery particles into out[first...]; returns the log of the candidates'
  /// mean likelihood (NaN for plain uniform draws).
  double drawRecoveryParticles(const PlanarScan& scan, std::size_t count, std::size_t first,
                               ParticleSet* out);

  MclParams params_;
  Rng rng_;
  std::unique_ptr<LikelihoodMap> map_;
  std::unique_ptr<util::ThreadPool> pool_;  ///< when threads > 1
  SensorModel sensor_;
  ParticleSet particles_, scratch_, candidates_, drawn_;
  std::vector<double> candidate_likelihood_;
  std::vector<double> likelihood_, agreement_;
  BinSet bins_;
  std::vector<Cluster> clusters_;
  ParticleSet belief_view_;        ///< the belief without fresh guesses, for the estimate
  std::vector<double> unskipped_;  ///< the belief's likelihoods on all beams, when skipping
  /// log sum_i weight_i p_i for likelihoods p (or log p when log_domain).
  static double logEvidence(const std::vector<double>& weight,
                            const std::vector<double>& likelihood, bool log_domain);
  Estimate estimate_;
  geometry::Pose2 last_odom_;
  bool have_odom_ = false;
  bool first_update_pending_ = true;
  int updates_since_resample_ = 0;
  bool have_averages_ = false;
  double w_slow_ = 0.0, w_fast_ = 0.0;
  double log_evidence_ = NAN;         ///< log sum_i w_i p(z | x_i) of the last sensor update
  std::size_t averaged_updates_ = 0;  ///< updates since the averages were seeded
  bool global_start_ = false;         ///< the set was last (re)initialised globally
  std::size_t belief_count_ = 0;      ///< particles [0, belief_count_) are not freshly injected
};

}  // namespace whereami::mcl
