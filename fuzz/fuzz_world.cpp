// libFuzzer: a world file (the input) standing on a valid map (`map: tiny.yaml`), through
// sim::loadWorld and sim::buildScene. Anything but a result, a sim::WorldError or a
// map::MapError (each naming the file) is a finding.
#include "fuzz_util.hpp"
#include "whereami/map/map_loader.hpp"
#include "whereami/sim/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool ready = (whereami::fuzz::writeTinyMap(), true);
  (void)ready;
  const std::string path = whereami::fuzz::writeFile(
      "world.yaml", std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    const whereami::sim::World world = whereami::sim::loadWorld(path);
    (void)whereami::sim::buildScene(world);
  } catch (const whereami::sim::WorldError&) {
  } catch (const whereami::map::MapError&) {
  }
  return 0;
}
