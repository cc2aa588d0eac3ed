// mcl: adaptive Monte Carlo localisation with ROS amcl's interface (docs/mcl.md).
// In: scan (through a tf message filter on the odom frame), initialpose, map (or the
// static_map service). Out: amcl_pose, particlecloud, ~status, tf map->odom. Services:
// global_localization, request_nomotion_update, set_map. Params: dynamic_reconfigure
// (cfg/MCL.cfg) plus initial_pose_*, initial_cov_*, use_map_topic, first_map_only, seed.
// The filter itself is whereami::mcl::Mcl; this file only moves data between it and ROS.
#include <dynamic_reconfigure/server.h>
#include <geometry_msgs/PoseArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <message_filters/subscriber.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/SetMap.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Empty.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>
#include <whereami/LocaliserStatus.h>
#include <whereami/MCLConfig.h>

#include <Eigen/Eigenvalues>
#include <boost/make_shared.hpp>
#include <boost/optional.hpp>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include "whereami/mcl/mcl.hpp"
#include "whereami/ros/conversions.hpp"
#include "whereami/ros/frames.hpp"
#include "whereami/ros/laser_scan.hpp"
#include "whereami/ros/localiser_io.hpp"
#include "whereami/sim/world.hpp"

namespace {

using whereami::geometry::Pose2;
namespace mcl = whereami::mcl;
namespace conv = whereami::ros_conv;
using TimeStep = conv::TimeJumpDetector::Step;

/// The filter's parameters from a dynamic_reconfigure config (the one place they are read).
mcl::MclParams toParams(const whereami::MCLConfig& c) {
  mcl::MclParams p;
  auto& f = p.filter;
  if (c.min_particles < 1) throw std::invalid_argument("min_particles must be >= 1");
  if (c.max_particles < 1) throw std::invalid_argument("max_particles must be >= 1");
  if (c.global_particles < 0) throw std::invalid_argument("global_particles must be >= 0");
  f.kld.min_particles = static_cast<std::size_t>(c.min_particles);
  f.kld.max_particles = static_cast<std::size_t>(c.max_particles);
  f.kld.epsilon = c.kld_err;
  f.kld.z = c.kld_z;
  f.kld.bins = {c.kld_bin_x, c.kld_bin_y, c.kld_bin_yaw};
  f.global_particles = static_cast<std::size_t>(c.global_particles);
  f.update_min_d = c.update_min_d;
  f.update_min_a = c.update_min_a;
  f.resample_interval = c.resample_interval;
  f.selective_resampling = c.selective_resampling;
  f.recovery_alpha_slow = c.recovery_alpha_slow;
  f.recovery_alpha_fast = c.recovery_alpha_fast;
  f.recovery_candidates = c.recovery_candidates;
  f.recovery_reset_threshold = c.recovery_reset_threshold;
  f.converged_min_weight = c.converged_min_weight;
  f.converged_max_xy_stddev = c.converged_max_xy_stddev;
  f.converged_max_yaw_stddev = c.converged_max_yaw_stddev;
  if (!mcl::parseOdomModelType(c.odom_model_type, &p.motion.type)) {
    throw std::invalid_argument("odom_model_type '" + c.odom_model_type +
                                "' is not diff, omni, diff-corrected or omni-corrected");
  }
  p.motion.alpha1 = c.odom_alpha1;
  p.motion.alpha2 = c.odom_alpha2;
  p.motion.alpha3 = c.odom_alpha3;
  p.motion.alpha4 = c.odom_alpha4;
  p.motion.alpha5 = c.odom_alpha5;
  if (!mcl::parseLaserModelType(c.laser_model_type, &p.laser.type)) {
    throw std::invalid_argument("laser_model_type '" + c.laser_model_type +
                                "' is not beam, likelihood_field or likelihood_field_prob");
  }
  p.laser.z_hit = c.laser_z_hit;
  p.laser.z_short = c.laser_z_short;
  p.laser.z_max = c.laser_z_max;
  p.laser.z_rand = c.laser_z_rand;
  p.laser.sigma_hit = c.laser_sigma_hit;
  p.laser.lambda_short = c.laser_lambda_short;
  p.laser.likelihood_max_dist = c.laser_likelihood_max_dist;
  p.laser.independent_beams = c.laser_independent_beams;
  p.laser.do_beamskip = c.do_beamskip;
  p.laser.beam_skip_distance = c.beam_skip_distance;
  p.laser.beam_skip_threshold = c.beam_skip_threshold;
  p.laser.beam_skip_error_threshold = c.beam_skip_error_threshold;
  if (c.laser_max_beams < 1) throw std::invalid_argument("laser_max_beams must be >= 1");
  if (!(c.transform_tolerance >= 0.0))
    throw std::invalid_argument("transform_tolerance must be >= 0");
  if (c.odom_frame_id.empty() || c.base_frame_id.empty() || c.global_frame_id.empty()) {
    throw std::invalid_argument("odom_frame_id, base_frame_id and global_frame_id must be set");
  }
  for (const std::string& clamped : mcl::limitParticleCounts(&f)) {
    ROS_WARN("mcl: %s", clamped.c_str());
  }
  mcl::validate(p);
  return p;
}

void warnIfNotLevel(const std::string& frame, const geometry_msgs::Transform& laser_in_base) {
  if (!conv::laserMountFrom(laser_in_base).level) {
    ROS_WARN("mcl: the laser '%s' is not level with the base; its beams are projected",
             frame.c_str());
  }
}

class MclNode {
 public:
  MclNode()
      : pnh_("~"),
        tf_listener_(tf_buffer_),
        mounts_(tf_buffer_, "mcl", warnIfNotLevel),
        reconfigure_(pnh_) {
    seed_ = static_cast<std::uint64_t>(pnh_.param("seed", 1));
    threads_ = pnh_.param("threads", 1);
    if (threads_ < 1 || threads_ > mcl::kMaxThreads) {
      fatal_ = "parameter error: ~threads " + std::to_string(threads_) + " must be in [1, " +
               std::to_string(mcl::kMaxThreads) + "]";
      return;
    }
    use_map_topic_ = pnh_.param("use_map_topic", true);
    first_map_only_ = pnh_.param("first_map_only", false);
    try {
      readInitialPose();
    } catch (const std::exception& e) {
      fatal_ = e.what();
      return;
    }
    reconfigure_.setCallback(
        [this](whereami::MCLConfig& c, uint32_t level) { onReconfigure(c, level); });
  }

