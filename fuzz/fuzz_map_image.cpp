// libFuzzer: the image file of a map (the input: PGM, PNG, anything OpenCV reads) under a valid
// YAML, through map::loadMap. Anything but a result or a map::MapError is a finding.
#include "fuzz_util.hpp"
#include "whereami/map/map_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string yaml = whereami::fuzz::writeFile(
      "image_map.yaml",
      "image: image.bin\nresolution: 0.05\norigin: [-1.0, -2.0, 0.3]\nnegate: 0\n"
      "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n");
  whereami::fuzz::writeFile("image.bin",
                            std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    const auto grid = whereami::map::loadMap(yaml);
    if (grid.width() <= 0 || grid.height() <= 0) __builtin_trap();
  } catch (const whereami::map::MapError&) {
  }
  return 0;
}
