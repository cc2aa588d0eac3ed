#include "whereami/mcl/sensor_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <unordered_map>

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
  const auto terms_of = [&](double d, float stored) {
    const double pz = fieldBeamProbability(d, range_max);
    return CellTerms{static_cast<float>(std::log(pz)), static_cast<float>(pz),
                     static_cast<float>(pz * pz * pz), stored};
  };
  // Beyond `cap` every distance scores as likelihood_max_dist does and none is within
  // beam_skip_distance: one entry, 0, serves them all and the end points off the grid.
  const float cap =
      static_cast<float>(std::max(params_.likelihood_max_dist, params_.beam_skip_distance));
  terms_.clear();
  terms_.push_back(terms_of(params_.likelihood_max_dist, INFINITY));
  std::unordered_map<std::uint32_t, std::uint32_t> entry;  // a distance's bits -> its index
  const auto index_of = [&](float d) -> std::uint32_t {
    if (!(d <= cap)) return 0;
    std::uint32_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    const auto found = entry.emplace(bits, static_cast<std::uint32_t>(terms_.size()));
    if (found.second) terms_.push_back(terms_of(d, d));
    return found.first->second;
  };
  // Rows padded to a power of two: an end point's entry is at (row << shift) + column, which
  // the end points' loop computes four at a time (SSE2 has no 32-bit multiply).
  const std::size_t w = static_cast<std::size_t>(map_->width());
  const std::size_t h = static_cast<std::size_t>(map_->height());
  term_shift_ = 0;
  while ((std::size_t{1} << term_shift_) < w) ++term_shift_;
  const std::size_t padded = h << term_shift_;
  if (padded >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw std::length_error("the map's " + std::to_string(w) + " x " + std::to_string(h) +
                            " cells are too many for the likelihood field");
  }
  // Each cell's entry, found once; kept in two bytes a cell when the table allows.
  term_of_cell16_.clear();
  term_of_cell32_.assign(padded + 1, 0);  // padding and the last entry (off the grid): 0
  for (std::size_t cy = 0; cy < h; ++cy) {
    for (std::size_t cx = 0; cx < w; ++cx) {
      term_of_cell32_[(cy << term_shift_) + cx] = index_of(dist[cy * w + cx]);
    }
  }
  if (terms_.size() <= 65536) {
    term_of_cell16_.assign(term_of_cell32_.begin(), term_of_cell32_.end());
    std::vector<std::uint32_t>().swap(term_of_cell32_);
  }
  table_map_ = map_;
  table_range_max_ = range_max;
  tables_stale_ = false;
}

void SensorModel::forEachBlock(std::size_t n,
                               const std::function<void(std::size_t, std::size_t)>& body) const {
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  const auto run = [&](std::size_t b) { body(b * kBlock, std::min(n, (b + 1) * kBlock)); };
  if (pool_) {
    pool_->forEachBlock(blocks, run);
  } else {
    for (std::size_t b = 0; b < blocks; ++b) run(b);
  }
}

