// world: the simulator node (Gazebo's place in the paper's experiment).
// Reads the robot from `robot_description` and the world from `~world`, steps the ROS-free
// Simulator at a fixed physics rate and publishes /clock, odom (+ tf odom -> base), scan,
// camera, joint_states, ground_truth and contacts, paced to `~real_time_factor`.
// Topics, services and parameters: docs/world.md.
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Empty.h>
#include <tf2_ros/transform_broadcaster.h>
#include <whereami/Contacts.h>
#include <whereami/Teleport.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "whereami/ros/conversions.hpp"
#include "whereami/sim/camera_renderer.hpp"
#include "whereami/sim/simulator.hpp"
#include "whereami/sim/world.hpp"
#include "whereami/util/time_scale.hpp"

namespace {

using whereami::geometry::Pose2;
namespace sim = whereami::sim;
namespace conv = whereami::ros_conv;

struct Script {
  struct Segment {
    double duration, v, w;
  };
  std::vector<Segment> segments;
  /// The command at `t` seconds after the start, or none once the script is over.
  std::optional<std::pair<double, double>> at(double t) const {
    for (const auto& s : segments) {
      if (t < s.duration) return std::make_pair(s.v, s.w);
      t -= s.duration;
    }
    return std::nullopt;
  }
};

class WorldNode {
 public:
  WorldNode() : pnh_("~") {}