  /// Empty when the node can run; otherwise the fatal configuration error.
  const std::string& fatal() const { return fatal_; }

  void start() {
    pose_pub_ = nh_.advertise<geometry_msgs::PoseWithCovarianceStamped>("amcl_pose", 2, true);
    cloud_pub_ = nh_.advertise<geometry_msgs::PoseArray>("particlecloud", 2, true);
    status_pub_ = pnh_.advertise<whereami::LocaliserStatus>("status", 10, true);
    scan_sub_.subscribe(nh_, "scan", 100);
    scan_filter_ = std::make_unique<tf2_ros::MessageFilter<sensor_msgs::LaserScan>>(
        scan_sub_, tf_buffer_, config_.odom_frame_id, 100, nh_);
    scan_filter_->registerCallback(
        [this](const sensor_msgs::LaserScan::ConstPtr& s) { onScan(s); });
    initial_pose_sub_ = nh_.subscribe("initialpose", 2, &MclNode::onInitialPose, this);
    global_srv_ = nh_.advertiseService("global_localization", &MclNode::onGlobalLocalization, this);
    nomotion_srv_ = nh_.advertiseService("request_nomotion_update", &MclNode::onNomotion, this);
    set_map_srv_ = nh_.advertiseService("set_map", &MclNode::onSetMap, this);
    map_source_ = std::make_unique<conv::MapSource>(
        nh_, "mcl", use_map_topic_, first_map_only_,
        [this](const nav_msgs::OccupancyGrid& m) { return applyMap(m); });
    ROS_INFO(
        "mcl: %s model, %s odometry, %zu-%zu particles, recovery alphas %.4g / %.4g, seed %lu, "
        "%d thread(s)",
        config_.laser_model_type.c_str(), config_.odom_model_type.c_str(),
        params_.filter.kld.min_particles, params_.filter.kld.max_particles,
        params_.filter.recovery_alpha_slow, params_.filter.recovery_alpha_fast,
        static_cast<unsigned long>(seed_), threads_);
  }

 private:
  // The initial pose: initial_pose_x|y|a (amcl), or the spawn pose of the world file in
  // ~initial_pose_world when that is set (the bring-up starts the filter where the world
  // spawns the robot). Throws on a world file that does not load.
  void readInitialPose() {
    initial_pose_.x = pnh_.param("initial_pose_x", 0.0);
    initial_pose_.y = pnh_.param("initial_pose_y", 0.0);
    initial_pose_.yaw = pnh_.param("initial_pose_a", 0.0);
    const std::string world = pnh_.param<std::string>("initial_pose_world", "");
    if (!world.empty()) initial_pose_ = whereami::sim::loadWorld(world).spawn;
    initial_cov_ = Eigen::Matrix3d::Zero();
    initial_cov_(0, 0) = pnh_.param("initial_cov_xx", 0.5 * 0.5);
    initial_cov_(1, 1) = pnh_.param("initial_cov_yy", 0.5 * 0.5);
    initial_cov_(2, 2) = pnh_.param("initial_cov_aa", (M_PI / 12.0) * (M_PI / 12.0));
  }

