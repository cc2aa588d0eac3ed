// move_base: whereami's navigation node, a drop-in for ROS move_base (docs/nav.md).
// In: move_base action and move_base_simple/goal, map (or static_map), scan, odom, contacts,
// tf (map -> odom -> base). Out: cmd_vel, ~global_costmap/costmap(_updates),
// ~local_costmap/costmap(_updates), ~global_costmap/footprint, ~local_costmap/footprint,
// ~global_plan, ~local_plan, ~nav_status. Services: ~make_plan, ~clear_costmaps.
// Params: config/nav.yaml (the table in whereami/nav/nav_params.hpp).
// The costmaps, planners, controllers and the supervisor are whereami::nav; this file only
// moves data between them and ROS. Threads: the control cycle and every subscription run in
// ros::spin's; the supervisor plans in a thread of its own, on a copy of the global costmap;
// ~make_plan is served from a spinner of its own, on its own planner and a copy of the global
// costmap taken under snapshot_mutex_ (which the spin thread holds while it changes them).
#include <actionlib/server/simple_action_server.h>
#include <geometry_msgs/PolygonStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <map_msgs/OccupancyGridUpdate.h>
#include <message_filters/subscriber.h>
#include <move_base_msgs/MoveBaseAction.h>
#include <nav_msgs/GetPlan.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Empty.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>
#include <whereami/Contacts.h>
#include <whereami/NavStatus.h>

#include <cmath>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <iostream>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/dwa.hpp"
#include "whereami/nav/nav_params.hpp"
#include "whereami/nav/ompl_planner.hpp"
#include "whereami/nav/rpp.hpp"
#include "whereami/nav/supervisor.hpp"
#include "whereami/ros/conversions.hpp"
#include "whereami/ros/frames.hpp"
#include "whereami/ros/laser_scan.hpp"
#include "whereami/ros/localiser_io.hpp"
#include "whereami/ros/param_table.hpp"
#include "whereami/sim/robot_model.hpp"

namespace {

using whereami::geometry::Pose2;
namespace nav = whereami::nav;
namespace conv = whereami::ros_conv;
using MoveBaseServer = actionlib::SimpleActionServer<move_base_msgs::MoveBaseAction>;

/// A planar goal from a pose message: refused (with the reason) when it is not finite, its
/// quaternion is not a unit one, or it is not upright.
bool planarGoal(const geometry_msgs::Pose& p, Pose2* out, std::string* why) {
  const auto& q = p.orientation;
  const double vals[] = {p.position.x, p.position.y, p.position.z, q.x, q.y, q.z, q.w};
  for (double v : vals) {
    if (!std::isfinite(v)) {
      *why = "the goal is not finite (NaN or inf in its pose)";
      return false;
    }
  }
  const double norm = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (std::fabs(norm - 1.0) > 1e-2) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the goal's orientation is not a unit quaternion (norm %.3f)",
                  norm);
    *why = buf;
    return false;
  }
  // Upright: the rotated z axis stays vertical.
  const double zz = 1.0 - 2.0 * (q.x * q.x + q.y * q.y) / (norm * norm);
  if (zz < std::cos(2.0 * M_PI / 180.0)) {
    *why = "the goal's orientation is not upright (it has roll or pitch)";
    return false;
  }
  *out = conv::fromPoseMsg(p);
  return true;
}

/// One costmap as the node holds it: the layers, what it publishes and when it last updated.
struct CostmapHandle {
  std::string ns;  // "global_costmap" | "local_costmap"
  nav::CostmapNodeParams params;
  std::unique_ptr<nav::LayeredCostmap> costmap;
  ros::Publisher grid_pub, update_pub, footprint_pub;
  std::vector<int8_t> published;  // what subscribers have, to send only the changes
  double published_origin_x = NAN, published_origin_y = NAN;
  int published_width = -1, published_height = -1;
  double last_update = -1e9, last_publish = -1e9;
};

class NavNode {
 public:
  NavNode()
      : pnh_("~"), tf_listener_(tf_), mounts_(tf_, "move_base"), server_(nh_, "move_base", false) {
    params_ = nav::defaultNavParams();
    try {
      conv::readParamTable(pnh_, nav::paramTable(&params_));
      nav::shareSettings(&params_);
      nav::validate(params_);
      footprint_ = readFootprint();
      // Plans keep a turning robot clear only where the global costmap can tell distances up
      // to where it could turn on the spot: raise a smaller inflation there.
      auto& inflation = params_.global_costmap.inflation.inflation_radius;
      const double needed =
          nav::planningInflationRadius(footprint_, params_.global_costmap.resolution, inflation);
      if (needed > inflation) {
        ROS_WARN(
            "move_base: global_costmap/inflation_radius %.3f m is less than the footprint "
            "needs to turn on the spot (circumscribed radius %.3f m and a margin); the "
            "global costmap inflates to %.3f m so plans leave it room",
            inflation, nav::circumscribedRadius(footprint_), needed);
        inflation = needed;
        nav::shareSettings(&params_);
      }
      planner_ = makePlanner();
      service_planner_ = makePlanner();
      if (params_.controller == "rpp") {
        controller_ = std::make_unique<nav::RppController>(params_.rpp);
      } else {
        controller_ = std::make_unique<nav::DwaController>(params_.dwa);
      }
    } catch (const std::exception& e) {
      fatal_ = e.what();
      return;
    }
    for (const auto& n : conv::unknownParams(pnh_, nav::paramTable(&params_))) {
      ROS_WARN("move_base: unknown parameter %s (ignored; see config/nav.yaml)", n.c_str());
    }
  }

