// ekf: EKF localisation with its own measurements (docs/ekf.md): wheel odometry predicts, the
// laser registered against the map and the camera's coloured landmarks correct.
// In: odom, scan (through a tf message filter on the odom frame), map (or static_map),
// initialpose, camera/image_raw + camera/camera_info. Out: ekf_pose, ~status, tf map->odom
// when ~publish_tf. Params: config/ekf.yaml (the table in whereami/ekf/ekf_params.hpp).
// The filter is whereami::ekf::EkfLocaliser; this file only moves data between it and ROS.
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <message_filters/subscriber.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>
#include <whereami/LocaliserStatus.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "whereami/ekf/ekf_localiser.hpp"
#include "whereami/ekf/ekf_params.hpp"
#include "whereami/ros/conversions.hpp"
#include "whereami/ros/frames.hpp"
#include "whereami/ros/laser_scan.hpp"
#include "whereami/ros/localiser_io.hpp"
#include "whereami/ros/param_table.hpp"
#include "whereami/sim/world.hpp"

namespace {

using whereami::geometry::Pose2;
namespace ekf = whereami::ekf;
namespace conv = whereami::ros_conv;
using TimeStep = conv::TimeJumpDetector::Step;

bool finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

class EkfNode {
 public:
  EkfNode() : pnh_("~"), tf_listener_(tf_buffer_), mounts_(tf_buffer_, "ekf") {
    try {
      conv::readParamTable(pnh_, ekf::paramTable(&params_));
      ekf::validate(params_);
      localiser_ = std::make_unique<ekf::EkfLocaliser>(params_.localiser);
      std::optional<whereami::sim::World> world;
      if (!params_.world.empty()) {
        world = whereami::sim::loadWorld(params_.world);
        setLandmarks(*world, params_.world);
      }
      if (!params_.initial_pose_world.empty()) {
        // The bring-up names the same file for both: read it once.
        const Pose2 spawn = world && params_.initial_pose_world == params_.world
                                ? world->spawn
                                : whereami::sim::loadWorld(params_.initial_pose_world).spawn;
        params_.initial_pose_x = spawn.x;
        params_.initial_pose_y = spawn.y;
        params_.initial_pose_a = spawn.yaw;
      }
    } catch (const std::exception& e) {
      fatal_ = e.what();
      return;
    }
    for (const auto& n : conv::unknownParams(pnh_, ekf::paramTable(&params_))) {
      ROS_WARN("ekf: unknown parameter %s (ignored; see config/ekf.yaml)", n.c_str());
    }
  }

  const std::string& fatal() const { return fatal_; }

  void start() {
    pose_pub_ = nh_.advertise<geometry_msgs::PoseWithCovarianceStamped>("ekf_pose", 2, true);
    status_pub_ = pnh_.advertise<whereami::LocaliserStatus>("status", 10, true);
    odom_sub_ = nh_.subscribe("odom", 50, &EkfNode::onOdom, this);
    scan_sub_.subscribe(nh_, "scan", 20);
    scan_filter_ = std::make_unique<tf2_ros::MessageFilter<sensor_msgs::LaserScan>>(
        scan_sub_, tf_buffer_, params_.odom_frame_id, 20, nh_);
    scan_filter_->registerCallback(
        [this](const sensor_msgs::LaserScan::ConstPtr& s) { onScan(s); });
    image_sub_ = nh_.subscribe("camera/image_raw", 2, &EkfNode::onImage, this);
    info_sub_ = nh_.subscribe("camera/camera_info", 2, &EkfNode::onCameraInfo, this);
    initial_pose_sub_ = nh_.subscribe("initialpose", 2, &EkfNode::onInitialPose, this);
    map_source_ = std::make_unique<conv::MapSource>(
        nh_, "ekf", params_.use_map_topic, params_.first_map_only,
        [this](const nav_msgs::OccupancyGrid& m) { return applyMap(m); });
    ROS_INFO("ekf: laser %s, landmarks %s (%zu known), publish_tf %s",
             params_.localiser.use_laser ? "on" : "off",
             params_.localiser.use_landmarks ? "on" : "off", localiser_->landmarks().size(),
             params_.publish_tf ? "true" : "false");
  }

