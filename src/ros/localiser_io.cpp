#include "whereami/ros/localiser_io.hpp"

#include <nav_msgs/GetMap.h>
#include <tf2/exceptions.h>

#include "whereami/ros/conversions.hpp"

namespace whereami::ros_conv {

MapSource::MapSource(ros::NodeHandle& nh, const std::string& who, bool use_map_topic,
                     bool first_map_only, Callback on_map)
    : who_(who), first_map_only_(first_map_only), on_map_(std::move(on_map)) {
  if (use_map_topic) {
    sub_ = nh.subscribe<nav_msgs::OccupancyGrid>(
        "map", 1, [this](const nav_msgs::OccupancyGrid::ConstPtr& m) { offer(*m); });
  } else {
    timer_ = nh.createWallTimer(ros::WallDuration(0.5),
                                [this](const ros::WallTimerEvent&) { request(); });
    request();
  }
}

void MapSource::offer(const nav_msgs::OccupancyGrid& map) {
  if (first_map_only_ && have_map_) return;
  if (on_map_(map)) have_map_ = true;
}

void MapSource::request() {
  if (have_map_) {
    timer_.stop();
    return;
  }
  if (!ros::service::exists("static_map", false)) {
    ROS_WARN_THROTTLE(10.0, "%s: waiting for the static_map service", who_.c_str());
    return;
  }
  nav_msgs::GetMap srv;
  if (ros::service::call("static_map", srv)) {
    offer(srv.response.map);
    if (have_map_) timer_.stop();  // a rejected map: ask again
  }
}

geometry::Pose2 carryForward(const tf2_ros::Buffer& tf, const geometry::Pose2& pose,
                             const ros::Time& stamp, const std::string& base_frame,
                             const std::string& odom_frame) {
  try {
    const auto moved = tf.lookupTransform(base_frame, ros::Time(0), base_frame, stamp, odom_frame,
                                          ros::Duration(0.2));
    return pose.compose(fromTransformMsg(moved.transform).inverse());
  } catch (const tf2::TransformException&) {
    return pose;
  }
}

}  // namespace whereami::ros_conv
