#include "whereami/map/occupancy_grid.hpp"

#include <algorithm>
#include <cmath>

namespace whereami::map {

OccupancyGrid::OccupancyGrid(int width, int height, double resolution,
                             const geometry::Pose2& origin, int8_t fill)
    : width_(std::max(width, 0)),
      height_(std::max(height, 0)),
      resolution_(resolution),
      origin_(origin),
      data_(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), fill) {}

bool OccupancyGrid::worldToCell(double x, double y, int* cx, int* cy) const {
  if (empty() || !(resolution_ > 0.0)) return false;
  // Express the point in the grid's own frame (origin corner, axes along rows/columns).
  double gx, gy;
  origin_.inverse().transformPoint(x, y, &gx, &gy);
  const double fx = std::floor(gx / resolution_);
  const double fy = std::floor(gy / resolution_);
  if (!(fx >= 0.0 && fy >= 0.0 && fx < width_ && fy < height_)) return false;
  *cx = static_cast<int>(fx);
  *cy = static_cast<int>(fy);
  return true;
}

void OccupancyGrid::cellCentre(int cx, int cy, double* x, double* y) const {
  origin_.transformPoint((cx + 0.5) * resolution_, (cy + 0.5) * resolution_, x, y);
}

std::size_t OccupancyGrid::count(int8_t value) const {
  return static_cast<std::size_t>(std::count(data_.begin(), data_.end(), value));
}

}  // namespace whereami::map