 private:
  void setLandmarks(const whereami::sim::World& world, const std::string& path) {
    try {
      localiser_->setLandmarks(ekf::landmarksFromWorld(world, params_.localiser.detector));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(path + ": " + e.what());
    }
  }

  // --- map and initial pose ----------------------------------------------------------------
  bool applyMap(const nav_msgs::OccupancyGrid& msg) {
    const bool first = !localiser_->hasMap();
    try {
      localiser_->setMap(conv::fromOccupancyGridMsg(msg));
    } catch (const std::exception& e) {
      ROS_ERROR("ekf: map rejected: %s (%u x %u cells); waiting for another", e.what(),
                msg.info.width, msg.info.height);
      return false;
    }
    ROS_INFO("ekf: map %u x %u at %.3f m", msg.info.width, msg.info.height, msg.info.resolution);
    if (!first) return true;
    if (pending_initial_pose_) {
      const auto pending = *pending_initial_pose_;
      pending_initial_pose_.reset();
      initialiseFrom(pending);
      return true;
    }
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    cov.diagonal() << params_.initial_cov_xx, params_.initial_cov_yy, params_.initial_cov_aa;
    const Pose2 pose{params_.initial_pose_x, params_.initial_pose_y, params_.initial_pose_a};
    std::string why;
    if (!localiser_->initialise(pose, cov, &why)) {
      ROS_ERROR("ekf: initial pose (%.2f, %.2f, %.2f) rejected: %s; waiting for initialpose",
                pose.x, pose.y, pose.yaw, why.c_str());
    }
    return true;
  }

  void onInitialPose(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& msg) {
    if (!msg->header.frame_id.empty() && msg->header.frame_id != params_.global_frame_id) {
      ROS_WARN("ekf: ignoring initialpose in frame '%s' (expected '%s')",
               msg->header.frame_id.c_str(), params_.global_frame_id.c_str());
      return;
    }
    if (!localiser_->hasMap()) {
      pending_initial_pose_ = *msg;
      ROS_INFO("ekf: initial pose held until a map arrives");
      return;
    }
    initialiseFrom(*msg);
  }

  void initialiseFrom(const geometry_msgs::PoseWithCovarianceStamped& msg) {
    const Pose2 pose =
        conv::carryForward(tf_buffer_, conv::fromPoseMsg(msg.pose.pose), msg.header.stamp,
                           params_.base_frame_id, params_.odom_frame_id);
    std::string why;
    if (!localiser_->initialise(pose, conv::fromCovarianceMsg(msg.pose.covariance), &why)) {
      ROS_ERROR("ekf: initialpose (%.2f, %.2f, %.2f) rejected: %s", pose.x, pose.y, pose.yaw,
                why.c_str());
      return;
    }
    localiser_->resetOdometry();
    map_odom_.invalidate();
    ROS_INFO("ekf: initialised at (%.2f, %.2f, %.2f)", pose.x, pose.y, pose.yaw);
  }

  // --- inputs ------------------------------------------------------------------------------
  /// Time jumped back (a world reset), seen on the odometry stream: forget the odometry
  /// reference, tf and the monitor's history.
  void checkTime(const ros::Time& stamp) {
    if (odom_time_.observe(stamp) != TimeStep::kJumpedBack) return;
    ROS_WARN("ekf: time jumped back (%.3f s -> %.3f s); odometry reference and tf cache reset",
             odom_time_.jumpedFrom().toSec(), stamp.toSec());
    tf_buffer_.clear();
    mounts_.clear();
    localiser_->resetOdometry();
    map_odom_.reset();
    last_odom_stamp_ = ros::Time();
    last_scan_.reset();
  }

  /// A scan or image more than a second behind the odometry is dropped (not a time jump: a
  /// late sensor must not reset the filter).
  bool stale(const ros::Time& stamp, const char* what) {
    const ros::Time& latest = odom_time_.latest();
    if (latest.isZero() || (latest - stamp).toSec() <= 1.0) return false;
    ROS_WARN_THROTTLE(10.0, "ekf: %s %.2f s behind the odometry dropped", what,
                      (latest - stamp).toSec());
    return true;
  }

