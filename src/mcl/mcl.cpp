#include "whereami/mcl/mcl.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace whereami::mcl {

using geometry::normalizeAngle;
using geometry::Pose2;

void validate(const MclParams& p) {
  const FilterParams& f = p.filter;
  if (f.kld.min_particles < 1) throw std::invalid_argument("min_particles must be >= 1");
  if (f.kld.max_particles < f.kld.min_particles) {
    throw std::invalid_argument("max_particles must be >= min_particles");
  }
  if (!(f.kld.epsilon > 0.0) || !std::isfinite(f.kld.epsilon)) {
    throw std::invalid_argument("kld_err must be a finite number > 0");
  }
  kldQuantile(f.kld.z);  // throws for a bad kld_z
  for (double b : {f.kld.bins.x, f.kld.bins.y, f.kld.bins.yaw}) {
    if (!(b > 0.0) || !std::isfinite(b)) throw std::invalid_argument("kld bin sizes must be > 0");
  }
  if (!(f.update_min_d >= 0.0)) throw std::invalid_argument("update_min_d must be >= 0");
  if (!(f.update_min_a >= 0.0)) throw std::invalid_argument("update_min_a must be >= 0");
  if (f.resample_interval < 1) throw std::invalid_argument("resample_interval must be >= 1");
  if (!(f.recovery_alpha_slow >= 0.0 && f.recovery_alpha_slow <= 1.0)) {
    throw std::invalid_argument("recovery_alpha_slow must be in [0, 1]");
  }
  if (!(f.recovery_alpha_fast >= 0.0 && f.recovery_alpha_fast <= 1.0)) {
    throw std::invalid_argument("recovery_alpha_fast must be in [0, 1]");
  }
  if (f.recovery_alpha_slow > 0.0 && f.recovery_alpha_fast > 0.0 &&
      f.recovery_alpha_fast <= f.recovery_alpha_slow) {
    throw std::invalid_argument("recovery_alpha_fast must be larger than recovery_alpha_slow");
  }
  if (f.recovery_candidates < 1) throw std::invalid_argument("recovery_candidates must be >= 1");
  if (!(f.recovery_reset_threshold >= 0.0 && f.recovery_reset_threshold <= 1.0)) {
    throw std::invalid_argument("recovery_reset_threshold must be in [0, 1]");
  }
  if (!(f.converged_min_weight >= 0.0 && f.converged_min_weight <= 1.0)) {
    throw std::invalid_argument("converged_min_weight must be in [0, 1]");
  }
  if (!(f.converged_max_xy_stddev > 0.0) || !(f.converged_max_yaw_stddev > 0.0)) {
    throw std::invalid_argument("converged_max_xy_stddev and converged_max_yaw_stddev must be > 0");
  }
  if (p.threads < 1 || p.threads > kMaxThreads) {
    throw std::invalid_argument("threads must be in [1, " + std::to_string(kMaxThreads) + "]");
  }
  validate(p.motion);
  validate(p.laser);
}

std::vector<std::string> limitParticleCounts(FilterParams* f) {
  std::vector<std::string> said;
  const auto clamp = [&said](const char* name, std::size_t* n) {
    if (*n <= kParticleLimit) return;
    said.push_back(std::string(name) + " " + std::to_string(*n) + " is more than the " +
                   std::to_string(kParticleLimit) +
                   " particles a filter holds (~150 bytes each): clamped to " +
                   std::to_string(kParticleLimit));
    *n = kParticleLimit;
  };
  clamp("min_particles", &f->kld.min_particles);
  clamp("max_particles", &f->kld.max_particles);
  clamp("global_particles", &f->global_particles);
  return said;
}

Mcl::Mcl(const MclParams& params, std::uint64_t seed)
    : params_(params), rng_(seed), sensor_(params.laser, nullptr) {
  validate(params_);
  if (params_.threads > 1) pool_ = std::make_unique<util::ThreadPool>(params_.threads);
  sensor_.setThreadPool(pool_.get());
}

void Mcl::setParams(const MclParams& params) {
  validate(params);
  sensor_.setParams(params.laser);
  if (params.threads != params_.threads) {
    sensor_.setThreadPool(nullptr);
    pool_.reset();
    if (params.threads > 1) pool_ = std::make_unique<util::ThreadPool>(params.threads);
    sensor_.setThreadPool(pool_.get());
  }
  params_ = params;
}

void Mcl::setMap(const map::OccupancyGrid& grid) {
  auto m = std::make_unique<LikelihoodMap>(grid);
  if (m->freeCellCount() == 0) throw std::invalid_argument("the map has no free cell");
  map_ = std::move(m);
  sensor_.setMap(map_.get());
}

void Mcl::resetRecovery() {
  have_averages_ = false;
  averaged_updates_ = 0;
  w_slow_ = w_fast_ = 0.0;
  first_update_pending_ = true;
  updates_since_resample_ = 0;
}

