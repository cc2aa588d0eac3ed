#include "whereami/map/cells.hpp"

#include <stdexcept>
#include <string>

namespace whereami::map {

std::vector<std::uint8_t> cellMask(const OccupancyGrid& grid, CellClass c,
                                   const CellThresholds& t) {
  if (t.free_below > t.occupied_from) {
    throw std::invalid_argument("cell thresholds: free_below (" + std::to_string(t.free_below) +
                                ") must not exceed occupied_from (" +
                                std::to_string(t.occupied_from) + ")");
  }
  // Copies, so that the compiler need not reload them after each store to the byte mask.
  const CellThresholds thresholds = t;
  const std::int8_t* values = grid.data().data();
  const std::size_t n = grid.data().size();
  std::vector<std::uint8_t> mask(n);
  std::uint8_t* out = mask.data();
  for (std::size_t i = 0; i < n; ++i) out[i] = classify(values[i], thresholds) == c;
  return mask;
}

}  // namespace whereami::map
