// libFuzzer: a robot description (the input, URDF XML) through sim::parseRobotModel, as the world
// node reads robot_description. Anything but a model or a sim::RobotModelError is a finding.
#include <string>

#include "whereami/sim/robot_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    (void)whereami::sim::parseRobotModel(xml, "fuzz");
  } catch (const whereami::sim::RobotModelError&) {
  }
  return 0;
}
