// map_server: serves a map_server-format map as ROS 1 map_server does.
//   rosrun whereami map_server MAP.yaml
//   rosrun whereami map_server IMAGE RESOLUTION      (legacy form, default thresholds)
// Latched `map` and `map_metadata`, service `static_map`, param `~frame_id` (default "map").
// A map that cannot be loaded ends the node with one line naming the file and exit code 1.
#include <nav_msgs/GetMap.h>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

#include <cstdlib>
#include <iostream>
#include <string>

#include "whereami/map/map_loader.hpp"
#include "whereami/ros/conversions.hpp"

namespace {

constexpr const char* kUsage =
    "usage: map_server MAP.yaml\n"
    "       map_server IMAGE RESOLUTION   (deprecated map_server form)\n";

whereami::map::OccupancyGrid loadFromArgs(int argc, char** argv) {
  using whereami::map::MapError;
  using whereami::map::MapMetadata;
  if (argc == 2) return whereami::map::loadMap(argv[1]);
  // Legacy: image + resolution, map_server's default thresholds, origin at zero.
  MapMetadata meta;
  meta.image_path = argv[1];
  char* end = nullptr;
  meta.resolution = std::strtod(argv[2], &end);
  if (end == argv[2] || *end != '\0') {
    throw MapError(argv[1], std::string("resolution '") + argv[2] + "' is not a number");
  }
  whereami::map::validate(meta, argv[1]);
  return whereami::map::gridFromImage(whereami::map::readImage(meta.image_path), meta);
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "map_server");
  if (argc != 2 && argc != 3) {
    std::cerr << kUsage;
    return 2;
  }

  whereami::map::OccupancyGrid grid;
  try {
    grid = loadFromArgs(argc, argv);
  } catch (const whereami::map::MapError& e) {
    std::cerr << "map_server: error: " << e.what() << std::endl;
    return 1;
  }

  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  const std::string frame_id = pnh.param<std::string>("frame_id", "map");

  nav_msgs::GetMap::Response response;
  response.map = whereami::ros_conv::toOccupancyGridMsg(grid, frame_id, ros::Time::now());

  ros::Publisher metadata_pub = nh.advertise<nav_msgs::MapMetaData>("map_metadata", 1, true);
  ros::Publisher map_pub = nh.advertise<nav_msgs::OccupancyGrid>("map", 1, true);
  metadata_pub.publish(response.map.info);
  map_pub.publish(response.map);

  ros::ServiceServer service =
      nh.advertiseService<nav_msgs::GetMap::Request, nav_msgs::GetMap::Response>(
          "static_map", [&response](nav_msgs::GetMap::Request&, nav_msgs::GetMap::Response& res) {
            res = response;
            return true;
          });

  ROS_INFO("map_server: serving %d x %d map at %.3f m/cell, origin (%.3f, %.3f, %.3f), frame '%s'",
           grid.width(), grid.height(), grid.resolution(), grid.origin().x, grid.origin().y,
           grid.origin().yaw, frame_id.c_str());
  ros::spin();
  return 0;
}
