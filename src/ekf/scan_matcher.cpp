// Scan-to-map registration: branch-and-bound correlative search, then Levenberg-Marquardt on
// the signed distance field. The maths and the covariance's construction are described in
// include/whereami/ekf/scan_matcher.hpp.
#include "whereami/ekf/scan_matcher.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "whereami/map/cells.hpp"
#include "whereami/map/distance_transform.hpp"

namespace whereami::ekf {

using geometry::normalizeAngle;
using geometry::Pose2;

namespace {

void requireFinite(double value, const char* name, const char* rule, bool ok) {
  if (!std::isfinite(value) || !ok) {
    throw std::invalid_argument(std::string(name) + " must be a finite number " + rule);
  }
}

template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), fmt, args...);
  return buffer;
}

}  // namespace

void validate(const ScanMatchMapParams& p) {
  requireFinite(p.coarse_score_sigma, "coarse_score_sigma", "> 0", p.coarse_score_sigma > 0.0);
  if (p.pyramid_levels < 1 || p.pyramid_levels > 16) {
    throw std::invalid_argument("pyramid_levels must be in [1, 16]");
  }
}

void validate(const ScanMatchParams& p) {
  if (p.min_points < 3) throw std::invalid_argument("min_points must be >= 3");
  if (p.max_points < p.min_points) {
    throw std::invalid_argument("max_points must be >= min_points");
  }
  if (p.coarse_max_points < 3) throw std::invalid_argument("coarse_max_points must be >= 3");
  requireFinite(p.search_window_xy, "search_window_xy", ">= 0", p.search_window_xy >= 0.0);
  requireFinite(p.search_window_yaw, "search_window_yaw", "in [0, pi]",
                p.search_window_yaw >= 0.0 && p.search_window_yaw <= M_PI);
  requireFinite(p.coarse_angular_step, "coarse_angular_step", ">= 0 (0: automatic)",
                p.coarse_angular_step >= 0.0);
  requireFinite(p.coarse_min_score, "coarse_min_score", "in [0, 1]",
                p.coarse_min_score >= 0.0 && p.coarse_min_score <= 1.0);
  requireFinite(p.huber_delta, "huber_delta", "> 0", p.huber_delta > 0.0);
  requireFinite(p.outlier_distance, "outlier_distance", ">= huber_delta",
                p.outlier_distance >= p.huber_delta);
  requireFinite(p.inlier_distance, "inlier_distance", "> 0", p.inlier_distance > 0.0);
  requireFinite(p.min_inlier_fraction, "min_inlier_fraction", "in [0, 1]",
                p.min_inlier_fraction >= 0.0 && p.min_inlier_fraction <= 1.0);
  if (p.max_iterations < 1) throw std::invalid_argument("max_iterations must be >= 1");
  requireFinite(p.convergence_xy, "convergence_xy", "> 0", p.convergence_xy > 0.0);
  requireFinite(p.convergence_yaw, "convergence_yaw", "> 0", p.convergence_yaw > 0.0);
  requireFinite(p.max_offset_xy, "max_offset_xy", "> 0", p.max_offset_xy > 0.0);
  requireFinite(p.max_offset_yaw, "max_offset_yaw", "> 0", p.max_offset_yaw > 0.0);
  requireFinite(p.covariance_scale, "covariance_scale", ">= 1", p.covariance_scale >= 1.0);
  requireFinite(p.min_residual_stddev, "min_residual_stddev", "> 0", p.min_residual_stddev > 0.0);
  requireFinite(p.min_stddev_xy, "min_stddev_xy", "> 0", p.min_stddev_xy > 0.0);
  requireFinite(p.min_stddev_yaw, "min_stddev_yaw", "> 0", p.min_stddev_yaw > 0.0);
  requireFinite(p.max_constrained_stddev, "max_constrained_stddev", "> 0",
                p.max_constrained_stddev > 0.0);
  requireFinite(p.unconstrained_stddev, "unconstrained_stddev", ">= max_constrained_stddev",
                p.unconstrained_stddev >= p.max_constrained_stddev);
  if (p.max_unconstrained_directions < 0 || p.max_unconstrained_directions > 2) {
    throw std::invalid_argument("max_unconstrained_directions must be in [0, 2]");
  }
}