bool Mcl::initialise(const Pose2& mean, const Eigen::Matrix3d& cov, std::string* why) {
  auto fail = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (!std::isfinite(mean.x) || !std::isfinite(mean.y) || !std::isfinite(mean.yaw)) {
    return fail("the pose is not finite");
  }
  if (!cov.allFinite()) return fail("the covariance has a non-finite entry");
  if ((cov - cov.transpose()).cwiseAbs().maxCoeff() >
      1e-9 * std::max(1.0, cov.cwiseAbs().maxCoeff())) {
    return fail("the covariance is not symmetric");
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (eig.eigenvalues().minCoeff() < -1e-12) {
    return fail("the covariance is not positive semi-definite (an eigenvalue is negative)");
  }
  if (map_ && !map_->contains(mean.x, mean.y)) return fail("the pose is outside the map");
  const Eigen::Matrix3d root =
      eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  const std::size_t n = params_.filter.kld.max_particles;
  particles_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double zx = standardNormal(rng_), zy = standardNormal(rng_), za = standardNormal(rng_);
    const Eigen::Vector3d z(zx, zy, za);  // drawn in this order, whatever the compiler's
    const Eigen::Vector3d d = root * z;
    particles_.set(i, {mean.x + d.x(), mean.y + d.y(), normalizeAngle(mean.yaw + d.z())}, 0.0);
  }
  particles_.setUniformWeights();
  belief_count_ = n;
  resetRecovery();
  global_start_ = false;
  refreshEstimate();
  return true;
}

void Mcl::globalLocalisation() {
  if (!map_) throw std::logic_error("globalLocalisation needs a map");
  std::size_t n = params_.filter.global_particles;
  if (n == 0) n = params_.filter.kld.max_particles;
  particles_.resize(n);
  for (std::size_t i = 0; i < n; ++i) particles_.set(i, map_->sampleFreePose(rng_), 0.0);
  particles_.setUniformWeights();
  belief_count_ = n;
  resetRecovery();
  global_start_ = true;
  refreshEstimate();
}

double Mcl::injectionProbability() const {
  const FilterParams& f = params_.filter;
  if (!have_averages_ || f.recovery_alpha_slow <= 0.0 || f.recovery_alpha_fast <= 0.0) return 0.0;
  if (!(w_slow_ > 0.0)) return 0.0;
  return std::max(0.0, 1.0 - w_fast_ / w_slow_);
}

