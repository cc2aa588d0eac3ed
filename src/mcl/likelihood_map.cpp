#include "whereami/mcl/likelihood_map.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "whereami/map/cells.hpp"
#include "whereami/map/distance_transform.hpp"

namespace whereami::mcl {

LikelihoodMap::LikelihoodMap(const map::OccupancyGrid& grid) {
  if (grid.empty() || grid.width() <= 0 || grid.height() <= 0) {
    throw std::invalid_argument("the map is empty");
  }
  if (!(grid.resolution() > 0.0) || !std::isfinite(grid.resolution())) {
    throw std::invalid_argument("the map's resolution is not a positive number");
  }
  width_ = grid.width();
  height_ = grid.height();
  resolution_ = grid.resolution();
  origin_ = grid.origin();
  origin_inverse_ = origin_.inverse();

  // Outside an obstacle, the distance to the obstacles' surface; inside one, its depth below the
  // surface of free space (half a cell from the centre of a cell on either side of a face). An
  // end point on a wall's face then scores the same on either side of it, so the model has no
  // pull into walls (measuring to the occupied cells' centres biases the estimate by up to a
  // cell towards what the laser sees). The depth is taken to free space, not to any
  // non-occupied cell: a wall drawn one cell thick with unknown space behind it (as every
  // mapper leaves it) would otherwise put a point a cell behind the wall as near as one on
  // its face, and pull the pose through the wall by up to a cell. An unknown cell scores the
  // worse of the two: a point in the unknown beyond a wall is as far as it is from free space.
  const std::vector<std::uint8_t> occupied = map::cellMask(grid, map::CellClass::kOccupied);
  const std::vector<std::uint8_t> free = map::cellMask(grid, map::CellClass::kFree);
  const std::size_t n = occupied.size();
  std::vector<std::uint8_t> not_free(n);
  for (std::size_t i = 0; i < n; ++i) {
    not_free[i] = !free[i];
    if (free[i]) free_cells_.push_back(static_cast<std::uint32_t>(i));
  }
  const std::vector<float> outside = map::distanceToSurface(width_, height_, occupied, resolution_);
  const std::vector<float> below_free = map::distanceToSurface(width_, height_, free, resolution_);
  obstacle_distance_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    obstacle_distance_[i] = free[i]       ? outside[i]
                            : occupied[i] ? below_free[i]
                                          : std::max(outside[i], below_free[i]);
  }
  free_distance_ = map::distanceTo(width_, height_, not_free);
  // Beyond the grid's edge counts as not free, so ray casts never leap past it.
  for (int cy = 0; cy < height_; ++cy) {
    for (int cx = 0; cx < width_; ++cx) {
      const float edge = static_cast<float>(std::min({cx + 1, cy + 1, width_ - cx, height_ - cy}));
      float& d = free_distance_[index(cx, cy)];
      d = std::min(d, edge);
    }
  }
}

bool LikelihoodMap::cellAt(double x, double y, int* cx, int* cy) const {
  double gx, gy;
  toGrid(x, y, &gx, &gy);
  // On the grid before the cast: a point far off it (or NaN) does not fit an int.
  if (!(gx >= 0.0 && gy >= 0.0 && gx < width_ && gy < height_)) return false;
  *cx = static_cast<int>(gx);
  *cy = static_cast<int>(gy);
  return true;
}

float LikelihoodMap::obstacleDistanceAt(double x, double y) const {
  int cx, cy;
  return cellAt(x, y, &cx, &cy) ? obstacleDistance(cx, cy) : -1.0f;
}

bool LikelihoodMap::contains(double x, double y) const {
  int cx, cy;
  return cellAt(x, y, &cx, &cy);
}

bool LikelihoodMap::isFreeAt(double x, double y) const {
  int cx, cy;
  return cellAt(x, y, &cx, &cy) && isFree(cx, cy);
}

double LikelihoodMap::castRay(double x, double y, double yaw, double max_range) const {
  double px, py;
  toGrid(x, y, &px, &py);
  const double a = toGridYaw(yaw);
  const double dx = std::cos(a), dy = std::sin(a);
  const double t_max = max_range / resolution_;  // cells
  // Leaping by the distance to the nearest non-free cell minus the worst case of the point's
  // offset in its cell and that cell's half extent (sqrt 2 cells) never skips a non-free cell;
  // near obstacles the ray walks cell to cell (Amanatides & Woo) on integer cell indices, so
  // a ray running along a cell boundary (yaw 0 or pi from a point on a grid line) still
  // moves a whole cell per step.
  constexpr double kSafety = 1.5;
  const int sx = dx > 0.0 ? 1 : -1, sy = dy > 0.0 ? 1 : -1;
  const double tdx = dx != 0.0 ? 1.0 / std::fabs(dx) : INFINITY;
  const double tdy = dy != 0.0 ? 1.0 / std::fabs(dy) : INFINITY;
  double t = 0.0;
  while (t < t_max) {
    const double qx = px + t * dx, qy = py + t * dy;
    // On the grid before the cast: a point far off it (or NaN) does not fit an int.
    if (!(qx >= 0.0 && qy >= 0.0 && qx < width_ && qy < height_)) break;
    int cx = static_cast<int>(qx), cy = static_cast<int>(qy);
    float d = free_distance_[index(cx, cy)];
    if (d <= 0.0f) break;
    if (d > 2.0f) {
      t += d - kSafety;
      continue;
    }
    // Walk until a cell that is not free (the hit), or one with room to leap again.
    double tmx = dx != 0.0 ? t + (dx > 0.0 ? cx + 1 - qx : qx - cx) * tdx : INFINITY;
    double tmy = dy != 0.0 ? t + (dy > 0.0 ? cy + 1 - qy : qy - cy) * tdy : INFINITY;
    bool stop = false;
    while (true) {
      if (tmx < tmy) {
        t = tmx;
        cx += sx;
        tmx += tdx;
      } else {
        t = tmy;
        cy += sy;
        tmy += tdy;
      }
      if (t >= t_max || cx < 0 || cy < 0 || cx >= width_ || cy >= height_) {
        stop = true;
        break;
      }
      d = free_distance_[index(cx, cy)];
      if (d <= 0.0f) {
        stop = true;
        break;
      }
      if (d > 2.0f) {
        t += d - kSafety;  // leap from inside this cell: at least half a cell of progress
        break;
      }
    }
    if (stop) break;
  }
  return std::min(std::max(t, 0.0), t_max) * resolution_;
}

geometry::Pose2 LikelihoodMap::sampleFreePose(Rng& rng) const {
  std::uniform_int_distribution<std::size_t> pick(0, free_cells_.size() - 1);
  const std::uint32_t i = free_cells_[pick(rng)];
  const int cx = static_cast<int>(i % static_cast<std::uint32_t>(width_));
  const int cy = static_cast<int>(i / static_cast<std::uint32_t>(width_));
  const double gx = (cx + uniform(rng, 0.0, 1.0)) * resolution_;
  const double gy = (cy + uniform(rng, 0.0, 1.0)) * resolution_;
  geometry::Pose2 p;
  origin_.transformPoint(gx, gy, &p.x, &p.y);
  p.yaw = geometry::normalizeAngle(uniform(rng, -M_PI, M_PI));
  return p;
}

}  // namespace whereami::mcl
