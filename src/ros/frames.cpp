#include "whereami/ros/frames.hpp"

#include <ros/console.h>
#include <tf2/exceptions.h>
#include <tf2_ros/transform_broadcaster.h>

#include <cstdio>
#include <memory>

#include "whereami/ros/conversions.hpp"

namespace whereami::ros_conv {
namespace {

/// tf's target <- source at `stamp` (zero: the latest), or false with tf's own reason.
bool tfLookup(const tf2_ros::Buffer& tf, const std::string& target, const std::string& source,
              const ros::Time& stamp, geometry_msgs::TransformStamped* t, std::string* why) {
  try {
    *t = tf.lookupTransform(target, source, stamp);
    return true;
  } catch (const tf2::TransformException& e) {
    *why = e.what();
    return false;
  }
}

std::string noTransform(const std::string& target, const std::string& source,
                        const ros::Time& stamp, const std::string& why) {
  char at[48] = "";
  if (!stamp.isZero()) std::snprintf(at, sizeof at, " at %.3f s", stamp.toSec());
  return "no transform " + target + " <- " + source + at + ": " + why;
}

}  // namespace

bool lookupPose2(const tf2_ros::Buffer& tf, const std::string& target, const std::string& source,
                 const ros::Time& stamp, geometry::Pose2* pose, std::string* error) {
  geometry_msgs::TransformStamped t;
  std::string why;
  if (!tfLookup(tf, target, source, stamp, &t, &why)) {
    *error = noTransform(target, source, stamp, why);
    return false;
  }
  *pose = fromTransformMsg(t.transform);
  return true;
}

bool lookupLatestPose2(const tf2_ros::Buffer& tf, const std::string& target,
                       const std::string& source, const ros::Time& now,
                       const ros::Duration& max_age, geometry::Pose2* pose, std::string* error) {
  geometry_msgs::TransformStamped t;
  std::string why;
  if (!tfLookup(tf, target, source, ros::Time(0), &t, &why)) {
    *error = noTransform(target, source, ros::Time(0), why);
    return false;
  }
  const ros::Time stamp = t.header.stamp;
  // (In seconds: ros::Time arithmetic below zero throws.)
  const double age = now.toSec() - stamp.toSec();
  if (!stamp.isZero() && age > max_age.toSec()) {
    char text[160];
    std::snprintf(text, sizeof text, " is %.3f s old (stamped %.3f s, now %.3f s; at most %.3f s)",
                  age, stamp.toSec(), now.toSec(), max_age.toSec());
    *error = "the transform " + target + " <- " + source + text;
    return false;
  }
  *pose = fromTransformMsg(t.transform);
  return true;
}

bool baseInOdomAt(const tf2_ros::Buffer& tf, const std::string& odom_frame,
                  const std::string& base_frame, const ros::Time& stamp, const std::string& who,
                  const char* what, geometry::Pose2* base_in_odom) {
  geometry_msgs::TransformStamped t;
  std::string why;
  if (!tfLookup(tf, odom_frame, base_frame, stamp, &t, &why)) {
    ROS_WARN_THROTTLE(5.0, "%s: no odometry %s <- %s at the %s's time: %s", who.c_str(),
                      odom_frame.c_str(), base_frame.c_str(), what, why.c_str());
    return false;
  }
  *base_in_odom = fromTransformMsg(t.transform);
  return true;
}

MountCache::MountCache(const tf2_ros::Buffer& tf, std::string who, OnNew on_new)
    : tf_(tf), who_(std::move(who)), on_new_(std::move(on_new)) {}

bool MountCache::lookup(const std::string& base_frame, const std::string& frame,
                        const ros::Time& stamp, const char* what, geometry_msgs::Transform* mount) {
  const auto key = std::make_pair(base_frame, frame);
  const auto it = mounts_.find(key);
  if (it != mounts_.end()) {
    *mount = it->second;
    return true;
  }
  geometry_msgs::TransformStamped t;
  std::string why;
  if (!tfLookup(tf_, base_frame, frame, stamp, &t, &why)) {
    ROS_WARN_THROTTLE(5.0, "%s: no transform %s <- %s: %s; %s skipped", who_.c_str(),
                      base_frame.c_str(), frame.c_str(), why.c_str(), what);
    return false;
  }
  *mount = mounts_[key] = t.transform;
  if (on_new_) on_new_(frame, *mount);
  return true;
}

TimeJumpDetector::Step TimeJumpDetector::observe(const ros::Time& stamp) {
  if (!latest_.isZero() && stamp + threshold_ < latest_) {
    jumped_from_ = latest_;
    latest_ = stamp;
    return Step::kJumpedBack;
  }
  if (!latest_.isZero() && stamp < latest_) return Step::kBehind;
  latest_ = stamp;
  return Step::kForward;
}

MapOdomBroadcaster::MapOdomBroadcaster() {
  auto broadcaster = std::make_shared<tf2_ros::TransformBroadcaster>();
  sink_ = [broadcaster](const geometry_msgs::TransformStamped& t) {
    broadcaster->sendTransform(t);
  };
}

void MapOdomBroadcaster::update(const geometry::Pose2& base_in_map,
                                const geometry::Pose2& base_in_odom) {
  // map <- odom = (map <- base) * (odom <- base)^-1
  odom_in_map_ = base_in_map.compose(base_in_odom.inverse());
  have_transform_ = true;
}

bool MapOdomBroadcaster::due(const ros::Time& stamp, const ros::Duration& tolerance) const {
  return have_transform_ && stamp + tolerance > last_sent_;
}

bool MapOdomBroadcaster::send(const ros::Time& stamp, const ros::Duration& tolerance,
                              const std::string& map_frame, const std::string& odom_frame) {
  if (!due(stamp, tolerance)) return false;
  geometry_msgs::TransformStamped t;
  t.header.stamp = last_sent_ = stamp + tolerance;
  t.header.frame_id = map_frame;
  t.child_frame_id = odom_frame;
  t.transform = toTransformMsg(odom_in_map_);
  sink_(t);
  return true;
}

void MapOdomBroadcaster::reset() {
  have_transform_ = false;
  last_sent_ = ros::Time();
}

}  // namespace whereami::ros_conv