UpdateResult Mcl::update(const Pose2& odom_pose, const PlanarScan& scan, bool force) {
  UpdateResult result;
  if (!map_ || particles_.empty()) return result;
  if (!have_odom_) {
    last_odom_ = odom_pose;
    have_odom_ = true;
  }
  const double moved = std::hypot(odom_pose.x - last_odom_.x, odom_pose.y - last_odom_.y);
  const double turned = std::fabs(normalizeAngle(odom_pose.yaw - last_odom_.yaw));
  const FilterParams& f = params_.filter;
  const bool due = moved >= f.update_min_d || turned >= f.update_min_a;
  if (!due && !force && !first_update_pending_) return result;

  if (moved > 0.0 || turned > 0.0)
    sampleMotion(params_.motion, last_odom_, odom_pose, &particles_, rng_);
  last_odom_ = odom_pose;

  // A scan with no beam the model can use carries no evidence: motion only.
  const std::size_t usable = params_.laser.type == LaserModelType::kBeam
                                 ? scan.range.size()
                                 : scan.range.size() - scan.maxReadings();
  if (usable == 0) {
    refreshEstimate();
    return result;
  }
  first_update_pending_ = false;
  result.updated = true;

  bool log_domain = false;
  sensor_.evaluate(scan, particles_, estimate_.converged, &likelihood_, &log_domain, &agreement_,
                   &unskipped_);
  const std::size_t n = particles_.size();
  // The recovery statistic: the belief's expected per-beam agreement (mean pz) with the scan,
  // bounded and independent of the particle count and of how many beams came back. Particles
  // injected by the last resampling are not part of the belief: leaving them out keeps
  // injection from lowering w_fast and so feeding itself.
  const std::size_t belief = std::min(n, belief_count_);
  double prior = 0.0, agreement = 0.0;
  for (std::size_t i = 0; i < belief; ++i) {
    prior += particles_.weight[i];
    agreement += particles_.weight[i] * agreement_[i];
  }
  const double per_beam = prior > 0.0 ? agreement / prior : 0.0;
  // The scan's evidence for the belief, log sum_i w_i p(z | x_i): recovery weighs scan-selected
  // guesses against it, on the same beams the guesses are scored on, all of them. With beam
  // skipping the belief would be scored only on the beams it explains: at a wrong place those
  // leave out the very beams that tell the places apart, and the guesses found where the scan
  // really fits would never outweigh it.
  log_evidence_ = NAN;
  if (sensor_.lastSkippedBeams() > 0) {
    log_evidence_ = logEvidence(particles_.weight, unskipped_, log_domain);
  }
  if (log_domain) {
    const double lmax = *std::max_element(likelihood_.begin(), likelihood_.end());
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      particles_.weight[i] *= std::exp(likelihood_[i] - lmax);
      sum += particles_.weight[i];
    }
    if (std::isnan(log_evidence_)) log_evidence_ = lmax + std::log(sum);
  } else {
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      particles_.weight[i] *= likelihood_[i];
      sum += particles_.weight[i];
    }
    if (std::isnan(log_evidence_)) log_evidence_ = std::log(sum);
  }
  belief_count_ = n;
  const double total = particles_.normalise();
  result.w_avg = per_beam;
  if (total > 0.0 && std::isfinite(per_beam) && per_beam > 0.0) {
    if (!have_averages_) {
      // After a global start the long-term average starts at the agreement of a perfectly
      // explained scan, not at this first scan's (the spread set's low value): a set that then
      // converges on the wrong place is found out. After an initial pose it starts at the
      // first scan's, as amcl's: a spread around a given pose is not a lost robot.
      w_fast_ = per_beam;
      w_slow_ =
          global_start_
              ? std::max(per_beam, std::min(1.0, sensor_.fieldBeamProbability(0.0, scan.range_max)))
              : per_beam;
      have_averages_ = true;
    } else {
      // Warm-up: over its first few (kWarmUp) updates w_slow is the plain mean of the updates
      // so far, so the first scan's value, taken while the set is still spread round the
      // initial pose, does not linger. After a global start w_slow does not warm up: it starts
      // at, and slowly leaves, the value of a perfect scan.
      constexpr std::size_t kWarmUp = 10;
      ++averaged_updates_;
      const double k = static_cast<double>(averaged_updates_ + 1);
      const double a_slow = global_start_ || averaged_updates_ > kWarmUp
                                ? f.recovery_alpha_slow
                                : std::max(f.recovery_alpha_slow, 1.0 / k);
      w_slow_ += a_slow * (per_beam - w_slow_);
      w_fast_ += f.recovery_alpha_fast * (per_beam - w_fast_);
    }
    // Until the set has converged the agreement rises as it narrows: let the long-term average
    // rise with it, or it stays at the spread set's level and a later loss goes unnoticed.
    if (!estimate_.converged) w_slow_ = std::max(w_slow_, w_fast_);
  }

  if (++updates_since_resample_ >= f.resample_interval) {
    updates_since_resample_ = 0;
    if (!f.selective_resampling ||
        particles_.effectiveSampleSize() < 0.5 * static_cast<double>(particles_.size())) {
      resample(scan, &result);
    }
  }
  refreshEstimate();
  return result;
}

void Mcl::resample(const PlanarScan& scan, UpdateResult* result) {
  // The belief keeps the particles KLD sampling asks for; random particles come on top, as a
  // fraction of max_particles (not of the belief's count, which is small once converged: a
  // kidnapped robot needs many guesses over the whole map, not a fraction of a few hundred).
  const std::size_t max_n = params_.filter.kld.max_particles;
  const std::size_t kld_n = kldSampleCount(particles_, params_.filter.kld, rng_, &bins_);
  const double p = injectionProbability();
  std::size_t random = 0;
  if (p > 0.0) random = std::binomial_distribution<std::size_t>(max_n, std::min(p, 1.0))(rng_);
  const std::size_t n = std::max(kld_n, std::min(max_n, kld_n + random));
  random = std::min(random, n);
  systematicResample(particles_, n - random, rng_, &scratch_);
  scratch_.resize(n);
  const double log_mean = drawRecoveryParticles(scan, random, n - random, &scratch_);
  // The random particles stand for the probability p that the belief is wrong, spread over
  // the whole map: together they weigh p, the belief 1 - p. (Uniform weights would give a few
  // hundred guesses as much say as the tracked pose, and one lucky guess during an occlusion
  // would take over.)
  const std::size_t kept = n - random;
  if (random == 0 || kept == 0) {
    scratch_.setUniformWeights();
  } else {
    // Mixture weighting: "lost" (uniform over the map) against the belief, the prior odds
    // p : 1 - p times the scan's evidence for each (the candidates' mean likelihood against
    // the belief's). A pose the belief already explains well leaves the guesses light, however
    // good the best of them looks; a belief the scan contradicts hands the guesses the weight.
    double pr = std::min(p, 1.0);
    if (std::isfinite(log_mean) && std::isfinite(log_evidence_) && pr < 1.0) {
      const double odds = std::log(pr / (1.0 - pr)) + log_mean - log_evidence_;
      pr = 1.0 / (1.0 + std::exp(-odds));
    }
    const double wk = (1.0 - pr) / static_cast<double>(kept), wr = pr / static_cast<double>(random);
    for (std::size_t i = 0; i < n; ++i) scratch_.weight[i] = i < kept ? wk : wr;
  }
  std::swap(particles_, scratch_);
  belief_count_ = n - random;
  result->resampled = true;
  result->injected = random;
}

