// Exact Euclidean distance transforms of a grid mask, shared by the MCL's likelihood field and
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

/// distanceTo for a caller that transforms a grid again and again (a costmap inflated every
/// cycle): the same distances, into images kept from one call to the next, so that a grid of
/// the same size allocates nothing. (Allocating and freeing megabytes twenty times a second
/// leaves glibc's heap fragmented: a process's resident set then creeps up over hours.)
class DistanceTransform {
 public:
  /// The distances of distanceTo(width, height, is_target), row-major, valid until the next
  /// call.
  const std::vector<float>& compute(int width, int height,
                                    const std::vector<std::uint8_t>& is_target);

 private:
  std::vector<std::uint8_t> source_;
  std::vector<float> distance_;
};

/// Metres from the centre of every cell of a row-major width x height grid of `resolution` m
/// cells to the surface of the region where `in_region` is non-zero: the centre-to-centre
/// distance to the nearest region cell (as distanceTo) less half a cell, times `resolution`;
/// never negative, so 0 inside the region. A cell touching the surface is half a cell from it.
/// The depth of a cell below the surface of a region is the same function of the region's
/// complement. With no region cell at all every distance is large.
std::vector<float> distanceToSurface(int width, int height,
                                     const std::vector<std::uint8_t>& in_region, double resolution);

}  // namespace whereami::map
