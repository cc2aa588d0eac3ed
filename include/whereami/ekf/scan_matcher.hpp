// Laser scan-to-map registration for the EKF: one scan and a pose guess in, one pose
// measurement with its covariance out (or a reason why there is none).
//
// Two stages, both on fields precomputed once per map (ScanMatchMap):
//  1. Coarse: correlative matching by branch and bound over a window around the guess
//     (Olson, "Real-time correlative scan matching", ICRA 2009, for the exhaustive form;
//     Hess et al., "Real-time loop closure in 2D LIDAR SLAM", ICRA 2016, section V, for the
//     bound). Each point scores a kernel of its end cell's distance to the nearest obstacle
//     surface; level k of a pyramid holds the maximum of that score over 2^k x 2^k cells, so
//     the sum over the points at level k bounds every candidate in a 2^k x 2^k block of
//     translations. The search returns the exact best candidate of the discretised window.
//  2. Fine: Levenberg-Marquardt on sum rho(s(T p_i)), s the signed distance to the obstacle
//     surface (bilinear between cell centres, analytic gradient), rho Huber up to
//     `huber_delta` and constant beyond `outlier_distance` (a truncated Huber: points on
//     unmapped obstacles exert no pull at all once they are that far from every wall).
//
// A wall between two free spaces has two faces, one wall-thickness apart, and a scan of one
// fits the other as well by distance alone. A laser sees a face only from the free side, so
// both stages reject a point seen from behind: in the coarse search a point scores nothing
// when the cell one cell back along its beam (towards the laser) is occupied; in the fine
// stage a point whose field gradient points along its beam (cosine above 0.5: the free side
// lies beyond the surface, away from the laser) is left out like an outlier.
//
// Covariance (x, y, yaw in the map frame). The Gauss-Newton estimate for independent
// residuals of variance sigma^2 is sigma^2 H^-1, H = sum w J^T J over the points used. Here
//     C = covariance_scale * max(sigma_hat^2, min_residual_stddev^2) * H^-1 + floor,
//     sigma_hat^2 = sum w r^2 / (n - 3) over the points used (|r| <= outlier_distance),
// where covariance_scale > 1 covers what sigma_hat cannot see: neighbouring beams share the
// map's rasterisation and the surface's real shape, so they are not independent;
// min_residual_stddev keeps a near-perfect fit (a simulated scan) from claiming millimetres;
// floor = diag(min_stddev_xy^2, min_stddev_xy^2, min_stddev_yaw^2) keeps C positive definite.
//
// Unconstrained directions (a featureless corridor, a round room). H is eigen-decomposed with
// yaw scaled by the points' RMS range (so all three axes are in metres at the scan). A
// direction whose standard deviation would exceed `max_constrained_stddev` carries no usable
// information: the result keeps the guess's value along it and reports `unconstrained_stddev`
// there, so an EKF update neither moves along it nor gains confidence in it. This is a
// success (the across-corridor position and the heading are still good measurements) up to
// `max_unconstrained_directions` such directions, beyond which the match fails as degenerate.
//
// Failures: `converged` is false and `status` says why (too few points, no coarse fit,
// iteration limit, degenerate, too far from the guess, too few inliers); the pose and
// covariance are then the best reached, for logging only. A guess in the wrong place (the
// robot kidnapped, or a filter gone astray) is caught by the inlier check: no pose in the
// window explains min_inlier_fraction of the points, an inlier being a point on a surface,
// seen from its free side, along a beam that crosses no occupied cell. The EKF's Mahalanobis
// gate cannot catch that case (the result lies near the prediction, the innovation is small),
// so a run of failed matches is the node's sign that it is lost. What no single scan tells
// apart is a place that looks the same (the office's lecture-room rows, 1.7 m apart): there
// the match is accepted as the scan allows.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"

namespace whereami::ekf {

struct ScanMatchMapParams {
  /// m, width of the coarse score kernel exp(-d^2 / 2 sigma^2), d the distance from a point's
  /// cell to the obstacle surface (cells touching the surface on either side score the most).
  double coarse_score_sigma = 0.05;
  /// Levels of the coarse pyramid (level k pools 2^k x 2^k cells); the window's translation
  /// search uses as many as it needs, up to this; 1..16.
  int pyramid_levels = 6;
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const ScanMatchMapParams& params);

/// What the matcher needs of one map, precomputed: the signed distance field and the coarse
/// score pyramid. Cells are classed by map::classify (map/cells.hpp: free below 20, occupied
/// from 65), as the MCL classes them. The field is positive in free cells (the distance to the
/// occupied cells' surface) and negative in all others (the depth below the free cells'
/// boundary), so it crosses zero only on surfaces a laser in free space can see, never on a
/// wall's outer face.
class ScanMatchMap {
 public:
  /// The maximum of the coarse score over the 2^level x 2^level cells whose lowest corner is a
  /// cell; defined for cells from -(2^level - 1) to the grid's far edge, 0 beyond.
  struct PooledScores {
    int side = 1;    ///< cells pooled along each axis, 2^level
    int width = 0;   ///< stored columns, grid width + side - 1
    int height = 0;  ///< stored rows, grid height + side - 1
    std::vector<std::uint8_t> score;
    std::uint8_t at(int cx, int cy) const {
      const int ix = cx + side - 1, iy = cy + side - 1;
      if (ix < 0 || iy < 0 || ix >= width || iy >= height) return 0;
      return score[static_cast<std::size_t>(iy) * static_cast<std::size_t>(width) +
                   static_cast<std::size_t>(ix)];
    }
  };