  void onReconfigure(whereami::MCLConfig& c, uint32_t level) {
    try {
      mcl::MclParams p = toParams(c);
      p.threads = threads_;
      if (!filter_) {
        filter_ = std::make_unique<mcl::Mcl>(p, seed_);
      } else {
        filter_->setParams(p);
        if (c.odom_frame_id != config_.odom_frame_id && scan_filter_) {
          scan_filter_->setTargetFrame(c.odom_frame_id);
        }
        ROS_INFO("mcl: parameters updated");
      }
      params_ = p;
      config_ = c;
    } catch (const std::invalid_argument& e) {
      if (!filter_) {
        fatal_ = std::string("parameter error: ") + e.what();
        return;
      }
      ROS_ERROR("mcl: rejected the new parameters (%s); keeping the old ones", e.what());
      c = config_;
    }
    (void)level;
  }

  bool applyMap(const nav_msgs::OccupancyGrid& msg) {
    try {
      filter_->setMap(conv::fromOccupancyGridMsg(msg));
    } catch (const std::exception& e) {
      ROS_ERROR("mcl: map rejected: %s (%u x %u cells); waiting for another", e.what(),
                msg.info.width, msg.info.height);
      return false;
    }
    if (!msg.header.frame_id.empty() && msg.header.frame_id != config_.global_frame_id) {
      ROS_WARN("mcl: the map's frame '%s' is not global_frame_id '%s'", msg.header.frame_id.c_str(),
               config_.global_frame_id.c_str());
    }
    have_map_ = true;
    ROS_INFO("mcl: map %u x %u at %.3f m, %zu free cells", msg.info.width, msg.info.height,
             msg.info.resolution, filter_->map().freeCellCount());
    // As amcl: a new map restarts the filter at the initial pose (a pending initialpose wins).
    if (pending_initial_pose_) {
      const auto pending = *pending_initial_pose_;
      pending_initial_pose_.reset();
      onInitialPose(boost::make_shared<geometry_msgs::PoseWithCovarianceStamped>(pending));
    } else {
      std::string why;
      if (!filter_->initialise(initial_pose_, initial_cov_, &why)) {
        ROS_ERROR("mcl: initial pose (%.2f, %.2f, %.2f) rejected: %s; localising globally",
                  initial_pose_.x, initial_pose_.y, initial_pose_.yaw, why.c_str());
        filter_->globalLocalisation();
      }
      filter_->resetOdometry();
    }
    map_odom_.invalidate();
    publishCloud(ros::Time::now());
    return true;
  }

  void onInitialPose(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& msg) {
    if (msg->header.frame_id.empty()) {
      ROS_WARN_ONCE("mcl: initialpose has no frame_id; taking it to be '%s'",
                    config_.global_frame_id.c_str());
    } else if (msg->header.frame_id != config_.global_frame_id) {
      ROS_WARN("mcl: ignoring initialpose in frame '%s' (expected '%s')",
               msg->header.frame_id.c_str(), config_.global_frame_id.c_str());
      return;
    }
    if (!have_map_) {
      pending_initial_pose_ = *msg;
      ROS_INFO("mcl: initial pose held until a map arrives");
      return;
    }
    const Pose2 pose =
        conv::carryForward(tf_buffer_, conv::fromPoseMsg(msg->pose.pose), msg->header.stamp,
                           config_.base_frame_id, config_.odom_frame_id);
    const Eigen::Matrix3d cov = conv::fromCovarianceMsg(msg->pose.covariance);
    std::string why;
    if (!filter_->initialise(pose, cov, &why)) {
      ROS_ERROR("mcl: initialpose (%.2f, %.2f, %.2f) rejected: %s", pose.x, pose.y, pose.yaw,
                why.c_str());
      return;
    }
    // The pose is where the robot is now (carried forward): the next odometry pose is the
    // reference, or the motion since the last update would be applied on top (as amcl).
    filter_->resetOdometry();
    ROS_INFO("mcl: initialised at (%.2f, %.2f, %.2f)", pose.x, pose.y, pose.yaw);
    map_odom_.invalidate();
    publishCloud(ros::Time::now());
  }

