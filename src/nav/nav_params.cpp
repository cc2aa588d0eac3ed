#include "whereami/nav/nav_params.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace whereami::nav {

NavNodeParams defaultNavParams() {
  NavNodeParams p;
  p.global_costmap.global_frame = "map";
  p.global_costmap.rolling_window = false;
  p.local_costmap.global_frame = "odom";
  p.local_costmap.rolling_window = true;
  p.local_costmap.width = 5.0;
  p.local_costmap.height = 5.0;
  p.local_costmap.track_unknown_space = false;
  // The local costmap is what the sensors saw around the robot, in odom: the map's walls
  // there would sit wherever the localiser's error puts them, doubling a wall the laser sees.
  p.local_costmap.static_map = false;
  shareSettings(&p);
  return p;
}

void shareSettings(NavNodeParams* p) {
  p->supervisor.limits = p->dwa.limits;
  p->supervisor.default_tolerance = p->astar.default_tolerance;
  p->astar.inflation_radius = p->global_costmap.inflation.inflation_radius;
  p->astar.cost_scaling_factor = p->global_costmap.inflation.cost_scaling_factor;
  p->ompl.default_tolerance = p->astar.default_tolerance;
  p->ompl.allow_unknown = p->astar.allow_unknown;
  p->ompl.lethal_cost = p->astar.lethal_cost;
  p->ompl.seed = static_cast<std::uint32_t>(std::max(0, p->ompl_seed));
  p->rpp.limits = p->dwa.limits;
  p->rpp.inflation_cost_scaling_factor = p->local_costmap.inflation.cost_scaling_factor;
  p->dwa.inflation_radius = p->local_costmap.inflation.inflation_radius;
  p->dwa.cost_scaling_factor = p->local_costmap.inflation.cost_scaling_factor;
}

namespace {

void validate(const CostmapNodeParams& c, const std::string& ns) {
  auto positive = [&](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(ns + "/" + name + " must be > 0");
    }
  };
  if (c.global_frame.empty() || c.robot_base_frame.empty()) {
    throw std::invalid_argument(ns + "/global_frame and robot_base_frame must be set");
  }
  positive(c.update_frequency, "update_frequency");
  if (!(c.publish_frequency >= 0.0)) {
    throw std::invalid_argument(ns + "/publish_frequency must be >= 0");
  }
  positive(c.transform_tolerance, "transform_tolerance");
  positive(c.resolution, "resolution");
  if (c.rolling_window) {
    positive(c.width, "width");
    positive(c.height, "height");
  }
  if (!(c.inflation.inflation_radius >= 0.0)) {
    throw std::invalid_argument(ns + "/inflation_radius must be >= 0");
  }
  positive(c.inflation.cost_scaling_factor, "cost_scaling_factor");
  positive(c.obstacles.obstacle_range, "obstacle_range");
  positive(c.obstacles.raytrace_range, "raytrace_range");
  positive(c.bumper.keep_time, "bumper/keep_time");
  positive(c.bumper.mark_width, "bumper/mark_width");
  if (!(c.bumper.mark_depth >= 0.0)) {
    throw std::invalid_argument(ns + "/bumper/mark_depth must be >= 0");
  }
}

}  // namespace

void validate(const NavNodeParams& p) {
  validate(p.supervisor);
  validate(p.dwa);
  validate(p.rpp);
  validate(p.ompl);
  if (p.ompl_seed < 0) throw std::invalid_argument("OMPL/seed must be >= 0");
  validate(p.global_costmap, "global_costmap");
  validate(p.local_costmap, "local_costmap");
  if (p.planner != "astar" && p.planner != "ompl") {
    throw std::invalid_argument("planner '" + p.planner + "' is not astar or ompl");
  }
  if (p.controller != "dwa" && p.controller != "rpp") {
    throw std::invalid_argument("controller '" + p.controller + "' is not dwa or rpp");
  }
  const AStarParams& a = p.astar;
  if (!(a.neutral_cost > 0.0) || !(a.cost_factor >= 0.0) || !(a.narrow_penalty >= 0.0)) {
    throw std::invalid_argument(
        "GlobalPlanner/neutral_cost must be > 0, cost_factor and narrow_penalty >= 0");
  }
  if (a.lethal_cost < 1 || a.lethal_cost > 254) {
    throw std::invalid_argument("GlobalPlanner/lethal_cost must be in 1..254");
  }
  if (!(a.default_tolerance >= 0.0)) {
    throw std::invalid_argument("GlobalPlanner/default_tolerance must be >= 0");
  }
  if (!(p.robot_radius >= 0.0) || !std::isfinite(p.robot_radius)) {
    throw std::invalid_argument("robot_radius must be >= 0");
  }
  if (!(p.footprint_padding >= 0.0) || !std::isfinite(p.footprint_padding)) {
    throw std::invalid_argument("footprint_padding must be >= 0");
  }
  if (!(p.expected_scan_rate >= 0.0)) {
    throw std::invalid_argument("expected_scan_rate must be >= 0");
  }
  if (p.scan_topic.empty()) throw std::invalid_argument("scan_topic must be set");
}

