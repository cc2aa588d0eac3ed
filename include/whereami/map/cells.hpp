// The one classification of occupancy-grid cells into free, unknown and occupied, shared by
// the MCL's likelihood map, the EKF's scan-matching map and the navigation costmap, so that
// all three see the same walls and the same open space in a map.
#pragma once

#include <cstdint>
#include <vector>

#include "whereami/map/occupancy_grid.hpp"

namespace whereami::map {

enum class CellClass : std::uint8_t { kFree, kUnknown, kOccupied };

/// Occupancy values (percent) that separate the classes: map_server's default thresholds
/// 0.196 / 0.65, so trinary and scale maps read the same.
struct CellThresholds {
  int free_below = 20;     ///< a value in [0, free_below) is free
  int occupied_from = 65;  ///< a value >= occupied_from is occupied; anything else (and -1) unknown
};

inline CellClass classify(std::int8_t value, const CellThresholds& t = {}) {
  if (value >= 0 && value < t.free_below) return CellClass::kFree;
  if (value >= t.occupied_from) return CellClass::kOccupied;
  return CellClass::kUnknown;
}

/// One byte per cell of `grid` (row-major, as grid.data()): 1 where the cell is of class `c`.
/// Throws std::invalid_argument when t.free_below > t.occupied_from.
std::vector<std::uint8_t> cellMask(const OccupancyGrid& grid, CellClass c,
                                   const CellThresholds& t = {});

}  // namespace whereami::map
