// Every parameter of the ekf node, by its ROS name, in one table: the node reads the
// parameter server through it, and a unit test checks config/ekf.yaml against it (the same
// names, the built-in defaults), so the shipped file, the node and the docs cannot drift.
#pragma once

#include <cstddef>
#include <string>
#include <variant>
#include <vector>

#include "whereami/ekf/ekf_localiser.hpp"
#include "whereami/geometry/pose2.hpp"

namespace whereami::ekf {

/// The node's own settings around the localiser's.
struct EkfNodeParams {
  EkfLocaliserParams localiser;
  std::string global_frame_id = "map";           ///< frame of the map and the estimate
  std::string odom_frame_id = "odom";            ///< frame of the wheel odometry
  std::string base_frame_id = "base_footprint";  ///< the robot's base
  bool publish_tf = true;              ///< publish map->odom (off beside another localiser)
  double transform_tolerance = 0.1;    ///< s, map->odom is post-dated by this
  bool use_map_topic = true;           ///< subscribe to map (else call static_map)
  bool first_map_only = false;         ///< ignore maps after the first
  std::string world;                   ///< world file listing the landmarks ("" none)
  double laser_min_range = -1.0;       ///< m, beams nearer are dropped (<= 0: the scan's)
  double laser_max_range = -1.0;       ///< m, beams at or beyond are dropped (<= 0: the scan's)
  double initial_pose_x = 0.0;         ///< m
  double initial_pose_y = 0.0;         ///< m
  double initial_pose_a = 0.0;         ///< rad
  std::string initial_pose_world;      ///< world file whose spawn is the initial pose ("" none)
  double initial_cov_xx = 0.25;        ///< m^2
  double initial_cov_yy = 0.25;        ///< m^2
  double initial_cov_aa = 0.06853892;  ///< rad^2, (pi/12)^2
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const EkfNodeParams& params);

/// One parameter: its ROS name (private, ~) and the field it sets.
struct ParamRef {
  std::string name;
  std::variant<double*, int*, bool*, std::size_t*, std::string*> field;
};

/// The table over `params` (pointers into it: keep it alive while using the table).
std::vector<ParamRef> paramTable(EkfNodeParams* params);

}  // namespace whereami::ekf
