// What the nodes share around tf: sensor mounts looked up once, planar poses looked up at a
// stamp or at the latest time (with a staleness check), sim time jumping back (a world reset),
// and the map->odom transform a localiser broadcasts. Tested without a roscore.
#pragma once

#include <geometry_msgs/Transform.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <tf2_ros/buffer.h>

#include <functional>
#include <map>
#include <string>
#include <utility>

#include "whereami/geometry/pose2.hpp"

namespace whereami::ros_conv {

/// Where `source` is in `target` (tf target <- source, planar) at `stamp`, or at the latest
/// time tf has when `stamp` is zero. False, with `error` naming the frames, when tf cannot.
bool lookupPose2(const tf2_ros::Buffer& tf, const std::string& target, const std::string& source,
                 const ros::Time& stamp, geometry::Pose2* pose, std::string* error);

/// As lookupPose2 at the latest time, for a node acting now: a transform stamped more than
/// `max_age` before `now` (e.g. ros::Time::now()) is refused as stale, the error saying how old
/// it is. A chain of static transforms only (stamp zero) is never stale.
bool lookupLatestPose2(const tf2_ros::Buffer& tf, const std::string& target,
                       const std::string& source, const ros::Time& now,
                       const ros::Duration& max_age, geometry::Pose2* pose, std::string* error);

/// odom <- base at a measurement's `stamp`, as a localiser places it; false, with a throttled
/// warning "<who>: no odometry <odom> <- <base> at the <what>'s time: ...", when tf has none.
bool baseInOdomAt(const tf2_ros::Buffer& tf, const std::string& odom_frame,
                  const std::string& base_frame, const ros::Time& stamp, const std::string& who,
                  const char* what, geometry::Pose2* base_in_odom);

/// The mounts of the sensors (tf base <- sensor frame): fixed, so each is looked up once, at
/// the first message's stamp, and kept until clear() (a time jump).
class MountCache {
 public:
  /// Called once per mount when it is first looked up (e.g. to warn about an odd mount).
  using OnNew = std::function<void(const std::string& frame, const geometry_msgs::Transform&)>;
  MountCache(const tf2_ros::Buffer& tf, std::string who, OnNew on_new = nullptr);

  /// base <- `frame`, from the cache or tf at `stamp`; false, with a throttled warning
  /// "<who>: no transform <base> <- <frame>: ...; <what> skipped", when tf has none.
  bool lookup(const std::string& base_frame, const std::string& frame, const ros::Time& stamp,
              const char* what, geometry_msgs::Transform* mount);
  void clear() { mounts_.clear(); }
  std::size_t size() const { return mounts_.size(); }

 private:
  const tf2_ros::Buffer& tf_;
  std::string who_;
  OnNew on_new_;
  std::map<std::pair<std::string, std::string>, geometry_msgs::Transform> mounts_;  // (base, frame)
};

/// Sim time going back by more than `threshold` (a restarted world, from the stamps of one
/// input stream) tells the node to reset what it holds from before: tf, mounts, odometry.
class TimeJumpDetector {
 public:
  enum class Step {
    kForward,     ///< at or after the latest stamp seen (or the first): it becomes the latest
    kBehind,      ///< behind the latest by at most the threshold: a late message, not a jump
    kJumpedBack,  ///< behind by more than the threshold: time jumped; it becomes the latest
  };
  explicit TimeJumpDetector(const ros::Duration& threshold = ros::Duration(1.0))
      : threshold_(threshold) {}

  Step observe(const ros::Time& stamp);
  /// The latest stamp seen (zero before the first).
  const ros::Time& latest() const { return latest_; }
  /// The latest stamp before the last jump back.
  const ros::Time& jumpedFrom() const { return jumped_from_; }

 private:
  ros::Duration threshold_;
  ros::Time latest_, jumped_from_;
};

/// A localiser's map->odom on tf: odom_in_map = base_in_map ∘ base_in_odom⁻¹ from its estimate
/// and the odometry at the same time, stamped stamp + transform_tolerance (as amcl: users may
/// look up map <- base up to then), and never twice at the same or an older stamp (tf2
/// refuses repeats with a warning).
class MapOdomBroadcaster {
 public:
  using Sink = std::function<void(const geometry_msgs::TransformStamped&)>;
  /// Sends on /tf through a tf2_ros::TransformBroadcaster (after ros::init).
  MapOdomBroadcaster();
  /// Sends to `sink` (tests).
  explicit MapOdomBroadcaster(Sink sink) : sink_(std::move(sink)) {}

  /// The transform to send from now on.
  void update(const geometry::Pose2& base_in_map, const geometry::Pose2& base_in_odom);
  bool haveTransform() const { return have_transform_; }
  const geometry::Pose2& odomInMap() const { return odom_in_map_; }

  /// Whether send() at `stamp` would send: a transform is held and stamp + tolerance is after
  /// the last stamp sent.
  bool due(const ros::Time& stamp, const ros::Duration& tolerance) const;
  /// map_frame <- odom_frame stamped stamp + tolerance, when due(); returns whether it was sent.
  bool send(const ros::Time& stamp, const ros::Duration& tolerance, const std::string& map_frame,
            const std::string& odom_frame);

  /// No transform until the next update (a new initial pose); the last stamp sent is kept.
  void invalidate() { have_transform_ = false; }
  /// Forget the transform and the last stamp sent (time jumped back).
  void reset();

 private:
  Sink sink_;
  geometry::Pose2 odom_in_map_;
  bool have_transform_ = false;
  ros::Time last_sent_;
};

}  // namespace whereami::ros_conv
