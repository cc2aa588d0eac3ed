// Global planners: a costmap, a start and a goal in, a collision-free path out (Nav2's
// createPlan(start, goal, cancel_checker), without a node). Implementations: astar.hpp
// (default) and ompl_planner.hpp.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/nav/costmap.hpp"
#include "whereami/nav/footprint.hpp"

namespace whereami::nav {

using Path = std::vector<geometry::Pose2>;  ///< poses in the costmap's frame, start first

struct PlanResult {
  bool ok = false;
  Path path;
  double cost = 0.0;          ///< the planner's own path cost (A*: its cost units)
  geometry::Pose2 goal_used;  ///< the goal planned to (moved by default_tolerance if needed)
  std::string reason;         ///< why there is no plan (ok false)
};

/// Returns true when the caller wants the planner to stop (a new goal, shutdown).
using CancelChecker = std::function<bool()>;

class GlobalPlanner {
 public:
  virtual ~GlobalPlanner() = default;
  virtual const char* name() const = 0;
  virtual PlanResult plan(const Costmap& costmap, const Footprint& footprint,
                          const geometry::Pose2& start, const geometry::Pose2& goal,
                          const CancelChecker& cancel = {}) = 0;
};

/// The inflated cost (costmap_2d's formula) at `distance` from an obstacle: cells costing
/// this or more are nearer than that. Beyond the inflation radius the costmap cannot tell
/// distances apart: then every inflated cell (cost >= 1) counts as nearer.
std::uint8_t clearanceCost(double distance, double inscribed_radius, double inflation_radius,
                           double cost_scaling_factor);

/// How near an obstacle a robot's centre may come and still turn on the spot: the
/// circumscribed radius, plus a cell and a half for the grid (distances run between cell
/// centres) and the controller's own margin. A* penalises cells nearer than this.
double narrowDistance(const Footprint& footprint, double resolution);

/// The inflation radius a global costmap needs for that (Nav2 advises at least the
/// circumscribed radius): `configured`, or narrowDistance plus a cell when that is more.
double planningInflationRadius(const Footprint& footprint, double resolution, double configured);

/// Headings along the path's tangents (the last pose keeps the goal's yaw).
void setHeadings(Path* path, double goal_yaw);

/// Total length (m) of the path's xy polyline.
double pathLength(const Path& path);

}  // namespace whereami::nav
