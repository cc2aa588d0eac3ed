// libFuzzer: a map as the nodes receive it on `map` (nav_msgs/OccupancyGrid: width, height,
// resolution, origin and the cells, all from the input, sizes that do not add up included),
// through ros_conv::fromOccupancyGridMsg and then the MCL's likelihood map, as the MCL, the EKF
// and move_base take a new map. A message is refused with std::invalid_argument, or gives a map
// the likelihood field is built on; it never allocates more than its cells.
#include <nav_msgs/OccupancyGrid.h>

#include <cstring>
#include <stdexcept>

#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/ros/conversions.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 4 + 4 + 4 + 7 * 8) return 0;
  nav_msgs::OccupancyGrid msg;
  std::memcpy(&msg.info.width, data, 4);
  std::memcpy(&msg.info.height, data + 4, 4);
  std::memcpy(&msg.info.resolution, data + 8, 4);
  double pose[7];
  std::memcpy(pose, data + 12, sizeof(pose));
  msg.info.origin.position.x = pose[0];
  msg.info.origin.position.y = pose[1];
  msg.info.origin.position.z = pose[2];
  msg.info.origin.orientation.x = pose[3];
  msg.info.origin.orientation.y = pose[4];
  msg.info.origin.orientation.z = pose[5];
  msg.info.origin.orientation.w = pose[6];
  const size_t head = 12 + sizeof(pose);
  msg.data.assign(reinterpret_cast<const int8_t*>(data + head),
                  reinterpret_cast<const int8_t*>(data + size));
  try {
    const auto grid = whereami::ros_conv::fromOccupancyGridMsg(msg);
    const whereami::mcl::LikelihoodMap field(grid);
    if (field.width() != static_cast<int>(msg.info.width)) __builtin_trap();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