void SensorModel::evaluate(const PlanarScan& scan, const ParticleSet& particles, bool converged,
                           std::vector<double>* likelihood, bool* log_domain,
                           std::vector<double>* mean_pz, std::vector<double>* all_beams) const {
  std::vector<double> unused;
  if (!mean_pz) mean_pz = &unused;
  *log_domain = params_.type == LaserModelType::kLikelihoodFieldProb;
  last_skipped_ = 0;
  if (all_beams) all_beams->clear();
  if (!map_ || particles.empty() || scan.range.empty()) {
    likelihood->assign(particles.size(), *log_domain ? 0.0 : 1.0);
    mean_pz->assign(particles.size(), 0.0);
    if (all_beams) *all_beams = *likelihood;
    return;
  }
  // Every particle's entries are written by the model below (in parallel): no serial fill.
  likelihood->resize(particles.size());
  mean_pz->resize(particles.size());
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

// body(term_of) with each cell's index into the terms table, in whichever width it was built.
template <class Body>
void withTermIndex(const std::vector<std::uint16_t>& narrow, const std::vector<std::uint32_t>& wide,
                   Body&& body) {
  if (!narrow.empty()) {
    body(narrow.data());
  } else {
    body(wide.data());
  }
}

// body(j, k) for every beam j in order, with k = j % 4: the partial sum the beam's terms go
// into. A particle's sums over its beams then run as four independent chains of additions that
// overlap in the processor, instead of one chain in which each add waits for the last (that
// wait, not the memory, bounded the model). The order is fixed, so the result is the same bits
// every time and on every thread.
template <class Body>
inline void forEachBeam4(std::size_t beams, Body&& body) {
  std::size_t j = 0;
  for (; j + 4 <= beams; j += 4) {
    body(j, 0);
    body(j + 1, 1);
    body(j + 2, 2);
    body(j + 3, 3);
  }
  for (std::size_t k = 0; j < beams; ++j, ++k) body(j, k);
}

inline double total4(const double (&s)[4]) { return (s[0] + s[1]) + (s[2] + s[3]); }

// Where a particle's beams end, as cells of the grid. The end points of the non-max beams are
// computed once per scan in the base frame (in cells); each particle is placed in the grid's
// frame once, and its end points' cell indices then come out of one loop of single-precision
// multiply-adds and compares that the compiler vectorises (a cell is 1/20 m: a float's 24 bits
// place an end point to 1e-3 of a cell across 8,000 cells). An end point off the grid (or a
// non-finite pose) gets the index `outside`.
class EndPointCells {
 public:
  struct Placed {
    float x, y, c, s;
  };

  /// shift: the cell (cx, cy) is entry (cy << shift) + cx, and (height << shift) is off the grid.
  EndPointCells(const LikelihoodMap& map, const PlanarScan& scan, int shift)
      : w_(map.width()),
        h_(map.height()),
        shift_(shift),
        inv_res_(1.0 / map.resolution()),
        origin_(map.origin()),
        oc_(std::cos(origin_.yaw)),
        os_(std::sin(origin_.yaw)) {
    for (std::size_t j = 0; j < scan.range.size(); ++j) {
      if (scan.range[j] >= scan.range_max) continue;
      ex_.push_back(static_cast<float>((scan.origin_x + scan.range[j] * std::cos(scan.bearing[j])) *
                                       inv_res_));
      ey_.push_back(static_cast<float>((scan.origin_y + scan.range[j] * std::sin(scan.bearing[j])) *
                                       inv_res_));
    }
  }
  std::size_t beams() const { return ex_.size(); }
  /// The same for only the beams `which` (indices of beams(), in that order).
  EndPointCells subset(const std::vector<std::size_t>& which) const {
    EndPointCells s = *this;
    s.ex_.clear();
    s.ey_.clear();
    for (const std::size_t j : which) {
      s.ex_.push_back(ex_[j]);
      s.ey_.push_back(ey_[j]);
    }
    return s;
  }
  std::int32_t outside() const { return static_cast<std::int32_t>(h_) << shift_; }

  Placed place(double x, double y, double yaw) const {
    const double rx = x - origin_.x, ry = y - origin_.y;
    // The rotation is used in single precision: its sine and cosine are taken in it too (half
    // the cost of the double ones, which were a sixth of the model's time).
    const float a = static_cast<float>(yaw - origin_.yaw);
    return {static_cast<float>((oc_ * rx + os_ * ry) * inv_res_),
            static_cast<float>((-os_ * rx + oc_ * ry) * inv_res_), std::cos(a), std::sin(a)};
  }

  /// The cell index of every beam's end point for a placed particle into `cells` (beams()).
  void cells(const Placed& p, std::int32_t* cells) const {
    const float w = static_cast<float>(w_), h = static_cast<float>(h_);
    const std::int32_t off = outside();
    const int shift = shift_;
    const float* ex = ex_.data();
    const float* ey = ey_.data();
    const std::size_t n = ex_.size();
    for (std::size_t j = 0; j < n; ++j) {
      const float gx = p.x + p.c * ex[j] - p.s * ey[j];
      const float gy = p.y + p.s * ex[j] + p.c * ey[j];
      const bool in = (gx >= 0.0f) & (gy >= 0.0f) & (gx < w) & (gy < h);  // false for NaN
      // Only a value on the grid is converted (a float beyond int's range is undefined).
      const std::int32_t ix = static_cast<std::int32_t>(in ? gx : 0.0f);
      const std::int32_t iy = static_cast<std::int32_t>(in ? gy : 0.0f);
      cells[j] = in ? (iy << shift) + ix : off;
    }
  }

 private:
  int w_, h_, shift_;
  double inv_res_;
  geometry::Pose2 origin_;
  double oc_, os_;
  std::vector<float> ex_, ey_;
};

}  // namespace

