// A 2D cost grid in costmap_2d's convention, free of ROS: one byte per cell, 0 free, 1..252
// inflated (the nearer an obstacle the higher), 253 inscribed (the robot's centre there means
// its footprint touches an obstacle whatever its heading), 254 lethal (an obstacle), 255 no
// information. Cells are square, axis-aligned with the costmap's frame, cell (0, 0)'s outer
// corner at `origin` (costmap_2d ignores a map's yaw; so do we, and the node refuses one).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace whereami::nav {

constexpr std::uint8_t kFreeSpace = 0;
constexpr std::uint8_t kInscribed = 253;
constexpr std::uint8_t kLethal = 254;
constexpr std::uint8_t kNoInformation = 255;

class Costmap {
 public:
  Costmap() = default;
  Costmap(int width, int height, double resolution, double origin_x, double origin_y,
          std::uint8_t fill = kFreeSpace);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }  ///< m / cell
  double originX() const { return origin_x_; }       ///< m, cell (0, 0)'s outer corner
  double originY() const { return origin_y_; }
  bool empty() const { return cells_.empty(); }
  double sizeX() const { return width_ * resolution_; }  ///< m
  double sizeY() const { return height_ * resolution_; }

  bool contains(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < width_ && cy < height_; }
  std::size_t index(int cx, int cy) const {
    return static_cast<std::size_t>(cy) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(cx);
  }
  std::uint8_t at(int cx, int cy) const { return cells_[index(cx, cy)]; }
  std::uint8_t& at(int cx, int cy) { return cells_[index(cx, cy)]; }
  /// The cost at (cx, cy), or `outside` beyond the grid.
  std::uint8_t get(int cx, int cy, std::uint8_t outside = kLethal) const {
    return contains(cx, cy) ? cells_[index(cx, cy)] : outside;
  }

  /// The cell holding (x, y); false (outputs untouched) outside the grid.
  bool worldToCell(double x, double y, int* cx, int* cy) const;
  /// The cell holding (x, y) even outside the grid (indices may be out of range).
  void worldToCellUnbounded(double x, double y, int* cx, int* cy) const;
  /// The centre of cell (cx, cy).
  void cellCentre(int cx, int cy, double* x, double* y) const {
    *x = origin_x_ + (cx + 0.5) * resolution_;
    *y = origin_y_ + (cy + 0.5) * resolution_;
  }

  /// Move the window so its origin is (origin_x, origin_y), snapped to whole cells of the
  /// current grid; cells that stay inside keep their value, new ones get `fill`.
  void moveOrigin(double origin_x, double origin_y, std::uint8_t fill);
  void fill(std::uint8_t value);

  const std::vector<std::uint8_t>& cells() const { return cells_; }
  std::vector<std::uint8_t>& cells() { return cells_; }

 private:
  int width_ = 0, height_ = 0;
  double resolution_ = 0.0;
  double origin_x_ = 0.0, origin_y_ = 0.0;
  std::vector<std::uint8_t> cells_;
};

/// costmap_2d's translation of a cost into an OccupancyGrid value (what rviz draws):
/// 0 -> 0, 253 -> 99, 254 -> 100, 255 -> -1, 1..252 -> 1 + 97 (c - 1) / 251.
std::int8_t toOccupancyValue(std::uint8_t cost);

/// The cells a straight segment from cell (x0, y0) to cell (x1, y1) passes, both ends included
/// (Bresenham), handed to `visit(cx, cy)`; `visit` returning false stops the walk early and
/// makes the function return false.
template <typename Visit>
bool traceLine(int x0, int y0, int x1, int y1, Visit&& visit) {
  const int dx = x1 > x0 ? x1 - x0 : x0 - x1, dy = y1 > y0 ? y1 - y0 : y0 - y1;
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int err = dx - dy;
  int x = x0, y = y0;
  while (true) {
    if (!visit(x, y)) return false;
    if (x == x1 && y == y1) return true;
    const int e2 = 2 * err;
    if (e2 > -dy) {
      err -= dy;
      x += sx;
    }
    if (e2 < dx) {
      err += dx;
      y += sy;
    }
  }
}

}  // namespace whereami::nav
