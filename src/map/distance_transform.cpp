#include "whereami/map/distance_transform.hpp"

#include <algorithm>
#include <cstddef>
#include <opencv2/imgproc.hpp>

namespace whereami::map {

std::vector<float> distanceTo(int width, int height, const std::vector<std::uint8_t>& is_target) {
  cv::Mat src(height, width, CV_8U);
  for (int cy = 0; cy < height; ++cy) {
    auto* row = src.ptr<std::uint8_t>(cy);
    for (int cx = 0; cx < width; ++cx) {
      row[cx] = is_target[static_cast<std::size_t>(cy) * width + cx] ? 0 : 255;
    }
  }
  cv::Mat dist;
  cv::distanceTransform(src, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  std::vector<float> out(static_cast<std::size_t>(width) * height);
  for (int cy = 0; cy < height; ++cy) {
    const float* row = dist.ptr<float>(cy);
    std::copy(row, row + width, out.begin() + static_cast<std::ptrdiff_t>(cy) * width);
  }
  return out;
}

std::vector<float> distanceToSurface(int width, int height,
                                     const std::vector<std::uint8_t>& in_region,
                                     double resolution) {
  std::vector<float> out = distanceTo(width, height, in_region);
  for (float& d : out) d = static_cast<float>(std::max(0.0f, d - 0.5f) * resolution);
  return out;
}

}  // namespace whereami::map