double Mcl::drawRecoveryParticles(const PlanarScan& scan, std::size_t count, std::size_t first,
                                  ParticleSet* out) {
  const std::size_t k = static_cast<std::size_t>(std::max(1, params_.filter.recovery_candidates));
  if (count == 0) return NAN;
  if (k <= 1 || injectionProbability() < params_.filter.recovery_reset_threshold) {
    for (std::size_t i = first; i < first + count; ++i)
      out->set(i, map_->sampleFreePose(rng_), 0.0);
    return NAN;
  }
  // Sensor resetting: k candidates per particle, uniform over the free cells, each weighed by
  // the scan; the particles are drawn from them in proportion to that weight. A lost robot's
  // guesses then start where the scan could have been taken (along a corridor, say), not
  // anywhere in the building.
  candidates_.resize(count * k);
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    candidates_.set(i, map_->sampleFreePose(rng_), 0.0);
  }
  bool log_domain = false;
  sensor_.evaluate(scan, candidates_, false, &candidate_likelihood_, &log_domain);
  const std::size_t m = candidates_.size();
  double log_mean;
  if (log_domain) {
    const double lmax =
        *std::max_element(candidate_likelihood_.begin(), candidate_likelihood_.end());
    for (std::size_t i = 0; i < m; ++i) {
      candidates_.weight[i] = std::exp(candidate_likelihood_[i] - lmax);
    }
    log_mean = lmax + std::log(candidates_.normalise() / static_cast<double>(m));
  } else {
    for (std::size_t i = 0; i < m; ++i) candidates_.weight[i] = candidate_likelihood_[i];
    log_mean = std::log(candidates_.normalise() / static_cast<double>(m));
  }
  systematicResample(candidates_, count, rng_, &drawn_);
  for (std::size_t i = 0; i < count; ++i) out->set(first + i, drawn_.pose(i), 0.0);
  return log_mean;
}

double Mcl::logEvidence(const std::vector<double>& weight, const std::vector<double>& likelihood,
                        bool log_domain) {
  double lmax = 0.0;
  if (log_domain) lmax = *std::max_element(likelihood.begin(), likelihood.end());
  double sum = 0.0;
  for (std::size_t i = 0; i < weight.size(); ++i) {
    sum += weight[i] * (log_domain ? std::exp(likelihood[i] - lmax) : likelihood[i]);
  }
  return lmax + std::log(sum);
}

void Mcl::refreshEstimate() {
  // The estimate is the belief's: freshly injected guesses, not yet weighed by any scan, are
  // left out. In a small map they are dense enough to chain the belief's bins to others and
  // inflate its cluster's covariance (dropping `converged`, and with it beam skipping, in the
  // middle of an occlusion). A guess the next scan confirms is resampled into the belief.
  const ParticleSet* set = &particles_;
  if (belief_count_ > 0 && belief_count_ < particles_.size()) {
    belief_view_.resize(belief_count_);
    std::copy_n(particles_.x.begin(), belief_count_, belief_view_.x.begin());
    std::copy_n(particles_.y.begin(), belief_count_, belief_view_.y.begin());
    std::copy_n(particles_.yaw.begin(), belief_count_, belief_view_.yaw.begin());
    std::copy_n(particles_.weight.begin(), belief_count_, belief_view_.weight.begin());
    if (belief_view_.normalise() > 0.0) set = &belief_view_;
  }
  clusters_ = clusterParticles(*set, params_.filter.kld.bins, &bins_);
  estimate_ = Estimate{};
  if (clusters_.empty()) return;
  const Cluster& best = clusters_.front();
  estimate_.valid = true;
  estimate_.pose = best.mean;
  estimate_.covariance = best.covariance;
  estimate_.weight = best.weight;
  estimate_.clusters = clusters_.size();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> xy(best.covariance.topLeftCorner<2, 2>());
  const double xy_sd = std::sqrt(std::max(0.0, xy.eigenvalues().maxCoeff()));
  const double yaw_sd = std::sqrt(std::max(0.0, best.covariance(2, 2)));
  const FilterParams& f = params_.filter;
  estimate_.converged = best.weight >= f.converged_min_weight &&
                        xy_sd <= f.converged_max_xy_stddev && yaw_sd <= f.converged_max_yaw_stddev;
}

}  // namespace whereami::mcl
