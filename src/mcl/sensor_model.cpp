#include "whereami/mcl/sensor_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace whereami::mcl {

bool parseLaserModelType(const std::string& name, LaserModelType* type) {
  if (name == "beam")
    *type = LaserModelType::kBeam;
  else if (name == "likelihood_field")
    *type = LaserModelType::kLikelihoodField;
  else if (name == "likelihood_field_prob")
    *type = LaserModelType::kLikelihoodFieldProb;
  else
    return false;
  return true;
}

std::string toString(LaserModelType type) {
  switch (type) {
    case LaserModelType::kBeam:
      return "beam";
    case LaserModelType::kLikelihoodField:
      return "likelihood_field";
    case LaserModelType::kLikelihoodFieldProb:
      return "likelihood_field_prob";
  }
  return "?";
}

void validate(const LaserModelParams& p) {
  auto nonneg = [](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string(name) + " must be a finite number >= 0");
    }
  };
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string(name) + " must be a finite number > 0");
    }
  };
  nonneg(p.z_hit, "laser_z_hit");
  nonneg(p.z_short, "laser_z_short");
  nonneg(p.z_max, "laser_z_max");
  nonneg(p.z_rand, "laser_z_rand");
  positive(p.sigma_hit, "laser_sigma_hit");
  positive(p.lambda_short, "laser_lambda_short");
  positive(p.likelihood_max_dist, "laser_likelihood_max_dist");
  nonneg(p.beam_skip_distance, "beam_skip_distance");
  if (!std::isfinite(p.independent_beams)) {
    throw std::invalid_argument("laser_independent_beams must be a finite number");
  }
  if (!(p.beam_skip_threshold >= 0.0 && p.beam_skip_threshold <= 1.0)) {
    throw std::invalid_argument("beam_skip_threshold must be in [0, 1]");
  }
  if (!(p.beam_skip_error_threshold >= 0.0 && p.beam_skip_error_threshold <= 1.0)) {
    throw std::invalid_argument("beam_skip_error_threshold must be in [0, 1]");
  }
  if (p.z_hit + p.z_short + p.z_max + p.z_rand <= 0.0) {
    throw std::invalid_argument(
        "laser_z_hit + laser_z_short + laser_z_max + laser_z_rand must be > 0");
  }
}

std::size_t PlanarScan::maxReadings() const {
  return static_cast<std::size_t>(
      std::count_if(range.begin(), range.end(), [&](double r) { return r >= range_max; }));
}

PlanarScan buildPlanarScan(const std::vector<float>& ranges, double angle_min, double increment,
                           double x, double y, double yaw, bool flipped,
                           const ScanBuildParams& params, std::size_t* dropped) {
  PlanarScan scan;
  scan.origin_x = x;
  scan.origin_y = y;
  scan.range_max = params.range_max;
  const std::size_t n = ranges.size();
  std::size_t step = 1;
  if (params.max_beams > 1 && n > 1) {
    step = std::max<std::size_t>(1, (n - 1) / static_cast<std::size_t>(params.max_beams - 1));
  }
  std::size_t bad = 0;
  scan.range.reserve(n / step + 1);
  scan.bearing.reserve(n / step + 1);
  for (std::size_t i = 0; i < n; i += step) {
    const double r = ranges[i];
    double used;
    if (std::isnan(r) || r < params.range_min || r < 0.0) {
      ++bad;  // NaN (an error), -inf (too close) or below the minimum range
      continue;
    }
    used = r >= params.range_max ? params.range_max : r;  // +inf: no return within range
    const double a = angle_min + static_cast<double>(i) * increment;
    scan.range.push_back(used);
    scan.bearing.push_back(geometry::normalizeAngle(flipped ? yaw - a : yaw + a));
  }
  if (dropped) *dropped = bad;
  return scan;
}

SensorModel::SensorModel(const LaserModelParams& params, const LikelihoodMap* map)
    : params_(params), map_(map) {
  validate(params_);
}

void SensorModel::setParams(const LaserModelParams& params) {
  validate(params);
  params_ = params;
  tables_stale_ = true;
}

double SensorModel::fieldBeamProbability(double d, double range_max) const {
  d = std::min(d, params_.likelihood_max_dist);
  const double s = params_.sigma_hit;
  return params_.z_hit * std::exp(-d * d / (2.0 * s * s)) + params_.z_rand / range_max;
}

double SensorModel::beamProbability(double r, double expected, double range_max) const {
  const double z = r - expected;
  const double s = params_.sigma_hit;
  double pz = params_.z_hit * std::exp(-z * z / (2.0 * s * s));
  if (z < 0.0) pz += params_.z_short * params_.lambda_short * std::exp(-params_.lambda_short * r);
  if (r >= range_max)
    pz += params_.z_max;
  else
    pz += params_.z_rand / range_max;
  return pz;
}

