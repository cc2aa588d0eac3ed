// map_server: serves a map_server-format map as ROS 1 map_server does.
//   rosrun whereami map_server MAP.yaml
//   rosrun whereami map_server IMAGE RESOLUTION      (deprecated form: ~negate,
//                                                    ~occupied_thresh, ~free_thresh)
// Latched `map` and `map_metadata`, service `static_map`, param `~frame_id` (default "map").
// A map that cannot be loaded ends the node with one line naming the file and exit code 1.
#include <nav_msgs/GetMap.h>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>

#include "whereami/map/map_loader.hpp"
#include "whereami/ros/conversions.hpp"

namespace {

constexpr const char* kUsage =
    "usage: map_server MAP.yaml\n"
    "       map_server IMAGE RESOLUTION   (deprecated map_server form)\n";

whereami::map::OccupancyGrid loadFromArgs(int argc, char** argv, const ros::NodeHandle* pnh) {
  using whereami::map::MapError;
  using whereami::map::MapMetadata;
  if (argc == 2) return whereami::map::loadMap(argv[1]);
  // Deprecated form, as ROS map_server: image + resolution, origin at zero, trinary, and the
  // thresholds and negate from private parameters (map_server's defaults).
  MapMetadata meta;
  meta.image_path = argv[1];
  char* end = nullptr;
  meta.resolution = std::strtod(argv[2], &end);
  if (end == argv[2] || *end != '\0') {
    throw MapError(argv[1], std::string("resolution '") + argv[2] + "' is not a number");
  }
  meta.negate = pnh->param("negate", 0) != 0;
  meta.occupied_thresh = pnh->param("occupied_thresh", meta.occupied_thresh);
  meta.free_thresh = pnh->param("free_thresh", meta.free_thresh);
  whereami::map::validate(meta, argv[1]);
  return whereami::map::gridFromImage(whereami::map::readImage(meta.image_path), meta);
}

}  // namespace

int main(int argc, char** argv) {
  // Anonymous, as ROS map_server, so that several can run (a launch file's name= still wins).
  ros::init(argc, argv, "map_server", ros::init_options::AnonymousName);
  if (argc != 2 && argc != 3) {
    std::cerr << kUsage;
    return 2;
  }

  // A map file is read before the node contacts the master (a bad file fails at once); the
  // deprecated form needs the master for its parameters.
  std::unique_ptr<ros::NodeHandle> legacy_params;
  if (argc == 3) legacy_params = std::make_unique<ros::NodeHandle>("~");
  whereami::map::OccupancyGrid grid;
  try {
    grid = loadFromArgs(argc, argv, legacy_params.get());
  } catch (const whereami::map::MapError& e) {
    std::cerr << "map_server: error: " << e.what() << std::endl;
    return 1;
  }

  if (argc == 3) {
    ROS_WARN("map_server: the IMAGE RESOLUTION form is deprecated; give a map YAML file instead");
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
