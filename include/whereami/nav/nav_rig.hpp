// The navigation core in closed loop on a map, without ROS: what move_base builds (a global
// costmap of the map inflated to where the robot could turn on the spot, a 5 x 5 m rolling
// local costmap holding the walls the laser would mark, A*, DWA or RPP, the supervisor with
// its recoveries) driving a unicycle whose speed lags its commands. Odometry is exact: the
// map frame is the odometry's. nav_trials (tools/) sends it to hundreds of seeded goals in a
// minute; the tests replay the places where it once stalled.
#pragma once

#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "whereami/map/occupancy_grid.hpp"
#include "whereami/nav/astar.hpp"
#include "whereami/nav/controller.hpp"
#include "whereami/nav/layers.hpp"
#include "whereami/nav/nav_params.hpp"
#include "whereami/nav/supervisor.hpp"

namespace whereami::nav {

struct NavRigParams {
  Footprint footprint;  ///< the base's outline, padding included
  /// move_base's parameters (nav_params.hpp's table, the shipped config/nav.yaml's defaults):
  /// the controller, its and the supervisor's settings, both costmaps' inflation and the local
  /// one's size, controller_frequency for the cycle. The planner must be astar (OMPL's time
  /// budget would make runs differ).
  NavNodeParams nav = defaultNavParams();
  double lag = 0.3;  ///< each cycle the speed moves 1 - lag of the way to the command
};

/// A robot's footprint as move_base makes it with `footprint: ""`: the outline of the URDF's
/// collision geometry in base_footprint, grown by `padding` (footprint_padding). Throws
/// std::runtime_error naming the file when it cannot be read or parsed.
Footprint footprintFromUrdfFile(const std::string& path, double padding = 0.01);

/// How one goal went.
struct GoalRun {
  bool reached = false;
  double time = 0.0;           ///< s of sim time from the goal to its end
  double longest_stand = 0.0;  ///< s, see NavRig::drive
  double off = 0.0;            ///< m from the goal where it ended
  int recoveries = 0;
  std::string reason;               ///< why it was not reached
  std::vector<std::string> events;  ///< the supervisor's, each with its time from the goal
};

class NavRig {
 public:
  /// Throws std::invalid_argument on a bad footprint, parameter (named) or lag.
  NavRig(const map::OccupancyGrid& map, const NavRigParams& params);
  ~NavRig();

  /// Put the robot at `pose`, at rest.
  void place(const geometry::Pose2& pose);
  const geometry::Pose2& pose() const { return robot_; }

  /// Drive to `goal` for at most `time_limit` s of sim time. longest_stand: the longest
  /// stretch with the robot below 0.02 m/s while a goal is driven, no recovery runs, it is not
  /// yet within 0.1 m of the goal, and it has not turned 1 rad or more from the heading the
  /// stretch began with (a turn to face the plan is not a stand). `on_cycle`, when given, is
  /// called after every cycle with the command sent.
  GoalRun drive(const geometry::Pose2& goal, double time_limit,
                const std::function<void(const NavRig&, const Twist2& cmd)>& on_cycle = {});

  /// A free pose at least `clearance` m from every wall or unknown cell, with a random
  /// heading, picked by `rng`. Throws std::runtime_error when the map has none.
  geometry::Pose2 randomFreePose(std::mt19937* rng, double clearance);
  /// randomFreePose, at least `min_distance` m from the robot and reachable from it in the
  /// map. Throws std::runtime_error when none is found in 1000 tries.
  geometry::Pose2 randomGoal(std::mt19937* rng, double clearance, double min_distance);

  double now() const { return t_; }
  const Supervisor& supervisor() const { return *sup_; }

 private:
  NavRigParams params_;
  const map::OccupancyGrid& map_;
  std::unique_ptr<LayeredCostmap> global_, local_;
  Costmap static_map_;
  std::unique_ptr<AStarPlanner> astar_;
  std::unique_ptr<LocalController> controller_;
  std::unique_ptr<Supervisor> sup_;
  std::vector<int> goal_cells_;  ///< randomGoal's candidates
  double goal_clearance_ = -1.0;
  geometry::Pose2 robot_;
  Twist2 vel_;
  double t_ = 0.0, cycle_ = 0.1;
};

}  // namespace whereami::nav