void SensorModel::refreshTables(double range_max) const {
  if (!tables_stale_ && table_map_ == map_ && table_range_max_ == range_max) return;
  const auto& dist = map_->obstacleDistances();
  cube_table_.resize(dist.size());
  log_table_.resize(dist.size());
  pz_table_.resize(dist.size());
  for (std::size_t i = 0; i < dist.size(); ++i) {
    const double pz = fieldBeamProbability(dist[i], range_max);
    cube_table_[i] = static_cast<float>(pz * pz * pz);
    log_table_[i] = static_cast<float>(std::log(pz));
    pz_table_[i] = static_cast<float>(pz);
  }
  const double outside = fieldBeamProbability(params_.likelihood_max_dist, range_max);
  pz_outside_ = static_cast<float>(outside);
  cube_outside_ = static_cast<float>(outside * outside * outside);
  log_outside_ = static_cast<float>(std::log(outside));
  table_map_ = map_;
  table_range_max_ = range_max;
  tables_stale_ = false;
}

void SensorModel::evaluate(const PlanarScan& scan, const ParticleSet& particles, bool converged,
                           std::vector<double>* likelihood, bool* log_domain,
                           std::vector<double>* mean_pz, std::vector<double>* all_beams) const {
  likelihood->assign(particles.size(),
                     params_.type == LaserModelType::kLikelihoodFieldProb ? 0.0 : 1.0);
  std::vector<double> unused;
  if (!mean_pz) mean_pz = &unused;
  mean_pz->assign(particles.size(), 0.0);
  *log_domain = params_.type == LaserModelType::kLikelihoodFieldProb;
  last_skipped_ = 0;
  if (all_beams) all_beams->clear();
  if (!map_ || particles.empty() || scan.range.empty()) {
    if (all_beams) *all_beams = *likelihood;
    return;
  }
  switch (params_.type) {
    case LaserModelType::kLikelihoodField:
      evaluateField(scan, particles, likelihood, mean_pz);
      break;
    case LaserModelType::kLikelihoodFieldProb:
      evaluateFieldProb(scan, particles, converged, all_beams, likelihood, mean_pz);
      break;
    case LaserModelType::kBeam:
      evaluateBeam(scan, particles, likelihood, mean_pz);
      break;
  }
  if (all_beams && all_beams->empty()) *all_beams = *likelihood;  // nothing was skipped
}

namespace {

// Where a particle's beams end, as cells of the grid. The end points of the non-max beams are
// computed once per scan in the base frame (in cells); each particle is placed in the grid's
// frame once, and each end point then costs a rotation, a translation and a bounds check.
class EndPointCells {
 public:
  EndPointCells(const LikelihoodMap& map, const PlanarScan& scan)
      : w_(map.width()),
        h_(map.height()),
        inv_res_(1.0 / map.resolution()),
        origin_(map.origin()),
        oc_(std::cos(origin_.yaw)),
        os_(std::sin(origin_.yaw)) {
    for (std::size_t j = 0; j < scan.range.size(); ++j) {
      if (scan.range[j] >= scan.range_max) continue;
      ex_.push_back((scan.origin_x + scan.range[j] * std::cos(scan.bearing[j])) * inv_res_);
      ey_.push_back((scan.origin_y + scan.range[j] * std::sin(scan.bearing[j])) * inv_res_);
    }
  }
  std::size_t beams() const { return ex_.size(); }

  void place(double x, double y, double yaw) {
    const double rx = x - origin_.x, ry = y - origin_.y;
    px_ = (oc_ * rx + os_ * ry) * inv_res_;
    py_ = (-os_ * rx + oc_ * ry) * inv_res_;
    c_ = std::cos(yaw - origin_.yaw);
    s_ = std::sin(yaw - origin_.yaw);
  }
  /// The cell index of beam j's end point for the placed particle; -1 off the grid.
  std::ptrdiff_t cell(std::size_t j) const {
    const double gx = px_ + c_ * ex_[j] - s_ * ey_[j];
    const double gy = py_ + s_ * ex_[j] + c_ * ey_[j];
    if (!(gx >= 0.0 && gy >= 0.0 && gx < w_ && gy < h_)) return -1;
    return static_cast<std::ptrdiff_t>(gy) * w_ + static_cast<std::ptrdiff_t>(gx);
  }

 private:
  int w_, h_;
  double inv_res_;
  geometry::Pose2 origin_;
  double oc_, os_;
  std::vector<double> ex_, ey_;
  double px_ = 0.0, py_ = 0.0, c_ = 1.0, s_ = 0.0;
};

}  // namespace

