// libFuzzer: a map_server YAML (the input) over a valid image, through map::loadMap. Anything but
// a result or a map::MapError (naming the file) is a finding.
#include "fuzz_util.hpp"
#include "whereami/map/map_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool ready = (whereami::fuzz::writeTinyMap(), true);
  (void)ready;
  const std::string yaml = whereami::fuzz::writeFile(
      "map.yaml", std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    whereami::map::MapMetadata meta;
    const auto grid = whereami::map::loadMap(yaml, &meta);
    if (grid.width() <= 0 || grid.height() <= 0) __builtin_trap();  // a map is never empty
  } catch (const whereami::map::MapError&) {
  }
  return 0;
}