void SensorModel::evaluateField(const PlanarScan& scan, const ParticleSet& set,
                                std::vector<double>* out, std::vector<double>* mean_pz) const {
  refreshTables(scan.range_max);
  const EndPointCells ends(*map_, scan, term_shift_);
  const std::size_t beams = ends.beams();
  const CellTerms* terms = terms_.data();
  withTermIndex(term_of_cell16_, term_of_cell32_, [&](const auto* term_of) {
    forEachBlock(set.size(), [&](std::size_t begin, std::size_t end) {
      std::vector<std::int32_t> cells(beams);
      for (std::size_t i = begin; i < end; ++i) {
        ends.cells(ends.place(set.x[i], set.y[i], set.yaw[i]), cells.data());
        double p[4] = {}, agree[4] = {};
        forEachBeam4(beams, [&](std::size_t j, std::size_t k) {
          const CellTerms& t = terms[term_of[cells[j]]];
          p[k] += t.cube;
          agree[k] += t.pz;
        });
        (*out)[i] = 1.0 + total4(p);
        (*mean_pz)[i] = beams ? total4(agree) / static_cast<double>(beams) : 0.0;
      }
    });
  });
}

void SensorModel::evaluateFieldProb(const PlanarScan& scan, const ParticleSet& set, bool converged,
                                    std::vector<double>* all_beams, std::vector<double>* out,
                                    std::vector<double>* mean_pz) const {
  refreshTables(scan.range_max);
  const EndPointCells ends(*map_, scan, term_shift_);
  const std::size_t beams = ends.beams(), n = set.size();
  // (No beam, nothing to skip: every particle scores log 1.)
  const bool skipping = params_.do_beamskip && converged && beams > 0;
  const double independent = params_.independent_beams;
  auto scale = [independent](std::size_t used) {
    return independent > 0.0 && used > 0 ? independent / static_cast<double>(used) : 1.0;
  };
  const CellTerms* terms = terms_.data();
  const float skip_d = static_cast<float>(params_.beam_skip_distance);
  // Agreement is weighed by the particles' prior weights, not counted: a beam is kept when
  // enough of the *belief* explains it. Counting would let a crowd of light recovery guesses,
  // which explain nothing in particular, switch skipping off just when an occlusion needs it.
  // Each block sums its own share; the blocks' sums are added in block order (the same bits
  // whatever the thread count).
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<double> block_agree(skipping ? blocks * beams : 0, 0.0);
  std::vector<double> block_weight(blocks, 0.0);
  // While skipping, every particle as placed on the grid, to find again the end points of the
  // beams left out (a few floats a particle, where their log pz on every beam would be a
  // megabyte written and read back through the cache at 5,000 particles).
  std::vector<EndPointCells::Placed> placed(skipping ? n : 0);
  withTermIndex(term_of_cell16_, term_of_cell32_, [&](const auto* term_of) {
    forEachBlock(n, [&](std::size_t begin, std::size_t end) {
      const std::size_t b = begin / kBlock;
      // The block's sums in its own memory, stored once at the end (blocks side by side in one
      // vector would share cache lines between threads).
      std::vector<double> agree(skipping ? beams : 0, 0.0);
      double weight = 0.0;
      std::vector<std::int32_t> cells(beams);
      for (std::size_t i = begin; i < end; ++i) {
        const EndPointCells::Placed at = ends.place(set.x[i], set.y[i], set.yaw[i]);
        ends.cells(at, cells.data());
        const double w = set.weight[i];
        weight += w;
        double log_p[4] = {}, score[4] = {};
        if (skipping) {
          placed[i] = at;
          forEachBeam4(beams, [&](std::size_t j, std::size_t k) {
            const CellTerms& t = terms[term_of[cells[j]]];
            score[k] += t.pz;
            log_p[k] += t.log_pz;
            agree[j] += t.dist < skip_d ? w : 0.0;
          });
        } else {
          forEachBeam4(beams, [&](std::size_t j, std::size_t k) {
            const CellTerms& t = terms[term_of[cells[j]]];
            score[k] += t.pz;
            log_p[k] += t.log_pz;
          });
        }
        // While skipping, the sum over every beam, scaled once the beams kept are known.
        (*out)[i] = skipping ? total4(log_p) : total4(log_p) * scale(beams);
        (*mean_pz)[i] = beams ? total4(score) / static_cast<double>(beams) : 0.0;
      }
      block_weight[b] = weight;
      std::copy(agree.begin(), agree.end(),
                block_agree.begin() + static_cast<std::ptrdiff_t>(b * beams));
    });
  });
  if (!skipping) return;
  std::vector<double> agree(beams, 0.0);
  double total_weight = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) {
    total_weight += block_weight[b];
    for (std::size_t j = 0; j < beams; ++j) agree[j] += block_agree[b * beams + j];
  }
  // Keep the beams that enough of the belief explains; if too few are left, keep them all.
  std::vector<std::size_t> left_out;
  for (std::size_t j = 0; j < beams; ++j) {
    if (!(total_weight > 0.0 && agree[j] / total_weight > params_.beam_skip_threshold)) {
      left_out.push_back(j);
    }
  }
  if (static_cast<double>(left_out.size()) >=
      params_.beam_skip_error_threshold * static_cast<double>(beams)) {
    left_out.clear();
  }
  const std::size_t skipped = left_out.size();
  last_skipped_ = skipped;
  const double k = scale(beams - skipped), k_all = scale(beams);
  if (skipped == 0) {
    for (double& v : *out) v *= k_all;
    return;
  }
  if (all_beams) all_beams->resize(n);
  // Each particle's log likelihood on the beams kept: its sum over all of them less its log pz
  // on the beams left out (usually a few), whose end points are found again as before.
  const EndPointCells left_out_ends = ends.subset(left_out);
  withTermIndex(term_of_cell16_, term_of_cell32_, [&](const auto* term_of) {
    forEachBlock(n, [&](std::size_t begin, std::size_t end) {
      std::vector<std::int32_t> cells(skipped);
      for (std::size_t i = begin; i < end; ++i) {
        left_out_ends.cells(placed[i], cells.data());
        double dropped = 0.0;
        for (std::size_t q = 0; q < skipped; ++q) dropped += terms[term_of[cells[q]]].log_pz;
        const double all = (*out)[i];
        if (all_beams) (*all_beams)[i] = all * k_all;
        (*out)[i] = (all - dropped) * k;
      }
    });
  });
}

void SensorModel::evaluateBeam(const PlanarScan& scan, const ParticleSet& set,
                               std::vector<double>* out, std::vector<double>* mean_pz) const {
  const std::size_t beams = scan.range.size();
  forEachBlock(set.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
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
  });
}

}  // namespace whereami::mcl