  /// Reads everything; on bad input prints one line and returns false.
  bool init() {
    std::string urdf, key;
    // Like robot_state_publisher, look for robot_description up the namespace tree.
    if (!nh_.searchParam("robot_description", key) || !nh_.getParam(key, urdf)) {
      return fail("robot_description", "parameter not set (load the robot's URDF into it)");
    }
    // The file the launch loaded robot_description from, to name it in errors.
    const std::string urdf_file = pnh_.param<std::string>("robot_description_file", "");
    const std::string urdf_source =
        urdf_file.empty() ? std::string("robot_description") : urdf_file + " (robot_description)";
    std::string world_path;
    if (!pnh_.getParam("world", world_path)) return fail("~world", "parameter not set");

    sim::RobotModelNames names;
    pnh_.param("base_frame", names.base_frame, names.base_frame);
    pnh_.param("left_wheel_joint", names.left_wheel_joint, names.left_wheel_joint);
    pnh_.param("right_wheel_joint", names.right_wheel_joint, names.right_wheel_joint);
    pnh_.param("laser_frame", names.laser_frame, names.laser_frame);
    pnh_.param("camera_frame", names.camera_frame, names.camera_frame);
    pnh_.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh_.param<std::string>("map_frame", map_frame_, "map");

    sim::RobotModel robot;
    sim::World world;
    try {
      robot = sim::parseRobotModel(urdf, urdf_source, names);
      world = sim::loadWorld(world_path);
    } catch (const std::exception& e) {
      std::cerr << "world: error: " << e.what() << std::endl;
      return false;
    }

    sim::SimulatorParams p;
    p.seed = static_cast<std::uint64_t>(pnh_.param("seed", 1));
    p.physics_rate = pnh_.param("physics_rate", p.physics_rate);
    p.odom_rate = pnh_.param("odom_rate", p.odom_rate);
    p.cmd_timeout = pnh_.param("cmd_timeout", p.cmd_timeout);
    p.max_wheel_accel = pnh_.param("max_wheel_accel", p.max_wheel_accel);
    p.laser.beams = pnh_.param("laser/beams", p.laser.beams);
    p.laser.angle_min = pnh_.param("laser/angle_min", p.laser.angle_min);
    p.laser.angle_max = pnh_.param("laser/angle_max", p.laser.angle_max);
    p.laser.range_min = pnh_.param("laser/range_min", p.laser.range_min);
    p.laser.range_max = pnh_.param("laser/range_max", p.laser.range_max);
    p.laser.rate = pnh_.param("laser/rate", p.laser.rate);
    p.laser.noise_stddev = pnh_.param("laser/noise_stddev", p.laser.noise_stddev);
    // The world file's conditions are the defaults; the node's parameters override them.
    const sim::WorldConditions& wc = world.conditions;
    p.laser.dropout_probability = pnh_.param(
        "laser/dropout_probability", wc.laser_dropout_probability.value_or(0.0));
    p.laser.no_return_probability = pnh_.param(
        "laser/no_return_probability", wc.laser_no_return_probability.value_or(0.0));
    p.laser.spurious_probability = pnh_.param(
        "laser/spurious_probability", wc.laser_spurious_probability.value_or(0.0));
    p.laser.max_range_as_inf = pnh_.param("laser/max_range_as_inf", p.laser.max_range_as_inf);
    p.odometry.left_radius_error = pnh_.param("odom/left_radius_error", 0.0);
    p.odometry.right_radius_error = pnh_.param("odom/right_radius_error", 0.0);
    p.odometry.separation_error = pnh_.param("odom/separation_error", 0.0);
    p.odometry.slip_stddev = pnh_.param("odom/slip_stddev", wc.slip_stddev.value_or(0.0));
    p.odometry.slip_burst_rate =
        pnh_.param("odom/slip_burst_rate", wc.slip_burst_rate.value_or(0.0));
    p.odometry.slip_burst_duration = pnh_.param(
        "odom/slip_burst_duration", wc.slip_burst_duration.value_or(p.odometry.slip_burst_duration));
    p.odometry.slip_burst_gain = pnh_.param(
        "odom/slip_burst_gain", wc.slip_burst_gain.value_or(p.odometry.slip_burst_gain));
    camera_enabled_ = pnh_.param("camera/enabled", true);
    p.camera_rate = pnh_.param("camera/rate", p.camera_rate);
    real_time_factor_ = pnh_.param("real_time_factor", 1.0);
    publish_truth_tf_ = pnh_.param("publish_truth_tf", false);
    clock_rate_ = pnh_.param("clock_rate", 200.0);
    render_unsubscribed_ = pnh_.param("render_unsubscribed", false);
    exit_after_ = pnh_.param("exit_after", 0.0);
    if (!(real_time_factor_ >= 0.0)) return fail("~real_time_factor", "must be >= 0");
    // A slow build (the sanitizers') runs every paced world slower by WHEREAMI_TIME_SCALE.
    try {
      time_scale_ = whereami::util::timeScaleFromEnvironment();
    } catch (const std::exception& e) {
      std::cerr << "world: error: " << e.what() << std::endl;
      return false;
    }
    if (!(clock_rate_ > 0.0)) return fail("~clock_rate", "must be positive");
    if (!readScript()) return false;

    Pose2 spawn = world.spawn;
    pnh_.param("x", spawn.x, spawn.x);
    pnh_.param("y", spawn.y, spawn.y);
    pnh_.param("yaw", spawn.yaw, spawn.yaw);

    try {
      scene_ = sim::buildScene(world);
      sim_ = std::make_unique<sim::Simulator>(scene_, robot, p, spawn);
    } catch (const std::exception& e) {
      std::cerr << "world: error: " << world_path << ": " << e.what() << std::endl;
      return false;
    }
    if (camera_enabled_) {
      const int w = pnh_.param("camera/width", 320), h = pnh_.param("camera/height", 240);
      const double hfov = pnh_.param("camera/hfov", 1.047);
      if (w <= 0 || h <= 0 || !(hfov > 0.0 && hfov < M_PI)) {
        return fail("~camera", "width/height must be positive and hfov in (0, pi)");
      }
      try {
        camera_ = std::make_unique<sim::CameraRenderer>(sim::CameraIntrinsics::fromFov(w, h, hfov));
        // The camera draws the fixed scene only: a moving solid (a person) would stand
        // where it started (docs/world_format.md).
        sim::Scene fixed = scene_;
        fixed.solids.erase(std::remove_if(fixed.solids.begin(), fixed.solids.end(),
                                          [](const sim::Solid& o) { return !o.path.empty(); }),
                           fixed.solids.end());
        camera_->setScene(fixed);
      } catch (const std::exception& e) {
        ROS_ERROR("world: camera disabled: %s", e.what());
        camera_.reset();
      }
    }
    // At least clock_rate: every k-th step with k the largest that keeps up with it.
    clock_every_ = std::max<std::uint64_t>(
        1, static_cast<std::uint64_t>(std::floor(p.physics_rate / clock_rate_ + 1e-9)));

    clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
    odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 10);
    truth_pub_ = nh_.advertise<nav_msgs::Odometry>("ground_truth", 10);
    joints_pub_ = nh_.advertise<sensor_msgs::JointState>("joint_states", 10);
    scan_pub_ = nh_.advertise<sensor_msgs::LaserScan>("scan", 10);
    image_pub_ = nh_.advertise<sensor_msgs::Image>("camera/image_raw", 2);
    info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("camera/camera_info", 2);
    contacts_pub_ = nh_.advertise<whereami::Contacts>("contacts", 10, true);
    cmd_sub_ = nh_.subscribe("cmd_vel", 10, &WorldNode::onCmdVel, this,
                             ros::TransportHints().tcpNoDelay());
    teleport_srv_ = pnh_.advertiseService("teleport", &WorldNode::onTeleport, this);
    reset_srv_ = pnh_.advertiseService("reset_world", &WorldNode::onReset, this);
    publishContacts();
    char scaled[64] = "";
    if (time_scale_ < 1.0 && real_time_factor_ > 0.0) {
      std::snprintf(scaled, sizeof scaled, " x %g (WHEREAMI_TIME_SCALE)", time_scale_);
    }
    ROS_INFO(
        "world: robot '%s' in %s (%zu solids), spawn (%.2f, %.2f, %.2f), seed %llu, "
        "real_time_factor %g%s",
        robot.name.c_str(), world_path.c_str(), scene_.solids.size(), spawn.x, spawn.y, spawn.yaw,
        static_cast<unsigned long long>(p.seed), real_time_factor_, scaled);
    return true;
  }

