// 8-connected A* on a costmap, cost-aware as ROS global_planner: a step into a cell of cost c
// costs its length (cells) times (neutral_cost + cost_factor * c); cells of cost >=
// lethal_cost are walls, and cells where the robot could not turn on the spot (nearer an
// obstacle than narrowDistance: cost at or above clearanceCost of that distance) cost
// narrow_penalty more, so a path squeezes past an obstacle only where there is no roomier way
// (a robot whose body reaches far ahead of its axle, like the alternative, sweeps that radius
// when it turns at a corner). The heuristic (octile distance times neutral_cost) is admissible
// and consistent, so the path is optimal in that metric (a test checks it against Dijkstra).
// The path is then shortened by line-of-sight shortcuts that are no costlier in the same metric
// and keep the footprint clear, and given headings along its tangents.
// A goal in an obstacle moves to the cheapest free cell within default_tolerance.
#pragma once

#include <cstdint>
#include <vector>

#include "whereami/nav/planner.hpp"
#include "whereami/util/radix_heap.hpp"

namespace whereami::nav {

struct AStarParams {
  double neutral_cost = 50.0;         ///< cost of a step through a free cell (global_planner's)
  double cost_factor = 3.0;           ///< weight of the cell's cost
  int lethal_cost = 253;              ///< cells of this cost or more are not entered
  double default_tolerance = 0.2;     ///< m, a goal in an obstacle may move this far
  bool allow_unknown = false;         ///< plan through no-information cells (as free)
  bool smooth = true;                 ///< shortcut the grid path
  double narrow_penalty = 1000.0;     ///< extra cost of a cell where the robot could not turn
  double inflation_radius = 0.3;      ///< m, the costmap's (for clearanceCost)
  double cost_scaling_factor = 10.0;  ///< the costmap's (for clearanceCost)
};

class AStarPlanner : public GlobalPlanner {
 public:
  explicit AStarPlanner(const AStarParams& params = {}) : params_(params) {}
  const char* name() const override { return "astar"; }
  PlanResult plan(const Costmap& costmap, const Footprint& footprint, const geometry::Pose2& start,
                  const geometry::Pose2& goal, const CancelChecker& cancel = {}) override;

  /// The grid search alone: the optimal path of cells from `start` to `goal` (indices into
  /// the costmap), entering only passable cells (cost below lethal_cost; near the start, within
  /// `escape_cells`, any cell that is not lethal, so a robot that ended up close to a wall can
  /// leave). Empty when there is none; `cost` gets the path's cost.
  std::vector<int> search(const Costmap& costmap, int start, int goal, double escape_cells,
                          double* cost, const CancelChecker& cancel = {}) const;
  /// The cost of entering a cell of cost `c`, per cell of length.
  double cellWeight(std::uint8_t c) const;
  /// Set the cost above which a cell counts as narrow (see clearanceCost).
  void setNarrowFrom(int cost) { narrow_from_ = cost; }

  const AStarParams& params() const { return params_; }

 private:
  AStarParams params_;
  int narrow_from_ = 256;  ///< never, until plan() sets it from the footprint
  // Search buffers, kept between calls (a plan allocates nothing once warmed up).
  // One record per cell, so a neighbour's state is one cache line away, not four (on a
  // 1600 x 1200 grid the search is bound by those misses).
  struct Node {
    float g;
    int parent;
    std::uint32_t visited;  ///< generation stamp: reached
    std::uint32_t closed;   ///< generation stamp: expanded
  };
  mutable std::vector<Node> nodes_;
  mutable std::uint32_t generation_ = 0;
  mutable util::RadixHeap<int> open_;  ///< the open list (cells), kept between calls
};

}  // namespace whereami::nav