  bool baseInOdom(const ros::Time& stamp, Pose2* pose, const char* what) {
    return conv::baseInOdomAt(tf_buffer_, params_.odom_frame_id, params_.base_frame_id, stamp,
                              "ekf", what, pose);
  }

  void onOdom(const nav_msgs::Odometry::ConstPtr& msg) {
    checkTime(msg->header.stamp);
    if (!localiser_->initialised()) return;
    // Predict with the same odometry the scans and images are placed by: the message's pose
    // when it is odom_frame_id <- base_frame_id, else tf's at its stamp.
    Pose2 base_in_odom;
    if (msg->header.frame_id == params_.odom_frame_id &&
        msg->child_frame_id == params_.base_frame_id) {
      base_in_odom = conv::fromPoseMsg(msg->pose.pose);
    } else {
      ROS_WARN_ONCE("ekf: odom is %s <- %s, not %s <- %s; predicting from tf instead",
                    msg->header.frame_id.c_str(), msg->child_frame_id.c_str(),
                    params_.odom_frame_id.c_str(), params_.base_frame_id.c_str());
      if (!baseInOdom(msg->header.stamp, &base_in_odom, "odometry message")) return;
    }
    if (!finite(base_in_odom)) {
      ROS_WARN_THROTTLE(10.0, "ekf: odometry with a non-finite pose ignored");
      return;
    }
    if (!localiser_->predict(base_in_odom, msg->header.stamp.toSec())) return;
    localiser_->tick(msg->header.stamp.toSec());
    publish(msg->header.stamp, base_in_odom, false, true);
  }

  void onScan(const sensor_msgs::LaserScan::ConstPtr& scan) {
    const ros::Time stamp = scan->header.stamp;
    if (stale(stamp, "scan")) return;
    const std::string bad = conv::checkScan(*scan);
    if (!bad.empty()) {
      ++skipped_scans_;
      ROS_WARN_THROTTLE(10.0, "ekf: unusable scan from '%s': %s", scan->header.frame_id.c_str(),
                        bad.c_str());
      return;
    }
    if (!localiser_->hasMap() || !localiser_->initialised()) {
      ROS_WARN_THROTTLE(10.0, "ekf: no map or initial pose yet; scans ignored");
      return;
    }
    geometry_msgs::Transform mount_tf;
    Pose2 base_in_odom;
    if (!mounts_.lookup(params_.base_frame_id, scan->header.frame_id, stamp, "scan", &mount_tf) ||
        !baseInOdom(stamp, &base_in_odom, "scan")) {
      ++skipped_scans_;
      return;
    }
    const conv::LaserMount mount = conv::laserMountFrom(mount_tf);
    // An upside-down laser sweeps the other way round: mirror its angles.
    ekf::LaserRanges laser;
    laser.ranges = &scan->ranges;
    laser.angle_min = mount.flipped ? -scan->angle_min : scan->angle_min;
    laser.angle_increment = mount.flipped ? -scan->angle_increment : scan->angle_increment;
    const auto limits =
        conv::scanLimits(*scan, params_.laser_min_range, params_.laser_max_range, 0);
    laser.range_min = limits.range_min;
    laser.range_max = limits.range_max;
    laser.laser_in_base = Pose2{mount.x, mount.y, mount.yaw};
    if (!(laser.range_min < laser.range_max)) {
      ++skipped_scans_;
      ROS_WARN_THROTTLE(10.0, "ekf: no range is usable (min %.2f m >= max %.2f m); scan skipped",
                        laser.range_min, laser.range_max);
      return;
    }
    last_scan_ = scan;
    last_laser_ = laser;
    last_scan_base_in_odom_ = base_in_odom;
    std::size_t dropped = 0;
    const auto points =
        ekf::scanToPoints(scan->ranges, laser.angle_min, laser.angle_increment, laser.range_min,
                          laser.range_max, laser.laser_in_base, &dropped);
    const ros::WallTime t0 = ros::WallTime::now();
    const ekf::LaserUpdate u =
        localiser_->updateLaser(base_in_odom, stamp.toSec(), points,
                                Eigen::Vector2d(laser.laser_in_base.x, laser.laser_in_base.y));
    if (u.attempted) {
      update_time_ = (ros::WallTime::now() - t0).toSec();
      ++updates_;
      if (!u.match.converged) {
        ++skipped_scans_;  // counted, never applied
        ROS_WARN_THROTTLE(10.0, "ekf: scan registration failed (%s: %s); update skipped",
                          ekf::toString(u.match.status), u.match.reason.c_str());
      }
    }
    publish(stamp, base_in_odom, true);
  }

