#include "whereami/nav/costmap.hpp"

#include <algorithm>
#include <cmath>

namespace whereami::nav {

Costmap::Costmap(int width, int height, double resolution, double origin_x, double origin_y,
                 std::uint8_t fill)
    : width_(std::max(width, 0)),
      height_(std::max(height, 0)),
      resolution_(resolution),
      origin_x_(origin_x),
      origin_y_(origin_y),
      cells_(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), fill) {}

bool Costmap::worldToCell(double x, double y, int* cx, int* cy) const {
  if (empty() || !(resolution_ > 0.0)) return false;
  const double fx = std::floor((x - origin_x_) / resolution_);
  const double fy = std::floor((y - origin_y_) / resolution_);
  if (!(fx >= 0.0 && fy >= 0.0 && fx < width_ && fy < height_)) return false;
  *cx = static_cast<int>(fx);
  *cy = static_cast<int>(fy);
  return true;
}

void Costmap::worldToCellUnbounded(double x, double y, int* cx, int* cy) const {
  const double fx = std::floor((x - origin_x_) / resolution_);
  const double fy = std::floor((y - origin_y_) / resolution_);
  // Clamp far outside values so the int conversion stays defined.
  *cx = static_cast<int>(std::clamp(fx, -1e8, 1e8));
  *cy = static_cast<int>(std::clamp(fy, -1e8, 1e8));
}

void Costmap::moveOrigin(double origin_x, double origin_y, std::uint8_t fill) {
  // (A hair of slack so a move of exactly k cells is k, not k - 1, in floating point.)
  const int shift_x = static_cast<int>(std::floor((origin_x - origin_x_) / resolution_ + 1e-9));
  const int shift_y = static_cast<int>(std::floor((origin_y - origin_y_) / resolution_ + 1e-9));
  if (shift_x == 0 && shift_y == 0) return;
  std::vector<std::uint8_t> moved(cells_.size(), fill);
  for (int cy = 0; cy < height_; ++cy) {
    const int oy = cy + shift_y;
    if (oy < 0 || oy >= height_) continue;
    for (int cx = 0; cx < width_; ++cx) {
      const int ox = cx + shift_x;
      if (ox < 0 || ox >= width_) continue;
      moved[index(cx, cy)] = cells_[index(ox, oy)];
    }
  }
  cells_.swap(moved);
  origin_x_ += shift_x * resolution_;
  origin_y_ += shift_y * resolution_;
}

void Costmap::fill(std::uint8_t value) { std::fill(cells_.begin(), cells_.end(), value); }

std::int8_t toOccupancyValue(std::uint8_t cost) {
  if (cost == kNoInformation) return -1;
  if (cost == kLethal) return 100;
  if (cost == kInscribed) return 99;
  if (cost == kFreeSpace) return 0;
  return static_cast<std::int8_t>(1 + (97 * (cost - 1)) / 251);
}

}  // namespace whereami::nav