const char* toString(ScanMatchStatus status) {
  switch (status) {
    case ScanMatchStatus::kConverged:
      return "converged";
    case ScanMatchStatus::kTooFewPoints:
      return "too few points";
    case ScanMatchStatus::kNoCoarseFit:
      return "no coarse fit";
    case ScanMatchStatus::kIterationLimit:
      return "iteration limit";
    case ScanMatchStatus::kDegenerate:
      return "degenerate";
    case ScanMatchStatus::kFarFromGuess:
      return "far from guess";
    case ScanMatchStatus::kTooFewInliers:
      return "too few inliers";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// The map
// ---------------------------------------------------------------------------------------------

ScanMatchMap::ScanMatchMap(const map::OccupancyGrid& grid, const ScanMatchMapParams& params)
    : params_(params) {
  validate(params_);
  if (grid.empty() || grid.width() <= 0 || grid.height() <= 0) {
    throw std::invalid_argument("the map is empty");
  }
  if (!(grid.resolution() > 0.0) || !std::isfinite(grid.resolution())) {
    throw std::invalid_argument("the map's resolution is not a positive number");
  }
  width_ = grid.width();
  height_ = grid.height();
  resolution_ = grid.resolution();
  inv_resolution_ = 1.0 / resolution_;
  origin_ = grid.origin();
  origin_inverse_ = origin_.inverse();

  // The signed field crosses zero only where a laser in free space can see a surface: on the
  // boundary of the free cells. In a free cell it is the distance to the occupied cells'
  // surface; in any other cell (occupied or unknown) minus the depth below the free cells'
  // boundary. Signing makes the interpolation between the two cell centres that straddle a
  // wall cross zero on its face (an unsigned field is flat there, half a cell either side);
  // counting unknown cells as inside keeps a wall's outer face, where the grid turns from
  // occupied to unknown, from being a second surface the scan could fit one wall's thickness
  // away.
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  const std::vector<std::uint8_t> is_free = map::cellMask(grid, map::CellClass::kFree);
  occupied_ = map::cellMask(grid, map::CellClass::kOccupied);
  const std::vector<float> to_occupied =
      map::distanceToSurface(width_, height_, occupied_, resolution_);
  const std::vector<float> to_free = map::distanceToSurface(width_, height_, is_free, resolution_);
  field_.resize(n);
  for (std::size_t i = 0; i < n; ++i) field_[i] = is_free[i] ? to_occupied[i] : -to_free[i];

  // Level 0: the score of each cell. Cells touching the surface (|s| = half a cell on either
  // side of it) score the full 255, since a beam's end point on the face lands in one or the
  // other depending on noise.
  PooledScores base;
  base.side = 1;
  base.width = width_;
  base.height = height_;
  base.score.resize(n);
  const double two_sigma2 = 2.0 * params_.coarse_score_sigma * params_.coarse_score_sigma;
  for (std::size_t i = 0; i < n; ++i) {
    const double excess = std::max(0.0, std::abs(field_[i]) - 0.5 * resolution_);
    base.score[i] =
        static_cast<std::uint8_t>(std::lround(255.0 * std::exp(-excess * excess / two_sigma2)));
  }
  pyramid_.push_back(std::move(base));

  // Level k from level k-1: the maximum over [c, c + 2^k) is that of the two halves
  // [c, c + 2^(k-1)) and [c + 2^(k-1), c + 2^k), first along x, then along y.
  for (int level = 1; level < params_.pyramid_levels; ++level) {
    const PooledScores& prev = pyramid_.back();
    const int half = prev.side;
    PooledScores next;
    next.side = 2 * half;
    next.width = width_ + next.side - 1;
    next.height = height_ + next.side - 1;
    // Along x: columns of the new level, rows of the previous one.
    std::vector<std::uint8_t> along_x(static_cast<std::size_t>(next.width) * prev.height);
    for (int iy = 0; iy < prev.height; ++iy) {
      const int cy = iy - (half - 1);
      for (int ix = 0; ix < next.width; ++ix) {
        const int cx = ix - (next.side - 1);
        along_x[static_cast<std::size_t>(iy) * next.width + ix] =
            std::max(prev.at(cx, cy), prev.at(cx + half, cy));
      }
    }
    auto along_x_at = [&](int cx, int cy) -> std::uint8_t {
      const int ix = cx + next.side - 1, iy = cy + half - 1;
      if (iy < 0 || iy >= prev.height || ix < 0 || ix >= next.width) return 0;
      return along_x[static_cast<std::size_t>(iy) * next.width + ix];
    };
    next.score.resize(static_cast<std::size_t>(next.width) * next.height);
    for (int iy = 0; iy < next.height; ++iy) {
      const int cy = iy - (next.side - 1);
      for (int ix = 0; ix < next.width; ++ix) {
        const int cx = ix - (next.side - 1);
        next.score[static_cast<std::size_t>(iy) * next.width + ix] =
            std::max(along_x_at(cx, cy), along_x_at(cx, cy + half));
      }
    }
    pyramid_.push_back(std::move(next));
  }
}

bool ScanMatchMap::signedDistance(double x, double y, double* value,
                                  Eigen::Vector2d* gradient) const {
  if (empty()) return false;
  double px, py;
  origin_inverse_.transformPoint(x, y, &px, &py);
  double v, dgx, dgy;
  if (!signedDistanceInGrid(px * inv_resolution_, py * inv_resolution_, &v, &dgx, &dgy)) {
    return false;
  }
  *value = v;
  if (gradient) {
    const double c = std::cos(origin_.yaw), s = std::sin(origin_.yaw);
    *gradient = Eigen::Vector2d(c * dgx - s * dgy, s * dgx + c * dgy);
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Scans
// ---------------------------------------------------------------------------------------------

std::vector<Eigen::Vector2d> scanToPoints(const std::vector<float>& ranges, double angle_min,
                                          double angle_increment, double range_min,
                                          double range_max, const Pose2& laser_in_base,
                                          std::size_t* skipped) {
  std::vector<Eigen::Vector2d> points;
  points.reserve(ranges.size());
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const double r = ranges[i];
    if (!std::isfinite(r) || r < range_min || r >= range_max) {
      ++dropped;
      continue;
    }
    const double a = angle_min + static_cast<double>(i) * angle_increment;
    Eigen::Vector2d p;
    laser_in_base.transformPoint(r * std::cos(a), r * std::sin(a), &p.x(), &p.y());
    points.push_back(p);
  }
  if (skipped) *skipped = dropped;
  return points;
}

// ---------------------------------------------------------------------------------------------
// Matching
// ---------------------------------------------------------------------------------------------

namespace {

/// floor(v) as a cell index. A value beyond int's range (a point or a guess far off the map:
/// a wild mount transform or odometry) becomes an index far off any grid, which every lookup
/// treats as outside, instead of an undefined conversion.
int cellIndex(double v) {
  constexpr double kFar = 1 << 30;
  if (!(v > -kFar)) return -(1 << 30);  // NaN too
  if (!(v < kFar)) return 1 << 30;
  return static_cast<int>(std::floor(v));
}

struct Candidate {
  int angle = 0;       ///< index into the angle table
  int dx = 0, dy = 0;  ///< cells from the guess
  std::uint32_t score = 0;
  int closeness = 0;  ///< |angle offset| + |dx| + |dy|: breaks ties towards the guess
};

bool better(const Candidate& a, const Candidate& b) {
  return a.score != b.score ? a.score > b.score : a.closeness < b.closeness;
}

// The branch-and-bound search of the coarse stage, in the grid frame.
class CoarseSearch {
 public:
  CoarseSearch(const ScanMatchMap& map, const std::vector<Eigen::Vector2d>& points,
               const Eigen::Vector2d& laser_origin, const Pose2& guess_in_grid,
               const ScanMatchParams& params)
      : map_(map), n_(points.size()) {
    const double res = map.resolution();
    // Angular step: one cell of arc at a typical range, so rotating by half a step moves most
    // points by at most half a cell (the far few are within the fine stage's reach anyway).
    double step = params.coarse_angular_step;
    if (step <= 0.0) {
      std::vector<double> ranges(n_);
      for (std::size_t i = 0; i < n_; ++i) ranges[i] = points[i].norm();
      const std::size_t k = (3 * n_) / 4;
      std::nth_element(ranges.begin(), ranges.begin() + static_cast<std::ptrdiff_t>(k),
                       ranges.end());
      const double r = std::max(ranges[k], res);
      step = std::clamp(res / r, 0.002, 0.02);
    }
    const int half_angles = static_cast<int>(std::ceil(params.search_window_yaw / step - 1e-9));
    step = half_angles > 0 ? params.search_window_yaw / half_angles : 0.0;
    window_ = static_cast<int>(std::ceil(params.search_window_xy / res - 1e-9));
    depth_ = 0;
    while ((1 << depth_) < 2 * window_ + 1 && depth_ + 1 < map.pyramidLevels()) ++depth_;

    // One cell back along each beam: where a point seen from behind a wall lies in the wall.
    std::vector<Eigen::Vector2d> behind(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      const Eigen::Vector2d beam = points[i] - laser_origin;
      const double length = beam.norm();
      behind[i] = length > res ? Eigen::Vector2d(points[i] - beam * (res / length)) : laser_origin;
    }
    angles_ = 2 * half_angles + 1;
    cx_.resize(static_cast<std::size_t>(angles_) * n_);
    cy_.resize(cx_.size());
    bx_.resize(cx_.size());
    by_.resize(cx_.size());
    yaw_.resize(static_cast<std::size_t>(angles_));
    angle_offset_.resize(yaw_.size());
    const double inv_res = 1.0 / res;
    for (int a = 0; a < angles_; ++a) {
      angle_offset_[a] = a - half_angles;
      yaw_[a] = guess_in_grid.yaw + angle_offset_[a] * step;
      const double c = std::cos(yaw_[a]), s = std::sin(yaw_[a]);
      for (std::size_t i = 0; i < n_; ++i) {
        const double x = guess_in_grid.x + c * points[i].x() - s * points[i].y();
        const double y = guess_in_grid.y + s * points[i].x() + c * points[i].y();
        cx_[a * n_ + i] = cellIndex(x * inv_res);
        cy_[a * n_ + i] = cellIndex(y * inv_res);
        const double bx = guess_in_grid.x + c * behind[i].x() - s * behind[i].y();
        const double by = guess_in_grid.y + s * behind[i].x() + c * behind[i].y();
        bx_[a * n_ + i] = cellIndex(bx * inv_res);
        by_[a * n_ + i] = cellIndex(by * inv_res);
      }
    }
  }

  /// The best candidate scoring at least `min_score` (a sum of per-point scores); false if none.
  bool run(std::uint32_t min_score, Candidate* best) {
    best_ = Candidate{};
    best_.score = min_score > 0 ? min_score - 1 : 0;
    found_ = false;
    // The guess itself is a candidate: its exact score, when good enough, prunes from the start.
    const Candidate at_guess = make(angles_ / 2, 0, 0, 0);
    if (at_guess.score > best_.score) {
      best_ = at_guess;
      found_ = true;
    }
    const int side = 1 << depth_;
    std::vector<Candidate> top;
    for (int a = 0; a < angles_; ++a) {
      for (int dx = -window_; dx <= window_; dx += side) {
        for (int dy = -window_; dy <= window_; dy += side) {
          top.push_back(make(a, dx, dy, depth_));
        }
      }
    }
    branch(&top, depth_);
    if (found_) *best = best_;
    return found_;
  }

  double yaw(int a) const { return yaw_[a]; }

 private:
  // Above level 0 the pooled sum bounds the block; at level 0 the exact score, in which a point
  // seen from behind a wall scores nothing (still below the bound, so the search stays exact).
  Candidate make(int a, int dx, int dy, int level) const {
    const ScanMatchMap::PooledScores& grid = map_.pooled(level);
    const std::size_t first = static_cast<std::size_t>(a) * n_;
    const int* xs = cx_.data() + first;
    const int* ys = cy_.data() + first;
    std::uint32_t sum = 0;
    if (level > 0) {
      for (std::size_t i = 0; i < n_; ++i) sum += grid.at(xs[i] + dx, ys[i] + dy);
    } else {
      const int* bxs = bx_.data() + first;
      const int* bys = by_.data() + first;
      for (std::size_t i = 0; i < n_; ++i) {
        if (!map_.occupied(bxs[i] + dx, bys[i] + dy)) sum += grid.at(xs[i] + dx, ys[i] + dy);
      }
    }
    Candidate c;
    c.angle = a;
    c.dx = dx;
    c.dy = dy;
    c.score = sum;
    c.closeness = std::abs(angle_offset_[a]) + std::abs(dx) + std::abs(dy);
    return c;
  }

  void branch(std::vector<Candidate>* candidates, int level) {
    std::sort(candidates->begin(), candidates->end(), better);
    for (const Candidate& c : *candidates) {
      if (c.score <= best_.score) break;  // sorted: no later candidate can do better
      if (level == 0) {
        best_ = c;
        found_ = true;
        break;
      }
      const int half = 1 << (level - 1);
      std::vector<Candidate> children;
      children.reserve(4);
      for (int ox : {0, half}) {
        for (int oy : {0, half}) {
          const int dx = c.dx + ox, dy = c.dy + oy;
          if (dx > window_ || dy > window_) continue;
          Candidate child = make(c.angle, dx, dy, level - 1);
          if (child.score > best_.score) children.push_back(child);
        }
      }
      branch(&children, level - 1);
    }
  }

  const ScanMatchMap& map_;
  std::size_t n_;
  int window_ = 0, depth_ = 0, angles_ = 0;
  std::vector<int> cx_, cy_;  ///< per angle, per point: the point's cell at the guess
  std::vector<int> bx_, by_;  ///< ... and the cell one cell back along its beam
  std::vector<double> yaw_;
  std::vector<int> angle_offset_;
  Candidate best_;
  bool found_ = false;
};

// The robust loss of the fine stage: Huber up to delta, constant beyond tau (continuous).
struct RobustLoss {
  double delta, tau;
  double cost(double r) const {
    const double a = std::abs(r);
    if (a <= delta) return 0.5 * r * r;
    return delta * (std::min(a, tau) - 0.5 * delta);
  }
  double weight(double r) const {
    const double a = std::abs(r);
    if (a <= delta) return 1.0;
    return a <= tau ? delta / a : 0.0;
  }
};

struct Normal {
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();   ///< sum w J^T J
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();  ///< sum w J^T r
  double cost = 0.0;
  std::size_t used = 0;      ///< points within tau
  double weighted_sq = 0.0;  ///< sum w r^2 over the used points
  double sq = 0.0;           ///< sum r^2 over the used points
};

// The robust cost and the normal equations of the points at grid-frame pose (x, y, yaw), in
// metres. Points off the field, or seen from behind a surface, cost as much as an outlier.
Normal evaluate(const ScanMatchMap& map, const std::vector<Eigen::Vector2d>& points,
                const std::vector<Eigen::Vector2d>& beams, const Eigen::Vector3d& pose,
                const RobustLoss& loss) {
  Normal out;
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const double inv_res = 1.0 / map.resolution();
  const double outlier_cost = loss.cost(std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector2d& p = points[k];
    const double rx = c * p.x() - s * p.y(), ry = s * p.x() + c * p.y();
    double r, gx, gy;
    if (!map.signedDistanceInGrid((pose.x() + rx) * inv_res, (pose.y() + ry) * inv_res, &r, &gx,
                                  &gy)) {
      out.cost += outlier_cost;
      continue;
    }
    // Seen from behind: the gradient (towards free space) along the beam, not against it.
    const Eigen::Vector2d& u = beams[k];  // unit, base frame
    const double along = gx * (c * u.x() - s * u.y()) + gy * (s * u.x() + c * u.y());
    if (along > 0.5 * std::hypot(gx, gy)) {
      out.cost += outlier_cost;
      continue;
    }
    out.cost += loss.cost(r);
    const double w = loss.weight(r);
    if (w <= 0.0) continue;
    ++out.used;
    out.weighted_sq += w * r * r;
    out.sq += r * r;
    const Eigen::Vector3d j(gx, gy, -gx * ry + gy * rx);
    out.hessian.noalias() += w * j * j.transpose();
    out.gradient.noalias() += (w * r) * j;
  }
  return out;
}

// Whether the beam from grid-frame `from` to `to` (metres) crosses an occupied cell before it
// comes within `margin` of its end: a reading no pose of the robot there could give, since
// the laser would have stopped at that cell. Sphere tracing: in a free cell the field is the
// distance from its centre to the nearest occupied surface, so a leap of that less the
// farthest a point of the cell can be from its centre (sqrt(2)/2 cell) enters no occupied
// cell; near surfaces the march steps half a cell.
bool crossesOccupied(const ScanMatchMap& map, const Eigen::Vector2d& from,
                     const Eigen::Vector2d& to, double margin) {
  const double res = map.resolution();
  const Eigen::Vector2d d = to - from;
  const double length = d.norm();
  if (!(length > margin)) return false;
  const Eigen::Vector2d u = d / length;
  for (double t = 0.0; t < length - margin;) {
    const Eigen::Vector2d q = (from + t * u) / res;
    const int cx = cellIndex(q.x()), cy = cellIndex(q.y());
    if (cx < 0 || cy < 0 || cx >= map.width() || cy >= map.height()) return false;
    if (map.occupied(cx, cy)) return true;
    t += std::max(map.cellSignedDistance(cx, cy) - 0.75 * res, 0.5 * res);
  }
  return false;
}

// Inliers at grid-frame pose (x, y, yaw): points within `inlier_distance` of a surface, seen
// from its free side, along beams that cross no occupied cell on their way.
std::size_t countInliers(const ScanMatchMap& map, const std::vector<Eigen::Vector2d>& points,
                         const std::vector<Eigen::Vector2d>& beams,
                         const Eigen::Vector2d& laser_origin, const Eigen::Vector3d& pose,
                         double inlier_distance) {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const double inv_res = 1.0 / map.resolution();
  const Eigen::Vector2d origin(pose.x() + c * laser_origin.x() - s * laser_origin.y(),
                               pose.y() + s * laser_origin.x() + c * laser_origin.y());
  std::size_t inliers = 0;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector2d& p = points[k];
    const Eigen::Vector2d q(pose.x() + c * p.x() - s * p.y(), pose.y() + s * p.x() + c * p.y());
    double r, gx, gy;
    if (!map.signedDistanceInGrid(q.x() * inv_res, q.y() * inv_res, &r, &gx, &gy)) continue;
    if (std::abs(r) > inlier_distance) continue;
    const Eigen::Vector2d& u = beams[k];
    if (gx * (c * u.x() - s * u.y()) + gy * (s * u.x() + c * u.y()) > 0.5 * std::hypot(gx, gy)) {
      continue;
    }
    if (crossesOccupied(map, origin, q, 2.0 * inlier_distance + map.resolution())) continue;
    ++inliers;
  }
  return inliers;
}

Eigen::Vector3d toVector(const Pose2& p) { return {p.x, p.y, p.yaw}; }
Pose2 toPose(const Eigen::Vector3d& v) { return {v.x(), v.y(), normalizeAngle(v.z())}; }

}  // namespace

ScanMatchResult matchScan(const ScanMatchMap& map,
                          const std::vector<Eigen::Vector2d>& points_in_base,
                          const Pose2& base_in_map_guess, const ScanMatchParams& params,
                          const Eigen::Vector2d& laser_origin_in_base) {
  validate(params);
  if (map.empty()) throw std::invalid_argument("matchScan: the scan-match map is empty");

  ScanMatchResult result;
  result.base_in_map = base_in_map_guess;
  const double wide = params.unconstrained_stddev * params.unconstrained_stddev;
  result.covariance = Eigen::Vector3d(wide, wide, wide).asDiagonal();
  auto fail = [&](ScanMatchStatus status, std::string reason) {
    result.converged = false;
    result.status = status;
    result.reason = std::move(reason);
    return result;
  };

  // Valid points, evenly subsampled.
  std::vector<Eigen::Vector2d> valid;
  valid.reserve(points_in_base.size());
  for (const Eigen::Vector2d& p : points_in_base) {
    if (p.allFinite()) valid.push_back(p);
  }
  std::vector<Eigen::Vector2d> points;
  if (valid.size() > params.max_points) {
    points.reserve(params.max_points);
    for (std::size_t k = 0; k < params.max_points; ++k) {
      points.push_back(valid[k * valid.size() / params.max_points]);
    }
  } else {
    points = std::move(valid);
  }
  result.points_used = points.size();
  if (points.size() < params.min_points) {
    return fail(ScanMatchStatus::kTooFewPoints,
                format("%zu valid points, min_points is %zu", points.size(), params.min_points));
  }
  std::vector<Eigen::Vector2d> beams(points.size());  // unit directions, laser to point
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector2d d = points[k] - laser_origin_in_base;
    const double length = d.norm();
    beams[k] = length > 0.0 ? Eigen::Vector2d(d / length) : Eigen::Vector2d::Zero();
  }

  // Everything below runs in the grid frame (axes along the grid's, metres from its corner).
  const Pose2& origin = map.origin();
  const Pose2 guess = origin.inverse().compose(base_in_map_guess);
  Eigen::Vector3d pose = toVector(guess);

  if (params.coarse_search) {
    // The coarse search only has to land within the fine stage's reach, and its cost is linear
    // in the points: it scores an even subset.
    std::vector<Eigen::Vector2d> coarse_points;
    const std::size_t m = std::min(params.coarse_max_points, points.size());
    coarse_points.reserve(m);
    for (std::size_t k = 0; k < m; ++k) coarse_points.push_back(points[k * points.size() / m]);
    CoarseSearch search(map, coarse_points, laser_origin_in_base, guess, params);
    const auto min_score = static_cast<std::uint32_t>(
        std::ceil(params.coarse_min_score * 255.0 * static_cast<double>(m)));
    Candidate best;
    if (!search.run(std::max<std::uint32_t>(min_score, 1), &best)) {
      return fail(
          ScanMatchStatus::kNoCoarseFit,
          format("no pose in the window scores coarse_min_score %.2f", params.coarse_min_score));
    }
    result.coarse_score = best.score / (255.0 * static_cast<double>(m));
    pose = Eigen::Vector3d(guess.x + best.dx * map.resolution(),
                           guess.y + best.dy * map.resolution(), search.yaw(best.angle));
  }

  // Levenberg-Marquardt (Marquardt's scaling by the Hessian's diagonal) with the robust loss
  // re-weighted at every linearisation.
  const RobustLoss loss{params.huber_delta, params.outlier_distance};
  Normal current = evaluate(map, points, beams, pose, loss);
  double lambda = 1e-4;
  bool converged = false;
  int iterations = 0;
  while (iterations < params.max_iterations && !converged) {
    ++iterations;
    Eigen::Matrix3d a = current.hessian;
    const double tiny = 1e-12 * (a.trace() + 1.0);
    for (int i = 0; i < 3; ++i) a(i, i) += lambda * (a(i, i) + tiny) + tiny;
    const Eigen::Vector3d step = a.ldlt().solve(-current.gradient);
    if (!step.allFinite()) break;
    const Eigen::Vector3d candidate = pose + step;
    const Normal next = evaluate(map, points, beams, candidate, loss);
    if (next.cost <= current.cost) {
      pose = candidate;
      current = next;
      lambda = std::max(lambda * 0.1, 1e-9);
      converged = step.head<2>().norm() < params.convergence_xy &&
                  std::abs(step.z()) < params.convergence_yaw;
    } else {
      lambda *= 10.0;
      // No step however short lowers the cost: a minimum to the field's precision.
      if (lambda > 1e8) converged = true;
    }
  }
  result.iterations = iterations;

  // Statistics and covariance at the final pose, in the scaled frame z = (x, y, L yaw).
  const Normal final_eval = evaluate(map, points, beams, pose, loss);
  const double n = static_cast<double>(points.size());
  result.residual_rms =
      final_eval.used > 0 ? std::sqrt(final_eval.sq / static_cast<double>(final_eval.used)) : 0.0;
  double sum_sq_range = 0.0;
  for (const Eigen::Vector2d& p : points) sum_sq_range += p.squaredNorm();
  const double lever = std::max(std::sqrt(sum_sq_range / n), map.resolution());
  const Eigen::Vector3d scale(1.0, 1.0, lever);  // z = scale .* x
  const Eigen::Matrix3d hessian_z =
      scale.cwiseInverse().asDiagonal() * final_eval.hessian * scale.cwiseInverse().asDiagonal();
  const double dof = std::max(static_cast<double>(final_eval.used) - 3.0, 1.0);
  const double sigma2 = std::max(final_eval.weighted_sq / dof,
                                 params.min_residual_stddev * params.min_residual_stddev);
  const double numerator = params.covariance_scale * sigma2;
  const double max_var = params.max_constrained_stddev * params.max_constrained_stddev;

  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(hessian_z);
  Eigen::Matrix3d cov_z = Eigen::Matrix3d::Zero();
  Eigen::Vector3d z = scale.cwiseProduct(pose);
  Eigen::Vector3d to_guess = toVector(guess) - pose;
  to_guess.z() = normalizeAngle(to_guess.z());
  to_guess = scale.cwiseProduct(to_guess);
  int unconstrained = 0;
  for (int i = 0; i < 3; ++i) {
    const double lambda_i = eig.eigenvalues()(i);
    const Eigen::Vector3d v = eig.eigenvectors().col(i);
    double var = lambda_i > 0.0 ? numerator / lambda_i : std::numeric_limits<double>::infinity();
    if (!(var <= max_var)) {
      // No information along v: keep the guess's value there and say so.
      ++unconstrained;
      z += v * v.dot(to_guess);
      var = wide;
    }
    cov_z.noalias() += var * v * v.transpose();
  }
  result.unconstrained_directions = unconstrained;
  pose = scale.cwiseInverse().cwiseProduct(z);
  result.inlier_fraction =
      static_cast<double>(
          countInliers(map, points, beams, laser_origin_in_base, pose, params.inlier_distance)) /
      n;
  Eigen::Matrix3d cov =
      scale.cwiseInverse().asDiagonal() * cov_z * scale.cwiseInverse().asDiagonal();
  cov(0, 0) += params.min_stddev_xy * params.min_stddev_xy;
  cov(1, 1) += params.min_stddev_xy * params.min_stddev_xy;
  cov(2, 2) += params.min_stddev_yaw * params.min_stddev_yaw;

  // Back to the map frame: the grid's rotation turns the x-y block.
  const Pose2 in_grid = toPose(pose);
  const Pose2 in_map = origin.compose(in_grid);
  Eigen::Matrix3d rotate = Eigen::Matrix3d::Identity();
  const double c = std::cos(origin.yaw), s = std::sin(origin.yaw);
  rotate.topLeftCorner<2, 2>() << c, -s, s, c;
  cov = rotate * cov * rotate.transpose();
  cov = (0.5 * (cov + cov.transpose())).eval();  // eval: cov appears on both sides

  const bool finite = std::isfinite(in_map.x) && std::isfinite(in_map.y) &&
                      std::isfinite(in_map.yaw) && cov.allFinite();
  if (finite) {
    result.base_in_map = in_map;
    result.covariance = cov;
  }

  if (!converged) {
    return fail(ScanMatchStatus::kIterationLimit,
                format("not converged after max_iterations %d", params.max_iterations));
  }
  if (!finite) return fail(ScanMatchStatus::kDegenerate, "non-finite pose or covariance");
  if (unconstrained > params.max_unconstrained_directions) {
    return fail(ScanMatchStatus::kDegenerate,
                format("%d unconstrained directions, max_unconstrained_directions is %d",
                       unconstrained, params.max_unconstrained_directions));
  }
  const double offset_xy = std::hypot(in_grid.x - guess.x, in_grid.y - guess.y);
  const double offset_yaw = std::abs(normalizeAngle(in_grid.yaw - guess.yaw));
  if (offset_xy > params.max_offset_xy || offset_yaw > params.max_offset_yaw) {
    return fail(ScanMatchStatus::kFarFromGuess,
                format("%.3f m and %.3f rad from the guess (max_offset_xy %.3f, max_offset_yaw "
                       "%.3f)",
                       offset_xy, offset_yaw, params.max_offset_xy, params.max_offset_yaw));
  }
  if (result.inlier_fraction < params.min_inlier_fraction) {
    return fail(ScanMatchStatus::kTooFewInliers,
                format("inlier fraction %.2f, min_inlier_fraction is %.2f", result.inlier_fraction,
                       params.min_inlier_fraction));
  }
  result.converged = true;
  result.status = ScanMatchStatus::kConverged;
  result.reason.clear();
  return result;
}

}  // namespace whereami::ekf
