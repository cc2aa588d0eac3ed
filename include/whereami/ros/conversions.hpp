// Conversions between the ROS-free core's types and ROS messages. Only node targets include
// this; the core library never sees ROS.
#pragma once

#include <geometry_msgs/Pose.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/time.h>

#include <string>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"

namespace whereami::ros_conv {

geometry_msgs::Pose toPoseMsg(const geometry::Pose2& pose);
/// Planar part of `pose` (yaw from the quaternion; roll and pitch ignored).
geometry::Pose2 fromPoseMsg(const geometry_msgs::Pose& pose);

nav_msgs::OccupancyGrid toOccupancyGridMsg(const map::OccupancyGrid& grid,
                                           const std::string& frame_id, const ros::Time& stamp);
map::OccupancyGrid fromOccupancyGridMsg(const nav_msgs::OccupancyGrid& msg);

}  // namespace whereami::ros_conv
