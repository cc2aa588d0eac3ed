// libFuzzer: a camera image as sensor_msgs/Image's fields (encoding, width, height, step from
// the input's head, the pixels its rest), through ekf::toRgb8 as the EKF node reads images.
// It must answer true with width * height * 3 bytes, or false with a reason; never read or
// write out of bounds.
#include <cstring>
#include <string>
#include <vector>

#include "whereami/ekf/landmarks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 13) return 0;
  static const char* const kEncodings[] = {"rgb8", "bgr8", "rgba8", "bgra8", "mono8",
                                           "16UC1", "bayer_rggb8", "", "yuv422"};
  const std::string encoding = kEncodings[data[0] % (sizeof(kEncodings) / sizeof(*kEncodings))];
  std::uint32_t w, h, step;
  std::memcpy(&w, data + 1, 4);
  std::memcpy(&h, data + 5, 4);
  std::memcpy(&step, data + 9, 4);
  // A message's width and height are uint32; the node casts them to int, as here.
  const int width = static_cast<int>(w), height = static_cast<int>(h);
  const std::vector<uint8_t> pixels(data + 13, data + size);  // exactly the bytes there are
  std::vector<uint8_t> rgb;
  std::string error;
  if (whereami::ekf::toRgb8(encoding, pixels.data(), pixels.size(), width, height, step, &rgb,
                            &error)) {
    if (width <= 0 || height <= 0 ||
        rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
      __builtin_trap();
    }
  } else if (error.empty()) {
    __builtin_trap();  // a refusal always says why
  }
  return 0;
}