std::vector<ParamRef> paramTable(NavNodeParams* p) {
  SupervisorParams& s = p->supervisor;
  VelocityLimits& l = p->dwa.limits;
  std::vector<ParamRef> t = {
      {"controller_frequency", &s.controller_frequency},
      {"planner_frequency", &s.planner_frequency},
      {"planner_patience", &s.planner_patience},
      {"controller_patience", &s.controller_patience},
      {"oscillation_timeout", &s.oscillation_timeout},
      {"oscillation_distance", &s.oscillation_distance},
      {"recovery_behavior_enabled", &s.recovery_behavior_enabled},
      {"clearing_rotation_allowed", &s.clearing_rotation_allowed},
      {"conservative_reset_dist", &s.conservative_reset_dist},
      {"backup_distance", &s.backup_distance},
      {"backup_speed", &s.backup_speed},
      {"recovery_rotation_speed", &s.recovery_rotation_speed},
      {"progress_reset_distance", &s.progress_reset_distance},
      {"max_bumps", &s.max_bumps},
      {"bump_debounce", &s.bump_debounce},
      {"localisation_timeout", &s.localisation_timeout},
      {"localisation_jump_distance", &s.localisation_jump_distance},
      {"localisation_jump_angle", &s.localisation_jump_angle},
      {"xy_goal_tolerance", &s.tolerance.xy_goal_tolerance},
      {"yaw_goal_tolerance", &s.tolerance.yaw_goal_tolerance},
      {"latch_xy_goal_tolerance", &s.tolerance.latch_xy_goal_tolerance},
      {"planner", &p->planner},
      {"controller", &p->controller},
      {"footprint", &p->footprint},
      {"robot_radius", &p->robot_radius},
      {"footprint_padding", &p->footprint_padding},
      {"scan_topic", &p->scan_topic},
      {"expected_scan_rate", &p->expected_scan_rate},
      {"contacts_topic", &p->contacts_topic},
      {"max_vel_x", &l.max_vel_x},
      {"min_vel_x", &l.min_vel_x},
      {"max_vel_theta", &l.max_vel_theta},
      {"min_in_place_vel_theta", &l.min_in_place_vel_theta},
      {"acc_lim_x", &l.acc_lim_x},
      {"acc_lim_theta", &l.acc_lim_theta},
      {"GlobalPlanner/neutral_cost", &p->astar.neutral_cost},
      {"GlobalPlanner/cost_factor", &p->astar.cost_factor},
      {"GlobalPlanner/lethal_cost", &p->astar.lethal_cost},
      {"GlobalPlanner/default_tolerance", &p->astar.default_tolerance},
      {"GlobalPlanner/allow_unknown", &p->astar.allow_unknown},
      {"GlobalPlanner/smooth", &p->astar.smooth},
      {"GlobalPlanner/narrow_penalty", &p->astar.narrow_penalty},
      {"DWAPlannerROS/sim_time", &p->dwa.sim_time},
      {"DWAPlannerROS/sim_granularity", &p->dwa.sim_granularity},
      {"DWAPlannerROS/angular_sim_granularity", &p->dwa.angular_sim_granularity},
      {"DWAPlannerROS/vx_samples", &p->dwa.vx_samples},
      {"DWAPlannerROS/vth_samples", &p->dwa.vth_samples},
      {"DWAPlannerROS/path_distance_bias", &p->dwa.path_distance_bias},
      {"DWAPlannerROS/goal_distance_bias", &p->dwa.goal_distance_bias},
      {"DWAPlannerROS/occdist_scale", &p->dwa.occdist_scale},
      {"DWAPlannerROS/forward_point_distance", &p->dwa.forward_point_distance},
      {"DWAPlannerROS/twirling_scale", &p->dwa.twirling_scale},
      {"DWAPlannerROS/rotate_to_heading_angle", &p->dwa.rotate_to_heading_angle},
      {"DWAPlannerROS/lookahead", &p->dwa.lookahead},
      {"OMPL/planner", &p->ompl.planner},
      {"OMPL/state_space", &p->ompl.state_space},
      {"OMPL/turning_radius", &p->ompl.turning_radius},
      {"OMPL/time_budget", &p->ompl.time_budget},
      {"OMPL/simplify", &p->ompl.simplify},
      {"OMPL/interpolation", &p->ompl.interpolation},
      {"OMPL/seed", &p->ompl_seed},
      {"RegulatedPurePursuit/desired_linear_vel", &p->rpp.desired_linear_vel},
      {"RegulatedPurePursuit/lookahead_dist", &p->rpp.lookahead_dist},
      {"RegulatedPurePursuit/use_velocity_scaled_lookahead_dist",
       &p->rpp.use_velocity_scaled_lookahead_dist},
      {"RegulatedPurePursuit/lookahead_time", &p->rpp.lookahead_time},
      {"RegulatedPurePursuit/min_lookahead_dist", &p->rpp.min_lookahead_dist},
      {"RegulatedPurePursuit/max_lookahead_dist", &p->rpp.max_lookahead_dist},
      {"RegulatedPurePursuit/use_rotate_to_heading", &p->rpp.use_rotate_to_heading},
      {"RegulatedPurePursuit/rotate_to_heading_min_angle", &p->rpp.rotate_to_heading_min_angle},
      {"RegulatedPurePursuit/use_regulated_linear_velocity_scaling",
       &p->rpp.use_regulated_linear_velocity_scaling},
      {"RegulatedPurePursuit/regulated_linear_scaling_min_radius",
       &p->rpp.regulated_linear_scaling_min_radius},
      {"RegulatedPurePursuit/use_cost_regulated_linear_velocity_scaling",
       &p->rpp.use_cost_regulated_linear_velocity_scaling},
      {"RegulatedPurePursuit/cost_scaling_dist", &p->rpp.cost_scaling_dist},
      {"RegulatedPurePursuit/cost_scaling_gain", &p->rpp.cost_scaling_gain},
      {"RegulatedPurePursuit/regulated_linear_scaling_min_speed",
       &p->rpp.regulated_linear_scaling_min_speed},
      {"RegulatedPurePursuit/approach_velocity_scaling_dist",
       &p->rpp.approach_velocity_scaling_dist},
      {"RegulatedPurePursuit/min_approach_linear_velocity", &p->rpp.min_approach_linear_velocity},
      {"RegulatedPurePursuit/use_collision_detection", &p->rpp.use_collision_detection},
      {"RegulatedPurePursuit/max_allowed_time_to_collision_up_to_carrot",
       &p->rpp.max_allowed_time_to_collision_up_to_carrot},
  };
  for (auto [ns, c] :
       {std::pair<const char*, CostmapNodeParams*>{"global_costmap", &p->global_costmap},
        std::pair<const char*, CostmapNodeParams*>{"local_costmap", &p->local_costmap}}) {
    const std::string n = std::string(ns) + "/";
    const std::vector<ParamRef> per = {
        {n + "global_frame", &c->global_frame},
        {n + "robot_base_frame", &c->robot_base_frame},
        {n + "update_frequency", &c->update_frequency},
        {n + "publish_frequency", &c->publish_frequency},
        {n + "transform_tolerance", &c->transform_tolerance},
        {n + "rolling_window", &c->rolling_window},
        {n + "width", &c->width},
        {n + "height", &c->height},
        {n + "resolution", &c->resolution},
        {n + "static_map", &c->static_map},
        {n + "track_unknown_space", &c->track_unknown_space},
        {n + "obstacle_layer", &c->obstacle_layer},
        {n + "bumper_layer", &c->bumper_layer},
        {n + "inflation_radius", &c->inflation.inflation_radius},
        {n + "cost_scaling_factor", &c->inflation.cost_scaling_factor},
        {n + "obstacle_range", &c->obstacles.obstacle_range},
        {n + "raytrace_range", &c->obstacles.raytrace_range},
        {n + "bumper/keep_time", &c->bumper.keep_time},
        {n + "bumper/mark_width", &c->bumper.mark_width},
        {n + "bumper/mark_depth", &c->bumper.mark_depth},
    };
    t.insert(t.end(), per.begin(), per.end());
  }
  return t;
}

}  // namespace whereami::nav
