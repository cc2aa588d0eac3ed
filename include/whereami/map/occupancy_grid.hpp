// A 2D occupancy grid in ROS's nav_msgs/OccupancyGrid convention, free of ROS:
// row-major cells, cell (0, 0) at the grid's origin corner (the bottom-left pixel of a
// map_server image), values 0..100 = occupancy probability in percent, -1 = unknown.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "whereami/geometry/pose2.hpp"

namespace whereami::map {

class OccupancyGrid {
 public:
  static constexpr int8_t kFree = 0;
  static constexpr int8_t kOccupied = 100;
  static constexpr int8_t kUnknown = -1;

  OccupancyGrid() = default;
  /// A width × height grid (cells) of square cells `resolution` metres wide whose cell (0, 0)
  /// corner lies at `origin` in the map frame, every cell set to `fill`.
  OccupancyGrid(int width, int height, double resolution, const geometry::Pose2& origin,
                int8_t fill = kUnknown);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }  ///< m / cell
  const geometry::Pose2& origin() const { return origin_; }
  bool empty() const { return data_.empty(); }

  bool contains(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < width_ && cy < height_; }
  std::size_t index(int cx, int cy) const {
    return static_cast<std::size_t>(cy) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(cx);
  }
  int8_t at(int cx, int cy) const { return data_[index(cx, cy)]; }
  int8_t& at(int cx, int cy) { return data_[index(cx, cy)]; }

  const std::vector<int8_t>& data() const { return data_; }
  std::vector<int8_t>& data() { return data_; }

  /// The cell holding map-frame point (x, y); false (outputs untouched) when outside the grid.
  bool worldToCell(double x, double y, int* cx, int* cy) const;
  /// The map-frame coordinates of the centre of cell (cx, cy).
  void cellCentre(int cx, int cy, double* x, double* y) const;

  std::size_t count(int8_t value) const;

 private:
  int width_ = 0;
  int height_ = 0;
  double resolution_ = 0.0;
  geometry::Pose2 origin_;
  std::vector<int8_t> data_;
};

}  // namespace whereami::map
