// Exact Euclidean distance transform of a grid mask, shared by the MCL's likelihood field and
// the EKF's scan-matching field.
#pragma once

#include <cstdint>
#include <vector>

namespace whereami::map {

/// Distance (in cells, centre to centre) from every cell of a row-major width x height grid
/// to the nearest cell where `is_target` is non-zero: OpenCV's precise transform
/// (DIST_MASK_PRECISE, Felzenszwalb & Huttenlocher), exact. With no target cell at all every
/// distance is large.
std::vector<float> distanceTo(int width, int height, const std::vector<std::uint8_t>& is_target);

}  // namespace whereami::map