  bool onGlobalLocalization(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    if (!have_map_) {
      ROS_WARN("mcl: global_localization needs a map first");
      return false;
    }
    filter_->globalLocalisation();
    ROS_INFO("mcl: global localisation with %zu particles", filter_->particles().size());
    map_odom_.invalidate();
    publishCloud(ros::Time::now());
    return true;
  }

  bool onNomotion(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    force_update_ = true;
    return true;
  }

  bool onSetMap(nav_msgs::SetMap::Request& req, nav_msgs::SetMap::Response& res) {
    res.success = applyMap(req.map);
    if (res.success) {
      onInitialPose(boost::make_shared<geometry_msgs::PoseWithCovarianceStamped>(req.initial_pose));
    }
    return true;
  }

  void onScan(const sensor_msgs::LaserScan::ConstPtr& scan) {
    const ros::Time stamp = scan->header.stamp;
    const TimeStep step = scan_time_.observe(stamp);
    if (step == TimeStep::kJumpedBack) {
      ROS_WARN("mcl: time jumped back (%.3f s -> %.3f s); odometry reference and tf cache reset",
               scan_time_.jumpedFrom().toSec(), stamp.toSec());
      tf_buffer_.clear();
      mounts_.clear();
      filter_->resetOdometry();
      map_odom_.reset();
    } else if (step == TimeStep::kBehind) {
      // A scan the tf filter released late, behind one already used (it happens at start-up,
      // when tf comes after the scans): not a time jump, just too old to use.
      ROS_DEBUG_THROTTLE(10.0, "mcl: scan %.3f s behind the last one skipped",
                         (scan_time_.latest() - stamp).toSec());
      return;
    }
    const std::string bad = conv::checkScan(*scan);
    if (!bad.empty()) {
      ++skipped_scans_;
      ROS_WARN_THROTTLE(10.0, "mcl: unusable scan from '%s': %s", scan->header.frame_id.c_str(),
                        bad.c_str());
      return;
    }
    if (!have_map_ || !filter_->initialised()) {
      ROS_WARN_THROTTLE(10.0, "mcl: no map yet; scans ignored");
      return;
    }
    geometry_msgs::Transform laser_in_base;
    Pose2 base_in_odom;
    if (!mounts_.lookup(config_.base_frame_id, scan->header.frame_id, stamp, "scan",
                        &laser_in_base) ||
        !conv::baseInOdomAt(tf_buffer_, config_.odom_frame_id, config_.base_frame_id, stamp, "mcl",
                            "scan", &base_in_odom)) {
      ++skipped_scans_;
      return;
    }
    const conv::LaserMount mount = conv::laserMountFrom(laser_in_base);
    std::size_t dropped = 0;
    const auto limits = conv::scanLimits(*scan, config_.laser_min_range, config_.laser_max_range,
                                         config_.laser_max_beams);
    const mcl::PlanarScan planar = conv::planarScanFrom(*scan, mount, limits, &dropped);
    if (dropped > 0) {
      ROS_WARN_THROTTLE(30.0, "mcl: %zu of the scan's beams are NaN or below range_min (skipped)",
                        dropped);
    }
    const ros::WallTime t0 = ros::WallTime::now();
    const mcl::UpdateResult r = filter_->update(base_in_odom, planar, force_update_);
    const double took = (ros::WallTime::now() - t0).toSec();
    if (force_update_ && !r.updated) {
      ROS_WARN_THROTTLE(10.0, "mcl: no-motion update skipped: the scan has no usable beam");
    }
    if (r.updated) {
      force_update_ = false;
      ++updates_;
      update_time_ = took;
      last_injected_ = r.injected;
      map_odom_.update(filter_->estimate().pose, base_in_odom);
      publishPose(stamp);
      publishCloud(stamp);
      publishStatus(stamp);
    }
    if (config_.tf_broadcast) {
      map_odom_.send(stamp, ros::Duration(config_.transform_tolerance), config_.global_frame_id,
                     config_.odom_frame_id);
    }
    savePose(stamp, base_in_odom);
  }

  void publishPose(const ros::Time& stamp) {
    const auto& e = filter_->estimate();
    geometry_msgs::PoseWithCovarianceStamped m;
    m.header.stamp = stamp;
    m.header.frame_id = config_.global_frame_id;
    m.pose.pose = conv::toPoseMsg(e.pose);
    m.pose.covariance = conv::toCovarianceMsg(e.covariance);
    pose_pub_.publish(m);
  }

  void publishCloud(const ros::Time& stamp) {
    if (cloud_pub_.getNumSubscribers() == 0) return;
    const auto& set = filter_->particles();
    geometry_msgs::PoseArray m;
    m.header.stamp = stamp;
    m.header.frame_id = config_.global_frame_id;
    m.poses.resize(set.size());
    for (std::size_t i = 0; i < set.size(); ++i) m.poses[i] = conv::toPoseMsg(set.pose(i));
    cloud_pub_.publish(m);
  }

