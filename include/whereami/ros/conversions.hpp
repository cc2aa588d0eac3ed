// Conversions between the ROS-free core's types and ROS messages. Only node targets include
// this; the core library never sees ROS.
#pragma once

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/time.h>

#include <Eigen/Core>
#include <boost/array.hpp>
#include <string>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"

namespace whereami::ros_conv {

geometry_msgs::Pose toPoseMsg(const geometry::Pose2& pose);
/// Planar part of `pose` (yaw from the quaternion; roll and pitch ignored).
geometry::Pose2 fromPoseMsg(const geometry_msgs::Pose& pose);

/// A planar transform: the translation's x, y and the rotation's yaw (z is dropped).
geometry::Pose2 fromTransformMsg(const geometry_msgs::Transform& transform);
geometry_msgs::Transform toTransformMsg(const geometry::Pose2& pose);

/// The (x, y, yaw) block of a row-major 6x6 ROS pose covariance (x y z roll pitch yaw).
Eigen::Matrix3d fromCovarianceMsg(const boost::array<double, 36>& covariance);
/// A 3x3 (x, y, yaw) covariance into a 6x6 ROS one; z, roll and pitch rows are zero.
boost::array<double, 36> toCovarianceMsg(const Eigen::Matrix3d& covariance);

nav_msgs::OccupancyGrid toOccupancyGridMsg(const map::OccupancyGrid& grid,
                                           const std::string& frame_id, const ros::Time& stamp);
map::OccupancyGrid fromOccupancyGridMsg(const nav_msgs::OccupancyGrid& msg);

}  // namespace whereami::ros_conv
