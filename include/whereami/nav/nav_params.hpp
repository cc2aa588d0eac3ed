// Every parameter of the navigation node (run as `move_base`), by its ROS name, in one table:
// the node reads the parameter server through it, and a unit test checks config/nav.yaml
// against it (the same names, the built-in defaults), so the shipped file, the node and the
// docs cannot drift. Names are move_base's and costmap_2d's where one exists (per costmap
// under global_costmap/ and local_costmap/), global_planner's under GlobalPlanner/ and
// dwa_local_planner's under DWAPlannerROS/. Defaults: the paper's Table 3 where it has a value.
#pragma once

#include <cstddef>
#include <string>
#include <variant>
#include <vector>

#include "whereami/nav/astar.hpp"
#include "whereami/nav/dwa.hpp"
#include "whereami/nav/layers.hpp"
#include "whereami/nav/ompl_planner.hpp"
#include "whereami/nav/rpp.hpp"
#include "whereami/nav/supervisor.hpp"

namespace whereami::nav {

struct CostmapNodeParams {
  std::string global_frame;  ///< the costmap's frame
  std::string robot_base_frame = "base_footprint";
  double update_frequency = 20.0;    ///< Hz (Table 3)
  double publish_frequency = 20.0;   ///< Hz (Table 3)
  double transform_tolerance = 0.2;  ///< s, older tf is stale (Table 3)
  bool rolling_window = false;       ///< follow the robot (local costmap)
  double width = 0.0;                ///< m, rolling window (0: the map's)
  double height = 0.0;               ///< m
  double resolution = 0.05;          ///< m / cell, rolling window (the map's otherwise)
  bool static_map = true;            ///< a static layer from the map
  bool track_unknown_space = true;   ///< unknown map cells stay unknown
  bool obstacle_layer = true;        ///< a laser obstacle layer
  bool bumper_layer = true;          ///< a bumper layer
  InflationParams inflation;         ///< inflation_radius 0.3 (Table 3)
  ObstacleParams obstacles;          ///< obstacle_range 8, raytrace_range 10 (Table 3)
  BumperParams bumper;
};

struct NavNodeParams {
  SupervisorParams supervisor;
  CostmapNodeParams global_costmap;
  CostmapNodeParams local_costmap;
  std::string planner = "astar";   ///< astar | ompl
  std::string controller = "dwa";  ///< dwa | rpp
  AStarParams astar;
  OmplParams ompl;    ///< under OMPL/ (default_tolerance, allow_unknown: A*'s)
  int ompl_seed = 1;  ///< OMPL/seed
  DwaParams dwa;
  RppParams rpp;                    ///< under RegulatedPurePursuit/ (limits: the top level's)
  std::string footprint;            ///< "[[x, y], ...]" ("" : from robot_description)
  double robot_radius = 0.0;        ///< m, > 0: a round footprint instead
  double footprint_padding = 0.01;  ///< m added around the footprint (costmap_2d's)
  std::string scan_topic = "scan";
  double expected_scan_rate = 2.0;          ///< Hz, slower than this: the laser is silent (0: off)
  std::string contacts_topic = "contacts";  ///< whereami/Contacts ("" : no bumper input)
};

NavNodeParams defaultNavParams();

/// Copy what several parts share from where the table reads it: the velocity limits (top
/// level) into the supervisor and RPP, GlobalPlanner/default_tolerance and allow_unknown into
/// the supervisor's goal check and OMPL, the costmaps' inflation into A*'s clearance rule,
/// RPP's proximity rule and the DWA's narrow cells.
void shareSettings(NavNodeParams* params);

/// Throws std::invalid_argument naming the offending parameter.
void validate(const NavNodeParams& params);

/// One parameter: its ROS name (private, ~, with slashes) and the field it sets.
struct ParamRef {
  std::string name;
  std::variant<double*, int*, bool*, std::string*> field;
};

/// The table over `params` (pointers into it: keep it alive while using the table).
std::vector<ParamRef> paramTable(NavNodeParams* params);

}  // namespace whereami::nav