  ~NavNode() {
    plan_spinner_.reset();  // an answer to make_plan in progress ends first
    supervisor_.reset();    // joins the planner thread
  }

  const std::string& fatal() const { return fatal_; }

  void start() {
    global_.ns = "global_costmap";
    global_.params = params_.global_costmap;
    local_.ns = "local_costmap";
    local_.params = params_.local_costmap;
    for (CostmapHandle* h : {&global_, &local_}) {
      h->grid_pub = pnh_.advertise<nav_msgs::OccupancyGrid>(h->ns + "/costmap", 1, true);
      h->update_pub = pnh_.advertise<map_msgs::OccupancyGridUpdate>(h->ns + "/costmap_updates", 10);
      h->footprint_pub = pnh_.advertise<geometry_msgs::PolygonStamped>(h->ns + "/footprint", 1);
    }
    cmd_pub_ = nh_.advertise<geometry_msgs::Twist>("cmd_vel", 1);
    plan_pub_ = pnh_.advertise<nav_msgs::Path>("global_plan", 1, true);
    local_plan_pub_ = pnh_.advertise<nav_msgs::Path>("local_plan", 1);
    // Not ~status: that is the move_base action's own GoalStatusArray topic.
    status_pub_ = pnh_.advertise<whereami::NavStatus>("nav_status", 10, true);
    action_goal_pub_ = pnh_.advertise<move_base_msgs::MoveBaseActionGoal>("goal", 1);

    scan_sub_.subscribe(nh_, params_.scan_topic, 10);
    scan_filter_ = std::make_unique<tf2_ros::MessageFilter<sensor_msgs::LaserScan>>(
        scan_sub_, tf_, params_.local_costmap.global_frame, 10, nh_);
    scan_filter_->registerCallback(
        [this](const sensor_msgs::LaserScan::ConstPtr& s) { onScan(s); });
    odom_sub_ = nh_.subscribe("odom", 10, &NavNode::onOdom, this);
    if (!params_.contacts_topic.empty()) {
      contacts_sub_ = nh_.subscribe(params_.contacts_topic, 10, &NavNode::onContacts, this);
    }
    simple_goal_sub_ = nh_.subscribe("move_base_simple/goal", 1, &NavNode::onSimpleGoal, this);
    plan_nh_.setCallbackQueue(&plan_queue_);
    make_plan_srv_ = plan_nh_.advertiseService("make_plan", &NavNode::onMakePlan, this);
    plan_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &plan_queue_);
    plan_spinner_->start();
    clear_srv_ = pnh_.advertiseService("clear_costmaps", &NavNode::onClearCostmaps, this);
    map_source_ = std::make_unique<conv::MapSource>(
        nh_, "move_base", true, false,
        [this](const nav_msgs::OccupancyGrid& m) { return applyMap(m); });