  void onCameraInfo(const sensor_msgs::CameraInfo::ConstPtr& info) {
    if (info->K[0] <= 0.0 || info->K[4] <= 0.0) {
      ROS_WARN_THROTTLE(10.0, "ekf: camera_info with a non-positive focal length ignored");
      return;
    }
    intrinsics_ = ekf::PinholeIntrinsics{info->K[0], info->K[4], info->K[2], info->K[5]};
  }

  void onImage(const sensor_msgs::Image::ConstPtr& img) {
    const ros::Time stamp = img->header.stamp;
    if (stale(stamp, "image")) return;
    if (!params_.localiser.use_landmarks || !localiser_->initialised()) return;
    if (localiser_->landmarks().empty()) {
      ROS_WARN_ONCE("ekf: images arrive but no landmarks are known (set ~world); ignored");
      return;
    }
    if (!intrinsics_) {
      ROS_WARN_THROTTLE(10.0, "ekf: no camera_info yet; images ignored");
      return;
    }
    std::string error;
    if (!ekf::toRgb8(img->encoding, img->data.data(), img->data.size(),
                     static_cast<int>(img->width), static_cast<int>(img->height), img->step, &rgb_,
                     &error)) {
      ++skipped_images_;
      ROS_WARN_THROTTLE(10.0, "ekf: camera image rejected: %s", error.c_str());
      return;
    }
    geometry_msgs::Transform mount_tf;
    Pose2 base_in_odom;
    if (!mounts_.lookup(params_.base_frame_id, img->header.frame_id, stamp, "image", &mount_tf) ||
        !baseInOdom(stamp, &base_in_odom, "image")) {
      ++skipped_images_;
      return;
    }
    // The image's frame is an optical frame (z forward, REP 103): the camera looks along its
    // z axis; its bearing 0 is that axis's heading in the base frame.
    tf2::Quaternion q(mount_tf.rotation.x, mount_tf.rotation.y, mount_tf.rotation.z,
                      mount_tf.rotation.w);
    q.normalize();
    const tf2::Vector3 z_axis = tf2::Matrix3x3(q).getColumn(2);
    if (std::fabs(z_axis.z()) > std::sin(2.0 * M_PI / 180.0)) {
      ++skipped_images_;
      ROS_WARN_THROTTLE(10.0,
                        "ekf: the image's frame '%s' does not look level along its z axis (an "
                        "optical frame, z forward, is expected); image skipped",
                        img->header.frame_id.c_str());
      return;
    }
    const Pose2 camera_in_base{mount_tf.translation.x, mount_tf.translation.y,
                               std::atan2(z_axis.y(), z_axis.x())};
    std::vector<ekf::LandmarkDetection> detections;
    try {
      detections = ekf::detectLandmarks(
          rgb_.data(), static_cast<int>(img->width), static_cast<int>(img->height), img->width * 3u,
          *intrinsics_, localiser_->landmarks(), params_.localiser.detector);
    } catch (const std::invalid_argument& e) {
      ++skipped_images_;
      ROS_WARN_THROTTLE(10.0, "ekf: landmark detection failed: %s", e.what());
      return;
    }
    std::optional<ekf::LaserRanges> laser;
    // The laser's range along each landmark's bearing, from a scan close enough in time.
    if (last_scan_ && std::fabs((last_scan_->header.stamp - stamp).toSec()) < 0.15) {
      laser = last_laser_;
      // The robot moved between the scan and the image: place the camera where it was then.
      laser->image_base_in_scan_base = last_scan_base_in_odom_.inverse().compose(base_in_odom);
    }
    const auto updates =
        localiser_->updateLandmarks(base_in_odom, stamp.toSec(), detections, camera_in_base, laser);
    if (!updates.empty()) publish(stamp, base_in_odom, true);
  }