  void publishStatus(const ros::Time& stamp) {
    const auto& e = filter_->estimate();
    whereami::LocaliserStatus s;
    s.header.stamp = stamp;
    s.header.frame_id = config_.global_frame_id;
    s.localiser = "mcl";
    s.converged = e.converged;
    s.state = !e.valid ? "uninitialised" : e.converged ? "converged" : "converging";
    s.pose.x = e.pose.x;
    s.pose.y = e.pose.y;
    s.pose.theta = e.pose.yaw;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> xy(e.covariance.topLeftCorner<2, 2>());
    s.position_stddev = std::sqrt(std::max(0.0, xy.eigenvalues().maxCoeff()));
    s.yaw_stddev = std::sqrt(std::max(0.0, e.covariance(2, 2)));
    s.particles = static_cast<uint32_t>(filter_->particles().size());
    s.clusters = static_cast<uint32_t>(e.clusters);
    s.best_weight = e.weight;
    s.injected = static_cast<uint32_t>(last_injected_);
    s.w_slow = filter_->wSlow();
    s.w_fast = filter_->wFast();
    s.updates = updates_;
    s.skipped_scans = skipped_scans_;
    s.update_time = update_time_;
    status_pub_.publish(s);
  }

  /// Store where the robot is now, (map <- odom) * (odom <- base) at this scan, as amcl does:
  /// the last filter update's estimate lags by up to update_min_d / update_min_a.
  void savePose(const ros::Time& stamp, const Pose2& base_in_odom) {
    if (config_.save_pose_rate <= 0.0 || !map_odom_.haveTransform() || !filter_->estimate().valid)
      return;
    if (!last_save_.isZero() && (stamp - last_save_).toSec() < 1.0 / config_.save_pose_rate &&
        stamp >= last_save_) {
      return;
    }
    last_save_ = stamp;
    const auto& e = filter_->estimate();
    const Pose2 now = map_odom_.odomInMap().compose(base_in_odom);
    initial_pose_ = now;
    initial_cov_ = Eigen::Matrix3d::Zero();
    for (int i = 0; i < 3; ++i) initial_cov_(i, i) = e.covariance(i, i);
    pnh_.setParam("initial_pose_world", "");  // a restart resumes from the saved pose
    pnh_.setParam("initial_pose_x", now.x);
    pnh_.setParam("initial_pose_y", now.y);
    pnh_.setParam("initial_pose_a", now.yaw);
    pnh_.setParam("initial_cov_xx", e.covariance(0, 0));
    pnh_.setParam("initial_cov_yy", e.covariance(1, 1));
    pnh_.setParam("initial_cov_aa", e.covariance(2, 2));
  }

  ros::NodeHandle nh_, pnh_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  conv::MapOdomBroadcaster map_odom_;
  conv::MountCache mounts_;
  dynamic_reconfigure::Server<whereami::MCLConfig> reconfigure_;
  whereami::MCLConfig config_;
  mcl::MclParams params_;
  std::unique_ptr<mcl::Mcl> filter_;
  std::string fatal_;
  std::uint64_t seed_ = 1;
  int threads_ = 1;  ///< ~threads: scoring threads (read at start)
  bool use_map_topic_ = false, first_map_only_ = false;
  bool have_map_ = false, force_update_ = false;
  Pose2 initial_pose_;
  Eigen::Matrix3d initial_cov_ = Eigen::Matrix3d::Zero();
  boost::optional<geometry_msgs::PoseWithCovarianceStamped> pending_initial_pose_;
  conv::TimeJumpDetector scan_time_;
  ros::Time last_save_;
  uint32_t updates_ = 0, skipped_scans_ = 0;
  std::size_t last_injected_ = 0;
  double update_time_ = 0.0;

  message_filters::Subscriber<sensor_msgs::LaserScan> scan_sub_;
  std::unique_ptr<tf2_ros::MessageFilter<sensor_msgs::LaserScan>> scan_filter_;
  ros::Subscriber initial_pose_sub_;
  std::unique_ptr<conv::MapSource> map_source_;
  ros::Publisher pose_pub_, cloud_pub_, status_pub_;
  ros::ServiceServer global_srv_, nomotion_srv_, set_map_srv_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "mcl");
  MclNode node;
  if (!node.fatal().empty()) {
    std::cerr << "mcl: error: " << ros::this_node::getName() << ": " << node.fatal() << std::endl;
    return 1;
  }
  node.start();
  ros::spin();
  return 0;
}
