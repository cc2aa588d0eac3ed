// The map as the localiser reads it, precomputed once per map:
//  - for every cell, the distance from its centre to the surface of the nearest occupied
//    cells, or inside them the depth below the surface of free space, and in unknown cells
//    the larger of the two (map::distanceToSurface: exact Euclidean
//    distance transforms, OpenCV's DIST_MASK_PRECISE, i.e. Felzenszwalb & Huttenlocher, of the
//    centre-to-centre distances, less half a cell), for the likelihood-field models;
//  - the distance from every cell to the nearest cell that is not free (occupied or unknown),
//    which lets the beam model's ray casts leap through open space ("sphere tracing") and walk
//    cell by cell only near obstacles, with the same result as a cell-by-cell traversal;
//  - the list of free cells, for uniform (global) sampling.
// Cells are classed by map::classify with its default thresholds (map/cells.hpp: free when
// 0 <= value < 20, occupied when value >= 65, unknown otherwise).
#pragma once

#include <cstdint>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/mcl/random.hpp"

namespace whereami::mcl {

class LikelihoodMap {
 public:
  LikelihoodMap() = default;
  /// Precompute from `grid`. Throws std::invalid_argument for an empty grid or a resolution
  /// that is not positive.
  explicit LikelihoodMap(const map::OccupancyGrid& grid);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }
  const geometry::Pose2& origin() const { return origin_; }
  bool empty() const { return width_ == 0; }
  std::size_t freeCellCount() const { return free_cells_.size(); }

  /// A map-frame pose expressed in the grid's frame, in cells (the origin corner at 0, 0).
  void toGrid(double x, double y, double* gx, double* gy) const {
    double px, py;
    origin_inverse_.transformPoint(x, y, &px, &py);
    *gx = px / resolution_;
    *gy = py / resolution_;
  }
  /// Yaw of a map-frame direction in the grid's frame.
  double toGridYaw(double yaw) const { return yaw - origin_.yaw; }

  /// Distance (m) from grid-frame cell (cx, cy) to the nearest obstacle surface (inside an
  /// obstacle its depth below free space; in unknown cells the larger of the two); negative
  /// outside the grid. Uncapped: callers clamp to their maximum.
  float obstacleDistance(int cx, int cy) const {
    if (cx < 0 || cy < 0 || cx >= width_ || cy >= height_) return -1.0f;
    return obstacle_distance_[index(cx, cy)];
  }
  /// The same at map-frame point (x, y).
  float obstacleDistanceAt(double x, double y) const;

  bool isFree(int cx, int cy) const {
    return cx >= 0 && cy >= 0 && cx < width_ && cy < height_ && free_distance_[index(cx, cy)] > 0;
  }
  bool isFreeAt(double x, double y) const;
  bool contains(double x, double y) const;
  /// The grid-frame cell of map-frame (x, y); false (and no cell) off the grid or for NaN.
  bool cellAt(double x, double y, int* cx, int* cy) const;

  /// Range (m) from map-frame point (x, y) along map-frame `yaw` to the first cell that is not
  /// free (or the grid's edge), capped at `max_range`; 0 when the point itself is not free.
  double castRay(double x, double y, double yaw, double max_range) const;

  /// A pose uniformly distributed over the free cells (uniform within the cell and in yaw).
  /// Requires freeCellCount() > 0.
  geometry::Pose2 sampleFreePose(Rng& rng) const;

  const std::vector<float>& obstacleDistances() const { return obstacle_distance_; }

 private:
  std::size_t index(int cx, int cy) const {
    return static_cast<std::size_t>(cy) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(cx);
  }

  int width_ = 0, height_ = 0;
  double resolution_ = 0.0;
  geometry::Pose2 origin_, origin_inverse_;
  std::vector<float> obstacle_distance_;  ///< m to the nearest obstacle surface (or depth)
  std::vector<float> free_distance_;      ///< cells to the nearest non-free cell; 0 = not free
  std::vector<std::uint32_t> free_cells_;
};

}  // namespace whereami::mcl