  // --- outputs -----------------------------------------------------------------------------
  void publish(const ros::Time& stamp, const Pose2& base_in_odom, bool measured,
               bool from_odom = false) {
    const Pose2 pose = localiser_->pose();
    const Eigen::Matrix3d cov = localiser_->covariance();
    if (!finite(pose) || !cov.allFinite()) {
      ROS_ERROR_THROTTLE(10.0, "ekf: the estimate is not finite; nothing published");
      return;
    }
    map_odom_.update(pose, base_in_odom);
    geometry_msgs::PoseWithCovarianceStamped m;
    m.header.stamp = stamp;
    m.header.frame_id = params_.global_frame_id;
    m.pose.pose = conv::toPoseMsg(pose);
    m.pose.covariance = conv::toCovarianceMsg(cov);
    pose_pub_.publish(m);
    if (measured) publishStatus(stamp, pose, cov);
    // map->odom goes out with the odometry (the inputs' stamps interleave, and tf refuses a
    // second transform at a stamp it already has); from the measurements only while no
    // odometry message comes (a robot publishing odom on tf alone).
    // (In seconds: ros::Time arithmetic below zero throws.)
    const bool odom_flowing =
        !last_odom_stamp_.isZero() && std::fabs((stamp - last_odom_stamp_).toSec()) < 0.5;
    if (from_odom) last_odom_stamp_ = stamp;
    if (params_.publish_tf && (from_odom || !odom_flowing)) {
      map_odom_.send(stamp, ros::Duration(params_.transform_tolerance), params_.global_frame_id,
                     params_.odom_frame_id);
    }
  }

  void publishStatus(const ros::Time& stamp, const Pose2& pose, const Eigen::Matrix3d& cov) {
    whereami::LocaliserStatus s;
    s.header.stamp = stamp;
    s.header.frame_id = params_.global_frame_id;
    s.localiser = "ekf";
    s.converged = localiser_->tracking();
    s.state = ekf::toString(localiser_->health().state());
    s.pose.x = pose.x;
    s.pose.y = pose.y;
    s.pose.theta = pose.yaw;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> xy(cov.topLeftCorner<2, 2>());
    s.position_stddev = std::sqrt(std::max(0.0, xy.eigenvalues().maxCoeff()));
    s.yaw_stddev = std::sqrt(std::max(0.0, cov(2, 2)));
    const double nis = localiser_->lastNis();
    s.nis = std::isfinite(nis) ? nis : 0.0;
    s.updates = updates_;
    s.skipped_scans = skipped_scans_;
    s.update_time = update_time_;
    status_pub_.publish(s);
  }

  ros::NodeHandle nh_, pnh_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  conv::MapOdomBroadcaster map_odom_;
  conv::MountCache mounts_;
  ekf::EkfNodeParams params_;
  std::unique_ptr<ekf::EkfLocaliser> localiser_;
  std::string fatal_;
  std::optional<geometry_msgs::PoseWithCovarianceStamped> pending_initial_pose_;
  std::optional<ekf::PinholeIntrinsics> intrinsics_;
  sensor_msgs::LaserScan::ConstPtr last_scan_;
  ekf::LaserRanges last_laser_;
  Pose2 last_scan_base_in_odom_;
  std::vector<uint8_t> rgb_;
  conv::TimeJumpDetector odom_time_;
  ros::Time last_odom_stamp_;
  uint32_t updates_ = 0, skipped_scans_ = 0, skipped_images_ = 0;
  double update_time_ = 0.0;

  message_filters::Subscriber<sensor_msgs::LaserScan> scan_sub_;
  std::unique_ptr<tf2_ros::MessageFilter<sensor_msgs::LaserScan>> scan_filter_;
  ros::Subscriber odom_sub_, image_sub_, info_sub_, initial_pose_sub_;
  std::unique_ptr<conv::MapSource> map_source_;
  ros::Publisher pose_pub_, status_pub_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "ekf");
  EkfNode node;
  if (!node.fatal().empty()) {
    std::cerr << "ekf: error: " << ros::this_node::getName() << ": " << node.fatal() << std::endl;
    return 1;
  }
  node.start();
  ros::spin();
  return 0;
}
