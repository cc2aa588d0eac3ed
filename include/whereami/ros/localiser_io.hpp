// What the MCL and EKF nodes share around their filters: where the map comes from, and an
// initial pose carried forward to now by the odometry.
#pragma once

#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>

#include <functional>
#include <string>

#include "whereami/geometry/pose2.hpp"

namespace whereami::ros_conv {

/// The map a localiser works on, as amcl gets it: the latched `map` topic, or (use_map_topic
/// false) the `static_map` service, asked every 0.5 s until it answers. `on_map` returns
/// whether it took the map; with first_map_only, maps after the first taken are ignored.
class MapSource {
 public:
  using Callback = std::function<bool(const nav_msgs::OccupancyGrid&)>;
  MapSource(ros::NodeHandle& nh, const std::string& who, bool use_map_topic, bool first_map_only,
            Callback on_map);
  bool haveMap() const { return have_map_; }

 private:
  void request();
  void offer(const nav_msgs::OccupancyGrid& map);

  std::string who_;
  bool first_map_only_ = false, have_map_ = false;
  Callback on_map_;
  ros::Subscriber sub_;
  ros::WallTimer timer_;
};

/// `pose`, an estimate of the base at `stamp`, moved by the odometry from `stamp` to the
/// latest odometry (the robot may have moved since the pose was sent); as given when tf has no
/// odometry for that stamp (e.g. a zero stamp).
geometry::Pose2 carryForward(const tf2_ros::Buffer& tf, const geometry::Pose2& pose,
                             const ros::Time& stamp, const std::string& base_frame,
                             const std::string& odom_frame);

}  // namespace whereami::ros_conv