  ScanMatchMap() = default;
  /// Precompute from `grid`. Throws std::invalid_argument for an empty grid, a resolution that
  /// is not positive or invalid params.
  explicit ScanMatchMap(const map::OccupancyGrid& grid, const ScanMatchMapParams& params = {});

  bool empty() const { return width_ == 0; }
  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }  ///< m / cell
  const geometry::Pose2& origin() const { return origin_; }
  const ScanMatchMapParams& params() const { return params_; }

  /// Signed distance (m) from map-frame point (x, y) to the nearest obstacle surface, negative
  /// inside obstacles, bilinear between cell centres; `gradient` (optional) its map-frame
  /// gradient (dimensionless). False (outputs untouched) outside the cell centres' hull.
  bool signedDistance(double x, double y, double* value, Eigen::Vector2d* gradient = nullptr) const;

  /// The same in the grid frame: (gx, gy) in cells from the origin corner, axes along the
  /// grid's; the gradient is per metre along those axes.
  bool signedDistanceInGrid(double gx, double gy, double* value, double* dgx, double* dgy) const {
    const double u = gx - 0.5, v = gy - 0.5;  // cell centres at integer (u, v)
    if (!(u >= 0.0 && v >= 0.0 && u < width_ - 1 && v < height_ - 1)) return false;
    const int i = static_cast<int>(u), j = static_cast<int>(v);
    const double fx = u - i, fy = v - j;
    const float* p = field_.data() + static_cast<std::size_t>(j) * width_ + i;
    const double f00 = p[0], f10 = p[1], f01 = p[width_], f11 = p[width_ + 1];
    const double lower = f00 + fx * (f10 - f00), upper = f01 + fx * (f11 - f01);
    *value = lower + fy * (upper - lower);
    *dgx = ((1.0 - fy) * (f10 - f00) + fy * (f11 - f01)) * inv_resolution_;
    *dgy = (upper - lower) * inv_resolution_;
    return true;
  }

  /// Signed distance (m) at the centre of cell (cx, cy); requires a cell of the grid.
  float cellSignedDistance(int cx, int cy) const {
    return field_[static_cast<std::size_t>(cy) * width_ + cx];
  }
  /// Whether grid cell (cx, cy) is occupied (false outside the grid).
  bool occupied(int cx, int cy) const {
    return cx >= 0 && cy >= 0 && cx < width_ && cy < height_ &&
           occupied_[static_cast<std::size_t>(cy) * width_ + cx] != 0;
  }

  int pyramidLevels() const { return static_cast<int>(pyramid_.size()); }
  const PooledScores& pooled(int level) const { return pyramid_[level]; }

 private:
  int width_ = 0, height_ = 0;
  double resolution_ = 0.0, inv_resolution_ = 0.0;
  geometry::Pose2 origin_, origin_inverse_;
  ScanMatchMapParams params_;
  std::vector<float> field_;  ///< m, signed distance at cell centres, row-major
  std::vector<std::uint8_t> occupied_;
  std::vector<PooledScores> pyramid_;
};

