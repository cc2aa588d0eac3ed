#include "whereami/map/distance_transform.hpp"

#include <algorithm>
#include <cstddef>
#include <opencv2/imgproc.hpp>

namespace whereami::map {

std::vector<float> distanceTo(int width, int height, const std::vector<std::uint8_t>& is_target) {
  DistanceTransform transform;
  return transform.compute(width, height, is_target);
}

const std::vector<float>& DistanceTransform::compute(int width, int height,
                                                     const std::vector<std::uint8_t>& is_target) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  source_.resize(n);
  distance_.resize(n);
  for (std::size_t i = 0; i < n; ++i) source_[i] = is_target[i] ? 0 : 255;
  if (n == 0) return distance_;
  // OpenCV works in our buffers: headers over them, and a destination of the right size and
  // type, which distanceTransform then fills instead of allocating its own.
  const cv::Mat src(height, width, CV_8U, source_.data());
  cv::Mat dist(height, width, CV_32F, distance_.data());
  cv::distanceTransform(src, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  if (dist.ptr<float>() != distance_.data()) {  // had OpenCV allocated after all: copy
    for (int cy = 0; cy < height; ++cy) {
      const float* row = dist.ptr<float>(cy);
      std::copy(row, row + width, distance_.begin() + static_cast<std::ptrdiff_t>(cy) * width);
    }
  }
  return distance_;
}

std::vector<float> distanceToSurface(int width, int height,
                                     const std::vector<std::uint8_t>& in_region,
                                     double resolution) {
  std::vector<float> out = distanceTo(width, height, in_region);
  for (float& d : out) d = static_cast<float>(std::max(0.0f, d - 0.5f) * resolution);
  return out;
}

}  // namespace whereami::map