  void run() {
    ros::CallbackQueue* queue = ros::getGlobalCallbackQueue();
    const ros::WallTime wall_start = ros::WallTime::now();
    const double sim_start = sim_->time();
    ros::WallTime pace_origin = wall_start;
    double pace_sim_origin = sim_start;
    publishClock();
    while (ros::ok()) {
      queue->callAvailable(ros::WallDuration(0));
      if (!script_.segments.empty()) {
        const auto cmd = script_.at(sim_->time() - sim_start);
        if (cmd) sim_->command(cmd->first, cmd->second);
      }
      const unsigned due = sim_->step();
      const ros::Time stamp(sim_->time());
      // The clock first: every message of a step is published after the clock of its stamp
      // (topics travel on separate connections, so a subscriber may still see them first).
      const bool contacts_changed = sim_->collisions() != published_collisions_ ||
                                    sim_->inContact() != published_in_contact_;
      if (due != 0 || contacts_changed || sim_->steps() % clock_every_ == 0) publishClock();
      if (due & sim::Simulator::kOdom) publishOdometry(stamp);
      if (due & sim::Simulator::kLaser) publishScan(stamp);
      if ((due & sim::Simulator::kCamera) && camera_) publishCamera(stamp);
      if (contacts_changed) publishContacts();
      if (exit_after_ > 0.0 && sim_->time() - sim_start >= exit_after_) break;
      if (real_time_factor_ > 0.0) {
        const double sim_elapsed = sim_->time() - pace_sim_origin;
        const ros::WallTime target =
            pace_origin + ros::WallDuration(sim_elapsed / (real_time_factor_ * time_scale_));
        const ros::WallTime now = ros::WallTime::now();
        if (target > now) {
          (target - now).sleep();
        } else if ((now - target).toSec() > 1.0) {
          // Far behind (the machine is slower than asked): re-anchor instead of bursting.
          pace_origin = now;
          pace_sim_origin = sim_->time();
        }
      }
    }
    const double wall = (ros::WallTime::now() - wall_start).toSec();
    ROS_INFO("world: %.1f s simulated in %.1f s of wall time (%.1fx real time), %llu collisions",
             sim_->time() - sim_start, wall, wall > 0 ? (sim_->time() - sim_start) / wall : 0.0,
             static_cast<unsigned long long>(sim_->collisions()));
  }

 private:
  bool fail(const std::string& what, const std::string& problem) {
    std::cerr << "world: error: " << what << ": " << problem << std::endl;
    return false;
  }

  bool readScript() {
    XmlRpc::XmlRpcValue list;
    if (!pnh_.getParam("script", list)) return true;
    if (list.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      return fail("~script", "must be a list of [duration, v, w]");
    }
    for (int i = 0; i < list.size(); ++i) {
      if (list[i].getType() != XmlRpc::XmlRpcValue::TypeArray || list[i].size() != 3) {
        return fail("~script", "entry " + std::to_string(i) + " must be [duration, v, w]");
      }
      double v[3];
      for (int k = 0; k < 3; ++k) {
        auto& x = list[i][k];
        if (x.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
          v[k] = static_cast<double>(x);
        } else if (x.getType() == XmlRpc::XmlRpcValue::TypeInt) {
          v[k] = static_cast<int>(x);
        } else {
          return fail("~script", "entry " + std::to_string(i) + " must hold numbers");
        }
      }
      script_.segments.push_back({v[0], v[1], v[2]});
    }
    return true;
  }