void SensorModel::evaluateField(const PlanarScan& scan, const ParticleSet& set,
                                std::vector<double>* out, std::vector<double>* mean_pz) const {
  refreshTables(scan.range_max);
  EndPointCells ends(*map_, scan);
  const std::size_t beams = ends.beams();
  const float* table = cube_table_.data();
  const float* pz = pz_table_.data();
  for (std::size_t i = 0; i < set.size(); ++i) {
    ends.place(set.x[i], set.y[i], set.yaw[i]);
    double p = 1.0, agree = 0.0;
    for (std::size_t j = 0; j < beams; ++j) {
      const std::ptrdiff_t k = ends.cell(j);
      p += k >= 0 ? table[k] : cube_outside_;
      agree += k >= 0 ? pz[k] : pz_outside_;
    }
    (*out)[i] = p;
    (*mean_pz)[i] = beams ? agree / static_cast<double>(beams) : 0.0;
  }
}

void SensorModel::evaluateFieldProb(const PlanarScan& scan, const ParticleSet& set, bool converged,
                                    std::vector<double>* all_beams, std::vector<double>* out,
                                    std::vector<double>* mean_pz) const {
  refreshTables(scan.range_max);
  EndPointCells ends(*map_, scan);
  const std::size_t beams = ends.beams(), n = set.size();
  // (No beam, nothing to skip: every particle scores log 1.)
  const bool skipping = params_.do_beamskip && converged && beams > 0;
  const double independent = params_.independent_beams;
  auto scale = [independent](std::size_t used) {
    return independent > 0.0 && used > 0 ? independent / static_cast<double>(used) : 1.0;
  };
  const auto& dist = map_->obstacleDistances();
  const float skip_d = static_cast<float>(params_.beam_skip_distance);
  // Agreement is weighed by the particles' prior weights, not counted: a beam is kept when
  // enough of the *belief* explains it. Counting would let a crowd of light recovery guesses,
  // which explain nothing in particular, switch skipping off just when an occlusion needs it.
  std::vector<double> agree(skipping ? beams : 0, 0.0);
  double total_weight = 0.0;
  if (skipping) scratch_.resize(n * beams);
  for (std::size_t i = 0; i < n; ++i) {
    ends.place(set.x[i], set.y[i], set.yaw[i]);
    const double w = set.weight[i];
    total_weight += w;
    double log_p = 0.0, score = 0.0;
    for (std::size_t j = 0; j < beams; ++j) {
      const std::ptrdiff_t k = ends.cell(j);
      float lz = log_outside_, pz = pz_outside_;
      if (k >= 0) {
        lz = log_table_[k];
        pz = pz_table_[k];
        if (skipping && dist[k] < skip_d) agree[j] += w;
      }
      score += pz;
      if (skipping)
        scratch_[i * beams + j] = lz;
      else
        log_p += lz;
    }
    (*out)[i] = log_p * scale(beams);
    (*mean_pz)[i] = beams ? score / static_cast<double>(beams) : 0.0;
  }
  if (!skipping) return;
  // Keep the beams that enough of the belief explains; if too few are left, keep them all.
  std::vector<char> use(beams, 0);
  std::size_t skipped = 0;
  for (std::size_t j = 0; j < beams; ++j) {
    use[j] = total_weight > 0.0 && agree[j] / total_weight > params_.beam_skip_threshold;
    if (!use[j]) ++skipped;
  }
  if (static_cast<double>(skipped) >=
      params_.beam_skip_error_threshold * static_cast<double>(beams)) {
    std::fill(use.begin(), use.end(), 1);
    skipped = 0;
  }
  last_skipped_ = skipped;
  const double k = scale(beams - skipped), k_all = scale(beams);
  if (all_beams && skipped > 0) all_beams->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    double log_p = 0.0, log_all = 0.0;
    const float* row = &scratch_[i * beams];
    for (std::size_t j = 0; j < beams; ++j) {
      if (use[j]) log_p += row[j];
      log_all += row[j];
    }
    (*out)[i] = log_p * k;
    if (all_beams && skipped > 0) (*all_beams)[i] = log_all * k_all;
  }
}

void SensorModel::evaluateBeam(const PlanarScan& scan, const ParticleSet& set,
                               std::vector<double>* out, std::vector<double>* mean_pz) const {
  const std::size_t beams = scan.range.size();
  for (std::size_t i = 0; i < set.size(); ++i) {
    const double c = std::cos(set.yaw[i]), s = std::sin(set.yaw[i]);
    const double lx = set.x[i] + c * scan.origin_x - s * scan.origin_y;
    const double ly = set.y[i] + s * scan.origin_x + c * scan.origin_y;
    double p = 1.0, score = 0.0;
    for (std::size_t j = 0; j < beams; ++j) {
      const double expected = map_->castRay(lx, ly, set.yaw[i] + scan.bearing[j], scan.range_max);
      const double pz = beamProbability(scan.range[j], expected, scan.range_max);
      p += pz * pz * pz;
      score += std::min(pz, 1.0);
    }
    (*out)[i] = p;
    (*mean_pz)[i] = beams ? score / static_cast<double>(beams) : 0.0;
  }
}

}  // namespace whereami::mcl