    server_.registerGoalCallback([this] { onActionGoal(); });
    server_.registerPreemptCallback([this] { onActionPreempt(); });
    server_.start();
    timer_ = nh_.createTimer(ros::Duration(1.0 / params_.supervisor.controller_frequency),
                             [this](const ros::TimerEvent&) { cycle(); });
    ROS_INFO(
        "move_base: planner %s, controller %s, footprint %s (inscribed %.3f m, "
        "circumscribed %.3f m)",
        planner_->name(), controller_->name(), nav::toString(footprint_).c_str(),
        nav::inscribedRadius(footprint_), nav::circumscribedRadius(footprint_));
  }

 private:
  // --- configuration -----------------------------------------------------------------------
  std::unique_ptr<nav::GlobalPlanner> makePlanner() const {
    if (params_.planner == "ompl") return std::make_unique<nav::OmplPlanner>(params_.ompl);
    return std::make_unique<nav::AStarPlanner>(params_.astar);
  }

  /// On the current costmaps, planning in a thread of its own (the old one's is joined).
  void makeSupervisor() {
    supervisor_.reset();
    supervisor_ = std::make_unique<nav::Supervisor>(params_.supervisor, planner_.get(),
                                                    controller_.get(), global_.costmap.get(),
                                                    local_.costmap.get(), &static_costmap_, true);
  }

  nav::Footprint readFootprint() {
    nav::Footprint f;
    if (!params_.footprint.empty()) {
      f = nav::parseFootprint(params_.footprint);
    } else if (params_.robot_radius > 0.0) {
      f = nav::circleFootprint(params_.robot_radius);
    } else {
      std::string urdf;
      if (!nh_.getParam("robot_description", urdf) || urdf.empty()) {
        throw std::invalid_argument(
            "no footprint: set ~footprint or ~robot_radius, or robot_description (the URDF)");
      }
      f = nav::footprintFromModel(whereami::sim::parseRobotModel(urdf, "robot_description"));
    }
    return nav::padded(f, params_.footprint_padding);
  }

  // --- map and costmaps --------------------------------------------------------------------
  bool applyMap(const nav_msgs::OccupancyGrid& msg) {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    whereami::map::OccupancyGrid grid;
    try {
      grid = conv::fromOccupancyGridMsg(msg);
      if (grid.empty() || !(grid.resolution() > 0.0)) {
        throw std::invalid_argument("the map is empty or its resolution is not positive");
      }
    } catch (const std::exception& e) {
      ROS_ERROR("move_base: map rejected: %s (%u x %u cells); waiting for another", e.what(),
                msg.info.width, msg.info.height);
      return false;
    }
    const bool first = !global_.costmap;
    map_ = grid;
    buildCostmaps();
    ROS_INFO("move_base: map %d x %d at %.3f m; global costmap %d x %d, local %d x %d",
             grid.width(), grid.height(), grid.resolution(), global_.costmap->costmap().width(),
             global_.costmap->costmap().height(), local_.costmap->costmap().width(),
             local_.costmap->costmap().height());
    if (!first && supervisor_) supervisor_->onMapChanged();
    return true;
  }

  /// The global costmap covers the map (its bounding box in the map frame); the local one is
  /// a rolling window in odom. Both get their layers and the inflation of the footprint.
  void buildCostmaps() {
    const double res = map_.resolution();
    double min_x = INFINITY, min_y = INFINITY, max_x = -INFINITY, max_y = -INFINITY;
    for (int i = 0; i < 4; ++i) {
      double x, y;
      map_.origin().transformPoint((i & 1) * map_.width() * res,
                                   (i & 2 ? 1 : 0) * map_.height() * res, &x, &y);
      min_x = std::min(min_x, x);
      min_y = std::min(min_y, y);
      max_x = std::max(max_x, x);
      max_y = std::max(max_y, y);
    }
    const nav::Costmap global_geometry(static_cast<int>(std::lround((max_x - min_x) / res)),
                                       static_cast<int>(std::lround((max_y - min_y) / res)), res,
                                       min_x, min_y);
    const auto& lp = local_.params;
    const nav::Costmap local_geometry(static_cast<int>(std::lround(lp.width / lp.resolution)),
                                      static_cast<int>(std::lround(lp.height / lp.resolution)),
                                      lp.resolution, -0.5 * lp.width, -0.5 * lp.height);
    for (CostmapHandle* h : {&global_, &local_}) {
      const bool global = h == &global_;
      auto cm = std::make_unique<nav::LayeredCostmap>(global ? global_geometry : local_geometry,
                                                      h->params.inflation, footprint_,
                                                      h->params.rolling_window);
      if (h->params.static_map) {
        cm->addLayer(std::make_unique<nav::StaticLayer>(map_, h->params.track_unknown_space));
      }
      if (h->params.obstacle_layer) {
        cm->addLayer(std::make_unique<nav::ObstacleLayer>(h->params.obstacles));
      }
      if (h->params.bumper_layer) {
        cm->addLayer(std::make_unique<nav::BumperLayer>(h->params.bumper));
      }
      h->costmap = std::move(cm);
      h->last_update = -1e9;
      h->published.clear();
    }
    global_.costmap->update(ros::Time::now().toSec());
    // The map alone, inflated: the supervisor's "reachable at all" check.
    static_costmap_ = global_geometry;
    nav::StaticLayer(map_, true).updateCosts(static_costmap_, 0.0);
    nav::inflate(static_costmap_, nav::inscribedRadius(footprint_), global_.params.inflation);
    const bool had_goal = supervisor_ && supervisor_->active();
    const Pose2 goal = had_goal ? supervisor_->goal() : Pose2{};
    makeSupervisor();
    if (had_goal) {
      std::string why;
      if (!supervisor_->setGoal(goal, ros::Time::now().toSec(), &why)) finishGoal(false, why);
    }
  }

  // --- inputs ------------------------------------------------------------------------------
  void onOdom(const nav_msgs::Odometry::ConstPtr& msg) {
    velocity_.v = msg->twist.twist.linear.x;
    velocity_.w = msg->twist.twist.angular.z;
    if (!std::isfinite(velocity_.v) || !std::isfinite(velocity_.w)) velocity_ = {};
  }

  void onScan(const sensor_msgs::LaserScan::ConstPtr& scan) {
    if (!global_.costmap) return;
    const std::string bad = conv::checkScan(*scan);
    if (!bad.empty()) {
      ROS_WARN_THROTTLE(10.0, "move_base: unusable scan from '%s': %s",
                        scan->header.frame_id.c_str(), bad.c_str());
      return;
    }
    const ros::Time stamp = scan->header.stamp;
    geometry_msgs::Transform mount_tf;
    const std::string& base = local_.params.robot_base_frame;
    Pose2 base_in_odom;
    if (!mounts_.lookup(base, scan->header.frame_id, stamp, "scan", &mount_tf) ||
        !conv::baseInOdomAt(tf_, local_.params.global_frame, base, stamp, "move_base", "scan",
                            &base_in_odom)) {
      return;
    }
    if (last_scan_time_.isZero()) {
      ROS_INFO("move_base: laser (%s) heard: scan of %.3f s", scan_sub_.getTopic().c_str(),
               stamp.toSec());
    }
    last_scan_time_ = ros::Time::now();
    const conv::LaserMount mount = conv::laserMountFrom(mount_tf);
    const Pose2 laser_in_odom = base_in_odom.compose(Pose2{mount.x, mount.y, mount.yaw});
    for (CostmapHandle* h : {&local_, &global_}) {
      auto* layer = h->costmap->layer<nav::ObstacleLayer>();
      if (!layer) continue;
      Pose2 laser = laser_in_odom;
      if (h == &global_) {
        if (!have_odom_in_map_) continue;
        laser = odom_in_map_.compose(laser_in_odom);
      }
      layer->addObservation(nav::observationFromScan(
          scan->ranges, scan->angle_min, scan->angle_increment, scan->range_min, scan->range_max,
          laser, mount.flipped, h->params.obstacles.raytrace_range));
      h->costmap->markDirty();
    }
  }

  void onContacts(const whereami::Contacts::ConstPtr& msg) {
    const bool onset = msg->collisions > last_collisions_ || (msg->in_contact && !in_contact_);
    if (msg->collisions < last_collisions_) last_collisions_ = 0;  // the world was reset
    last_collisions_ = msg->collisions;
    in_contact_ = msg->in_contact;
    if (!supervisor_ || !have_pose_) return;
    if (!onset) {
      if (in_contact_) followPressedTouch();
      return;
    }
    // Onsets in quick succession are one touch (the robot flickers in and out of contact
    // while it brakes against, then backs away from, what it hit): mark it once, where it
    // first happened, on the side it was driving into.
    const double now = ros::Time::now().toSec();
    const bool same_touch =
        now - last_touch_ < params_.supervisor.bump_debounce && now >= last_touch_;
    last_touch_ = now;
    if (same_touch) return;
    // Which side touched: the way the robot was driving (a front or rear bumper).
    nav::Point2 contact{0.0, 0.0};
    double front = 0.0, rear = 0.0;
    for (const auto& p : footprint_) {
      front = std::max(front, p.x);
      rear = std::min(rear, p.x);
    }
    // By the measured motion (odom): a robot told to reverse away from what it hit is still
    // moving into it for a moment, and a bounce then must not be taken for a touch behind.
    const double moving = std::fabs(velocity_.v) > 0.01 ? velocity_.v : last_cmd_.v;
    contact.x = moving < 0.0 ? rear : front;
    for (CostmapHandle* h : {&global_, &local_}) {
      if (auto* b = h->costmap->layer<nav::BumperLayer>()) {
        b->addContact(footprint_, h == &global_ ? robot_global_ : robot_local_, contact, now);
        h->costmap->markDirty();
      }
    }
    ROS_WARN(
        "move_base: the robot touched '%s' (contact %u) near (%.2f, %.2f): marked on the "
        "costmaps",
        msg->touching.c_str(), msg->collisions, robot_global_.x, robot_global_.y);
    supervisor_->onContact(contact, now);
  }

  // Still pressed against what it touched: the mark follows the robot (its odometry slips).
  void followPressedTouch() {
    const double now = ros::Time::now().toSec();
    for (CostmapHandle* h : {&global_, &local_}) {
      if (auto* b = h->costmap->layer<nav::BumperLayer>()) {
        b->moveLastContact(h == &global_ ? robot_global_ : robot_local_, now);
        h->costmap->markDirty();
      }
    }
  }

  void onSimpleGoal(const geometry_msgs::PoseStamped::ConstPtr& msg) {
    // As move_base: a simple goal goes through the action server, so clients see it too.
    move_base_msgs::MoveBaseActionGoal g;
    g.header.stamp = ros::Time::now();
    g.goal_id.stamp = g.header.stamp;
    g.goal.target_pose = *msg;
    action_goal_pub_.publish(g);
  }

  void onActionGoal() {
    const auto goal = server_.acceptNewGoal();  // pre-empts the active one, if any
    if (!goal) return;
    std::string why;
    Pose2 g;
    if (!goalInGlobal(goal->target_pose, &g, &why) || !supervisor_ ||
        !supervisor_->setGoal(g, ros::Time::now().toSec(), &why)) {
      if (why.empty()) why = "no map yet";
      ROS_WARN("move_base: goal refused: %s", why.c_str());
      finishGoal(false, "goal refused: " + why);
      return;
    }
    logEvents();
  }

  void onActionPreempt() {
    if (!server_.isActive()) return;
    if (supervisor_) supervisor_->cancel();
    logEvents();
    publishCmd(nav::Twist2{});
    move_base_msgs::MoveBaseResult r;
    server_.setPreempted(r, "cancelled");
  }

  /// The goal in the global frame: refused if not finite, not a unit upright quaternion, or
  /// in a frame tf cannot bring into the global frame.
  bool goalInGlobal(const geometry_msgs::PoseStamped& msg, Pose2* out, std::string* why) {
    Pose2 g;
    if (!planarGoal(msg.pose, &g, why)) return false;
    const std::string& global = global_.params.global_frame;
    std::string frame = msg.header.frame_id;
    if (!frame.empty() && frame[0] == '/') frame = frame.substr(1);
    if (frame.empty()) {
      ROS_WARN_ONCE("move_base: a goal with no frame_id; taking it to be '%s'", global.c_str());
      frame = global;
    }
    if (frame != global) {
      Pose2 frame_in_global;
      std::string error;
      if (!conv::lookupPose2(tf_, global, frame, ros::Time(0), &frame_in_global, &error)) {
        *why = "the goal's frame '" + frame + "' cannot be brought into '" + global + "': " + error;
        return false;
      }
      g = frame_in_global.compose(g);
    }
    *out = g;
    return true;
  }

  /// In the make_plan spinner's thread: on a copy of the global costmap, with a planner of its
  /// own, so the control cycle goes on meanwhile.
  bool onMakePlan(nav_msgs::GetPlan::Request& req, nav_msgs::GetPlan::Response& res) {
    res.plan.header.frame_id = global_.params.global_frame;
    res.plan.header.stamp = ros::Time::now();
    std::unique_ptr<nav::Costmap> costmap;
    Pose2 start, goal;
    bool have_pose;
    {
      std::lock_guard<std::mutex> lock(snapshot_mutex_);
      if (global_.costmap) costmap = std::make_unique<nav::Costmap>(global_.costmap->costmap());
      start = robot_global_;
      have_pose = have_pose_;
    }
    if (!costmap) {
      ROS_WARN("move_base: make_plan: no map yet");
      return true;
    }
    std::string why;
    if (!req.start.header.frame_id.empty() && !goalInGlobal(req.start, &start, &why)) {
      ROS_WARN("move_base: make_plan: bad start: %s", why.c_str());
      return true;
    }
    if (req.start.header.frame_id.empty() && !have_pose) {
      ROS_WARN("move_base: make_plan: no start given and the robot's pose is unknown");
      return true;
    }
    if (!goalInGlobal(req.goal, &goal, &why)) {
      ROS_WARN("move_base: make_plan: bad goal: %s", why.c_str());
      return true;
    }
    const nav::PlanResult r = service_planner_->plan(*costmap, footprint_, start, goal, {});
    if (!r.ok) {
      ROS_WARN("move_base: make_plan: %s", r.reason.c_str());
      return true;
    }
    res.plan = toPathMsg(r.path, global_.params.global_frame);
    return true;
  }

  bool onClearCostmaps(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);  // make_plan may be copying the costmap
    for (CostmapHandle* h : {&global_, &local_}) {
      if (h->costmap) h->costmap->clear();
    }
    ROS_INFO("move_base: costmaps cleared");
    return true;
  }

  // --- the control cycle -------------------------------------------------------------------
  void cycle() {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    const ros::WallTime t0 = ros::WallTime::now();
    const ros::Time now = ros::Time::now();
    if (clock_.observe(now) == conv::TimeJumpDetector::Step::kJumpedBack) onTimeJump(now);
    if (!global_.costmap) {
      ROS_WARN_THROTTLE(10.0, "move_base: waiting for the map");
      return;
    }
    nav::CycleInput in;
    in.now = now.toSec();
    in.velocity = velocity_;
    std::string error;
    const ros::Duration g_tol(global_.params.transform_tolerance);
    const ros::Duration l_tol(local_.params.transform_tolerance);
    in.pose_ok =
        conv::lookupLatestPose2(tf_, global_.params.global_frame, global_.params.robot_base_frame,
                                now, g_tol, &in.robot_global, &error) &&
        conv::lookupLatestPose2(tf_, local_.params.global_frame, local_.params.robot_base_frame,
                                now, l_tol, &in.robot_local, &error);
    if (!in.pose_ok) {
      in.problem = "no robot pose: " + error;
      ROS_WARN_THROTTLE(5.0, "move_base: %s", in.problem.c_str());
    } else {
      have_pose_ = true;
      robot_global_ = in.robot_global;
      robot_local_ = in.robot_local;
      odom_in_map_ = in.robot_global.compose(in.robot_local.inverse());
      have_odom_in_map_ = true;
    }
    if (params_.expected_scan_rate > 0.0) {
      const double silent = last_scan_time_.isZero() ? INFINITY : (now - last_scan_time_).toSec();
      if (silent > 1.0 / params_.expected_scan_rate) {
        in.sensors_ok = false;
        char buf[160];
        std::snprintf(
            buf, sizeof buf, "the laser (%s) has been silent for %s", scan_sub_.getTopic().c_str(),
            std::isfinite(silent) ? (std::to_string(silent).substr(0, 4) + " s").c_str() : "ever");
        if (in.problem.empty()) in.problem = buf;
        if (supervisor_->active()) ROS_WARN_THROTTLE(5.0, "move_base: %s; stopped", buf);
      }
    }
    supervisor_->watchLocalisation(in);  // a relocalisation clears what was marked before it
    updateCostmaps(in);
    const nav::CycleOutput out = supervisor_->step(in);
    if (out.driving) {
      publishCmd(out.cmd);
      was_driving_ = true;
    } else if (was_driving_) {
      publishCmd(nav::Twist2{});
      was_driving_ = false;
    }
    logEvents();
    reportOutcome();
    cycle_time_ = (ros::WallTime::now() - t0).toSec();
    publishAll(in);
  }

  void updateCostmaps(const nav::CycleInput& in) {
    if (have_pose_) {
      local_.costmap->centreOn(robot_local_.x, robot_local_.y);
      if (auto* s = local_.costmap->layer<nav::StaticLayer>()) {
        s->setMapInCostmap(odom_in_map_.inverse());
        local_.costmap->markDirty();
      }
    }
    // At update_frequency at most, and only when something changed (a scan, a contact, the
    // window moved, a clearing) - or once a second, for marks that expire.
    for (CostmapHandle* h : {&global_, &local_}) {
      const double since = in.now - h->last_update;
      if (in.now < h->last_update || (since >= 1.0 / h->params.update_frequency - 1e-6 &&
                                      (h->costmap->dirty() || since >= 1.0))) {
        h->costmap->update(in.now);
        h->last_update = in.now;
      }
    }
  }

  void onTimeJump(const ros::Time& now) {
    ROS_WARN("move_base: time jumped back (%.3f s -> %.3f s); tf, costmaps and the goal reset",
             clock_.jumpedFrom().toSec(), now.toSec());
    tf_.clear();
    mounts_.clear();
    for (CostmapHandle* h : {&global_, &local_}) {
      if (h->costmap) h->costmap->clear();
      h->last_update = -1e9;
      h->last_publish = -1e9;
    }
    last_scan_time_ = ros::Time();
    if (!supervisor_) return;
    if (supervisor_->active()) {
      supervisor_->cancel();
      logEvents();
      finishGoal(false, "time jumped back (the world was reset)");
    }
    // Nothing from before the jump (a plan in progress, times now in the future) carries over.
    makeSupervisor();
  }

  void logEvents() {
    if (!supervisor_) return;
    for (const auto& e : supervisor_->takeEvents()) {
      if (e.rfind("aborted", 0) == 0) {
        ROS_ERROR("move_base: %s", e.c_str());
      } else if (e.rfind("recovery", 0) == 0 || e.rfind("bumped", 0) == 0 ||
                 e.rfind("the localiser's pose jumped", 0) == 0) {
        ROS_WARN("move_base: %s", e.c_str());
      } else {
        ROS_INFO("move_base: %s", e.c_str());
      }
    }
  }

  void reportOutcome() {
    if (!server_.isActive()) return;
    const nav::NavState s = supervisor_->state();
    if (s == nav::NavState::kSucceeded) {
      finishGoal(true, "goal reached");
    } else if (s == nav::NavState::kAborted) {
      finishGoal(false, supervisor_->reason());
    }
  }

  void finishGoal(bool reached, const std::string& text) {
    if (!server_.isActive()) return;
    move_base_msgs::MoveBaseResult r;
    if (reached) {
      server_.setSucceeded(r, text);
    } else {
      last_refusal_ = text;
      server_.setAborted(r, text);
    }
    // Between goals, hand the heap's free pages back to the kernel (every arena's, the
    // planner thread's too). A node that plans and inflates megabytes for hours otherwise
    // keeps the high-water mark of its fragmented heap: its resident set then creeps up and
    // says nothing about what it really holds. Once per goal, a millisecond or so.
#if defined(__GLIBC__)
    malloc_trim(0);
#if __GLIBC_PREREQ(2, 33)
    // What the heap holds then, for a soak to tell a leak (in use grows) from fragmentation
    // (only what is held grows): logger ros.whereami.memory, at DEBUG (launch/soak.launch
    // turns it on).
    const struct mallinfo2 heap = mallinfo2();
    ROS_DEBUG_NAMED("memory", "move_base: heap after goal %lu: %.2f MB in use, %.2f MB held",
                    ++goals_finished_, (heap.uordblks + heap.hblkhd) / 1e6,
                    (heap.arena + heap.hblkhd) / 1e6);
#endif
#endif
  }

  // --- outputs -----------------------------------------------------------------------------
  void publishCmd(const nav::Twist2& c) {
    geometry_msgs::Twist t;
    t.linear.x = std::isfinite(c.v) ? c.v : 0.0;
    t.angular.z = std::isfinite(c.w) ? c.w : 0.0;
    last_cmd_ = c;
    cmd_pub_.publish(t);
  }

  static nav_msgs::Path toPathMsg(const nav::Path& path, const std::string& frame) {
    nav_msgs::Path m;
    m.header.frame_id = frame;
    m.header.stamp = ros::Time::now();
    m.poses.resize(path.size());
    for (std::size_t i = 0; i < path.size(); ++i) {
      m.poses[i].header = m.header;
      m.poses[i].pose = conv::toPoseMsg(path[i]);
    }
    return m;
  }

  void publishAll(const nav::CycleInput& in) {
    if (supervisor_->plan().size() != published_plan_size_ ||
        (!supervisor_->plan().empty() && supervisor_->plan().back().x != published_plan_end_)) {
      plan_pub_.publish(toPathMsg(supervisor_->plan(), global_.params.global_frame));
      published_plan_size_ = supervisor_->plan().size();
      published_plan_end_ = supervisor_->plan().empty() ? NAN : supervisor_->plan().back().x;
    }
    if (local_plan_pub_.getNumSubscribers() > 0) {
      local_plan_pub_.publish(toPathMsg(supervisor_->localPlan(), local_.params.global_frame));
    }
    whereami::NavStatus s;
    s.header.stamp = ros::Time::now();
    s.header.frame_id = global_.params.global_frame;
    s.state = nav::toString(supervisor_->state());
    s.recovery = supervisor_->recovery();
    if (supervisor_->state() == nav::NavState::kAborted) {
      s.reason = supervisor_->reason();
    } else if (!s.recovery.empty()) {
      s.reason = supervisor_->recoveryReason();
    } else {
      s.reason = last_refusal_;
    }
    s.goal.x = supervisor_->goal().x;
    s.goal.y = supervisor_->goal().y;
    s.goal.theta = supervisor_->goal().yaw;
    s.distance_to_goal =
        have_pose_ ? std::hypot(robot_global_.x - s.goal.x, robot_global_.y - s.goal.y) : 0.0;
    s.plan_length = nav::pathLength(supervisor_->plan());
    s.recoveries = static_cast<uint32_t>(supervisor_->recoveriesRun());
    s.bumps = static_cast<uint32_t>(supervisor_->bumps());
    s.cycle_time = cycle_time_;
    if (s.state != last_status_.state || s.recovery != last_status_.recovery ||
        s.reason != last_status_.reason || in.now - last_status_time_ >= 1.0) {
      status_pub_.publish(s);
      last_status_ = s;
      last_status_time_ = in.now;
    }
    for (CostmapHandle* h : {&global_, &local_}) {
      if (h->params.publish_frequency <= 0.0 ||
          (in.now - h->last_publish < 1.0 / h->params.publish_frequency - 1e-6 &&
           in.now >= h->last_publish)) {
        continue;
      }
      h->last_publish = in.now;
      publishCostmap(h);
      if (have_pose_ && h->footprint_pub.getNumSubscribers() > 0) {
        geometry_msgs::PolygonStamped p;
        p.header.frame_id = h->params.global_frame;
        p.header.stamp = ros::Time::now();
        const Pose2 robot = h == &global_ ? robot_global_ : robot_local_;
        for (const auto& q : nav::transformed(footprint_, robot)) {
          geometry_msgs::Point32 pt;
          pt.x = static_cast<float>(q.x);
          pt.y = static_cast<float>(q.y);
          p.polygon.points.push_back(pt);
        }
        h->footprint_pub.publish(p);
      }
    }
  }

  /// The whole grid when its geometry changed (or for the first time), else only the box of
  /// cells that changed, on costmap_updates (as costmap_2d does).
  void publishCostmap(CostmapHandle* h) {
    if (h->grid_pub.getNumSubscribers() == 0 && h->update_pub.getNumSubscribers() == 0 &&
        !h->published.empty()) {
      return;
    }
    const nav::Costmap& c = h->costmap->costmap();
    std::vector<int8_t> values(c.cells().size());
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = nav::toOccupancyValue(c.cells()[i]);
    const bool same_geometry =
        h->published_width == c.width() && h->published_height == c.height() &&
        h->published_origin_x == c.originX() && h->published_origin_y == c.originY() &&
        h->published.size() == values.size();
    if (!same_geometry) {
      nav_msgs::OccupancyGrid m;
      m.header.frame_id = h->params.global_frame;
      m.header.stamp = ros::Time::now();
      m.info.map_load_time = m.header.stamp;
      m.info.resolution = static_cast<float>(c.resolution());
      m.info.width = static_cast<uint32_t>(c.width());
      m.info.height = static_cast<uint32_t>(c.height());
      m.info.origin.position.x = c.originX();
      m.info.origin.position.y = c.originY();
      m.info.origin.orientation.w = 1.0;
      m.data = values;
      h->grid_pub.publish(m);
    } else {
      int x0 = c.width(), y0 = c.height(), x1 = -1, y1 = -1;
      for (int y = 0; y < c.height(); ++y) {
        for (int x = 0; x < c.width(); ++x) {
          const std::size_t i = c.index(x, y);
          if (values[i] == h->published[i]) continue;
          x0 = std::min(x0, x);
          y0 = std::min(y0, y);
          x1 = std::max(x1, x);
          y1 = std::max(y1, y);
        }
      }
      if (x1 >= 0) {
        map_msgs::OccupancyGridUpdate u;
        u.header.frame_id = h->params.global_frame;
        u.header.stamp = ros::Time::now();
        u.x = x0;
        u.y = y0;
        u.width = static_cast<uint32_t>(x1 - x0 + 1);
        u.height = static_cast<uint32_t>(y1 - y0 + 1);
        u.data.reserve(u.width * u.height);
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) u.data.push_back(values[c.index(x, y)]);
        }
        h->update_pub.publish(u);
      }
    }
    h->published = std::move(values);
    h->published_width = c.width();
    h->published_height = c.height();
    h->published_origin_x = c.originX();
    h->published_origin_y = c.originY();
  }

  ros::NodeHandle nh_, pnh_;
  tf2_ros::Buffer tf_;
  tf2_ros::TransformListener tf_listener_;
  conv::MountCache mounts_;
  MoveBaseServer server_;
  nav::NavNodeParams params_;
  nav::Footprint footprint_;
  std::unique_ptr<nav::GlobalPlanner> planner_;  ///< the supervisor's (its planner thread's)
  std::unique_ptr<nav::GlobalPlanner> service_planner_;  ///< make_plan's
  std::unique_ptr<nav::LocalController> controller_;
  std::unique_ptr<nav::Supervisor> supervisor_;
  whereami::map::OccupancyGrid map_;
  nav::Costmap static_costmap_;
  CostmapHandle global_, local_;
  std::string fatal_, last_refusal_;
  unsigned long goals_finished_ = 0;  ///< goals ended (reached or not), for the heap's log

  Pose2 robot_global_, robot_local_, odom_in_map_;
  bool have_pose_ = false, have_odom_in_map_ = false, was_driving_ = false, in_contact_ = false;
  uint32_t last_collisions_ = 0;
  double last_touch_ = -1e9;
  nav::Twist2 velocity_, last_cmd_;
  conv::TimeJumpDetector clock_;  // on the control cycle's clock
  ros::Time last_scan_time_;
  double cycle_time_ = 0.0, last_status_time_ = -1e9;
  std::size_t published_plan_size_ = 0;
  double published_plan_end_ = NAN;
  whereami::NavStatus last_status_;

  message_filters::Subscriber<sensor_msgs::LaserScan> scan_sub_;
  std::unique_ptr<tf2_ros::MessageFilter<sensor_msgs::LaserScan>> scan_filter_;
  ros::Subscriber odom_sub_, contacts_sub_, simple_goal_sub_;
  std::unique_ptr<conv::MapSource> map_source_;
  ros::Publisher cmd_pub_, plan_pub_, local_plan_pub_, status_pub_, action_goal_pub_;
  ros::ServiceServer make_plan_srv_, clear_srv_;
  ros::Timer timer_;
  /// Held by the spin thread while it changes the global costmap or the robot's pose, and by
  /// make_plan while it copies them.
  std::mutex snapshot_mutex_;
  ros::NodeHandle plan_nh_{"~"};
  ros::CallbackQueue plan_queue_;
  std::unique_ptr<ros::AsyncSpinner> plan_spinner_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "move_base");
  NavNode node;
  if (!node.fatal().empty()) {
    std::cerr << "move_base: error: " << ros::this_node::getName() << ": " << node.fatal()
              << std::endl;
    return 1;
  }
  node.start();
  ros::spin();
  return 0;
}