  void onCmdVel(const geometry_msgs::Twist& msg) {
    if (!sim_->command(msg.linear.x, msg.angular.z)) {
      ROS_WARN_THROTTLE(5.0, "world: ignoring cmd_vel with non-finite values");
      return;
    }
    if (sim_->lastCommandClamped()) {
      ROS_WARN_THROTTLE(5.0,
                        "world: cmd_vel (%.2f m/s, %.2f rad/s) exceeds the wheel speed "
                        "limit; clamped",
                        msg.linear.x, msg.angular.z);
    }
  }

  bool onTeleport(whereami::Teleport::Request& req, whereami::Teleport::Response& res) {
    const auto& p = req.pose;
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.theta)) {
      res.success = false;
      res.message = "pose must be finite";
      return true;
    }
    std::string why;
    if (!sim_->teleport(Pose2{p.x, p.y, p.theta}, &why)) {
      res.success = false;
      res.message = why;
      ROS_WARN("world: teleport to (%.2f, %.2f, %.2f) refused: %s", p.x, p.y, p.theta, why.c_str());
      return true;
    }
    res.success = true;
    res.message = "teleported";
    ROS_INFO("world: teleported to (%.2f, %.2f, %.2f)", p.x, p.y, p.theta);
    return true;
  }

  bool onReset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    sim_->reset();
    publishContacts();
    ROS_INFO("world: reset");
    return true;
  }

  void publishClock() {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(sim_->time());
    clock_pub_.publish(c);
  }

  void publishOdometry(const ros::Time& stamp) {
    const auto& odo = sim_->odometry();
    nav_msgs::Odometry o;
    o.header.stamp = stamp;
    o.header.frame_id = odom_frame_;
    o.child_frame_id = sim_->robot().base_frame;
    o.pose.pose = conv::toPoseMsg(odo.pose());
    o.twist.twist.linear.x = odo.speed();
    o.twist.twist.angular.z = odo.yawRate();
    // The covariance the slip model implies (x, y, yaw of the 6 x 6 row-major matrices),
    // with a floor that keeps it positive definite when the odometry is perfect; z, roll and
    // pitch are not measured. Systematic errors are biases and not in it.
    constexpr double kFloor = 1e-9;
    const Eigen::Matrix3d& cov = odo.poseCovariance();
    const int index[3] = {0, 1, 5};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        o.pose.covariance[6 * index[i] + index[j]] = cov(i, j) + (i == j ? kFloor : 0.0);
      }
    }
    for (int i : {14, 21, 28}) o.pose.covariance[i] = 1e6;
    o.twist.covariance[0] = odo.speedVariance() + kFloor;
    o.twist.covariance[35] = odo.yawRateVariance() + kFloor;
    o.twist.covariance[7] = kFloor;  // no sideways motion: the wheels do not allow it
    for (int i : {14, 21, 28}) o.twist.covariance[i] = 1e6;
    odom_pub_.publish(o);

    geometry_msgs::TransformStamped t;
    t.header = o.header;
    t.child_frame_id = o.child_frame_id;
    t.transform.translation.x = o.pose.pose.position.x;
    t.transform.translation.y = o.pose.pose.position.y;
    t.transform.rotation = o.pose.pose.orientation;
    tf_.sendTransform(t);
    if (publish_truth_tf_) {
      // map -> odom that makes map -> base equal the ground truth: T_mo = T_mb * T_ob^-1.
      const Pose2 map_from_odom = sim_->truePose().compose(odo.pose().inverse());
      geometry_msgs::TransformStamped m;
      m.header.stamp = stamp;
      m.header.frame_id = map_frame_;
      m.child_frame_id = odom_frame_;
      const auto pose = conv::toPoseMsg(map_from_odom);
      m.transform.translation.x = pose.position.x;
      m.transform.translation.y = pose.position.y;
      m.transform.rotation = pose.orientation;
      tf_.sendTransform(m);
    }

    sensor_msgs::JointState j;
    j.header.stamp = stamp;
    j.name = {sim_->robot().left_wheel_joint, sim_->robot().right_wheel_joint};
    j.position = {sim_->leftWheelAngle(), sim_->rightWheelAngle()};
    j.velocity = {sim_->leftWheelSpeed(), sim_->rightWheelSpeed()};
    joints_pub_.publish(j);

    nav_msgs::Odometry g;
    g.header.stamp = stamp;
    g.header.frame_id = map_frame_;
    g.child_frame_id = sim_->robot().base_frame;
    g.pose.pose = conv::toPoseMsg(sim_->truePose());
    double v, w;
    sim_->trueTwist(&v, &w);
    g.twist.twist.linear.x = v;
    g.twist.twist.angular.z = w;
    truth_pub_.publish(g);
  }

  void publishScan(const ros::Time& stamp) {
    if (scan_pub_.getNumSubscribers() == 0 && !render_unsubscribed_) return;
    const auto& lp = sim_->params().laser;
    sensor_msgs::LaserScan s;
    s.header.stamp = stamp;
    s.header.frame_id = sim_->robot().laser_frame;
    s.angle_min = static_cast<float>(lp.angle_min);
    s.angle_max = static_cast<float>(lp.angle_max);
    s.angle_increment = static_cast<float>(lp.increment());
    s.time_increment = 0.0f;  // every beam at the same instant
    s.scan_time = static_cast<float>(1.0 / lp.rate);
    s.range_min = static_cast<float>(lp.range_min);
    s.range_max = static_cast<float>(lp.range_max);
    sim_->scan(&s.ranges);
    scan_pub_.publish(s);
  }

  void publishCamera(const ros::Time& stamp) {
    if (image_pub_.getNumSubscribers() == 0 && info_pub_.getNumSubscribers() == 0 &&
        !render_unsubscribed_) {
      return;
    }
    const auto& k = camera_->intrinsics();
    sensor_msgs::Image img;
    img.header.stamp = stamp;
    img.header.frame_id = sim_->robot().camera_frame;
    img.width = static_cast<uint32_t>(k.width);
    img.height = static_cast<uint32_t>(k.height);
    img.encoding = "rgb8";
    img.step = static_cast<uint32_t>(k.width * 3);
    camera_->render(sim_->cameraInMap(), &img.data);
    image_pub_.publish(img);

    sensor_msgs::CameraInfo info;
    info.header = img.header;
    info.width = img.width;
    info.height = img.height;
    info.distortion_model = "plumb_bob";
    info.D = {0, 0, 0, 0, 0};
    info.K = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
    info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    info.P = {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0};
    info_pub_.publish(info);
  }

  void publishContacts() {
    whereami::Contacts c;
    c.header.stamp = ros::Time(sim_->time());
    c.header.frame_id = map_frame_;
    c.in_contact = sim_->inContact();
    c.touching = sim_->contactWith();
    c.collisions = static_cast<uint32_t>(sim_->collisions());
    contacts_pub_.publish(c);
    published_collisions_ = sim_->collisions();
    published_in_contact_ = sim_->inContact();
    if (c.in_contact) {
      ROS_WARN_THROTTLE(2.0, "world: the robot touches '%s' (collision %u)", c.touching.c_str(),
                        c.collisions);
    }
  }

  ros::NodeHandle nh_, pnh_;
  std::string odom_frame_, map_frame_;
  sim::Scene scene_;
  std::unique_ptr<sim::Simulator> sim_;
  std::unique_ptr<sim::CameraRenderer> camera_;
  bool camera_enabled_ = true;
  bool publish_truth_tf_ = false, render_unsubscribed_ = false;
  double real_time_factor_ = 1.0, time_scale_ = 1.0, clock_rate_ = 200.0, exit_after_ = 0.0;
  std::uint64_t clock_every_ = 1;
  Script script_;
  std::uint64_t published_collisions_ = 0;
  bool published_in_contact_ = false;
  ros::Publisher clock_pub_, odom_pub_, truth_pub_, joints_pub_, scan_pub_, image_pub_, info_pub_,
      contacts_pub_;
  ros::Subscriber cmd_sub_;
  ros::ServiceServer teleport_srv_, reset_srv_;
  tf2_ros::TransformBroadcaster tf_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "world");
  WorldNode node;
  if (!node.init()) return 1;
  node.run();
  return 0;
}