struct ScanMatchParams {
  /// Points used per scan, evenly subsampled from the valid ones (>= min_points).
  std::size_t max_points = 180;
  /// Fewer valid points than this and the match fails (>= 3).
  std::size_t min_points = 20;
  /// Points the coarse search scores, an even subset of those used (>= 3).
  std::size_t coarse_max_points = 90;
  /// false: no coarse search, Levenberg-Marquardt from the guess alone (a guess known to be
  /// within a few centimetres).
  bool coarse_search = true;
  double search_window_xy = 0.5;    ///< m, half-width of the coarse search in x and in y
  double search_window_yaw = 0.35;  ///< rad, half-width of the coarse search in yaw
  /// rad, the coarse search's yaw step; 0: the map resolution seen at the 75th percentile of
  /// the points' ranges (one cell of arc there), clamped to [0.002, 0.02].
  double coarse_angular_step = 0.0;
  /// Fraction (0..1) of the best possible coarse score (every point on a surface) below which
  /// the coarse search finds no fit and the match fails.
  double coarse_min_score = 0.3;
  double huber_delta = 0.03;       ///< m, residuals up to this weigh fully, beyond by delta / |r|
  double outlier_distance = 0.15;  ///< m, residuals beyond are left out (truncated loss)
  /// m, a point within this of the surface after the fit, seen from its free side along a
  /// beam that crosses no occupied cell, is an inlier.
  double inlier_distance = 0.05;
  /// Fraction (0..1) of the points used that must be inliers. It is the share of beams the map
  /// explains from the result, so it bounds how much clutter is tolerated (0.7: 30 %) and how
  /// alike a wrong place must look to be accepted.
  double min_inlier_fraction = 0.7;
  int max_iterations = 30;             ///< Levenberg-Marquardt steps (tried or accepted), >= 1
  double convergence_xy = 1e-4;        ///< m, converged when an accepted step is smaller ...
  double convergence_yaw = 1e-5;       ///< rad, ... than this in yaw too
  double max_offset_xy = 0.75;         ///< m, a result farther than this from the guess fails
  double max_offset_yaw = 0.5;         ///< rad, ... or turned more than this from it
  double covariance_scale = 2.0;       ///< the Gauss-Newton covariance's inflation, >= 1
  double min_residual_stddev = 0.005;  ///< m, floor of the residual standard deviation
  double min_stddev_xy = 0.001;        ///< m, added in quadrature to x and y
  double min_stddev_yaw = 0.001;       ///< rad, added in quadrature to yaw
  /// m (yaw as arc at the points' RMS range), a direction less certain than this is
  /// unconstrained: the guess is kept along it.
  double max_constrained_stddev = 0.25;
  /// m (the same units), the standard deviation reported along an unconstrained direction.
  double unconstrained_stddev = 10.0;
  /// Unconstrained directions tolerated (0..2); more: fails as degenerate. 1 accepts a
  /// featureless corridor, 0 rejects it.
  int max_unconstrained_directions = 1;
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const ScanMatchParams& params);

enum class ScanMatchStatus {
  kConverged,
  kTooFewPoints,    ///< fewer than min_points valid points
  kNoCoarseFit,     ///< the coarse search scored no pose above coarse_min_score
  kIterationLimit,  ///< max_iterations without converging
  kDegenerate,      ///< too many unconstrained directions, or a non-finite result
  kFarFromGuess,    ///< the result is beyond max_offset_xy / max_offset_yaw of the guess
  kTooFewInliers,   ///< inlier fraction below min_inlier_fraction
};
const char* toString(ScanMatchStatus status);

struct ScanMatchResult {
  /// The registered pose; on failure the best pose reached (never to be applied).
  geometry::Pose2 base_in_map;
  /// x, y, yaw in the map frame (m^2, rad^2): symmetric positive definite, finite.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  bool converged = false;
  ScanMatchStatus status = ScanMatchStatus::kTooFewPoints;
  std::string reason;  ///< one line: what failed, with the numbers; empty on success
  int iterations = 0;  ///< Levenberg-Marquardt steps tried
  double inlier_fraction = 0.0;
  double residual_rms = 0.0;  ///< m, over the points within outlier_distance
  std::size_t points_used = 0;
  double coarse_score = 0.0;  ///< fraction of the best possible coarse score (0 if skipped)
  int unconstrained_directions = 0;
};

/// Valid end points of a planar scan in the base frame: beam i at bearing
/// angle_min + i * angle_increment in a laser at `laser_in_base`. Non-finite ranges and ranges
/// outside [range_min, range_max) are skipped (a max reading has no end point); `skipped`
/// (optional) receives how many.
std::vector<Eigen::Vector2d> scanToPoints(const std::vector<float>& ranges, double angle_min,
                                          double angle_increment, double range_min,
                                          double range_max, const geometry::Pose2& laser_in_base,
                                          std::size_t* skipped = nullptr);

/// Register `points_in_base` (non-finite points are skipped) against `map` around
/// `base_in_map_guess`; `laser_origin_in_base` is where the beams start (the laser's position
/// in the base frame), which tells the side of a wall a point was seen from. Throws
/// std::invalid_argument for invalid params or an empty map.
ScanMatchResult matchScan(const ScanMatchMap& map,
                          const std::vector<Eigen::Vector2d>& points_in_base,
                          const geometry::Pose2& base_in_map_guess,
                          const ScanMatchParams& params = {},
                          const Eigen::Vector2d& laser_origin_in_base = Eigen::Vector2d::Zero());

}  // namespace whereami::ekf
