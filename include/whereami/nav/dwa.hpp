// A DWA-style sampling controller (after ROS dwa_local_planner, with its parameter names):
// velocities reachable within one control period are sampled, each rolled out for sim_time
// with the footprint checked on the local costmap at every step, and scored
//   path_distance_bias * (distance of the end point from the plan, m; straight)
// + goal_distance_bias * (distance of the end point to the local goal the plan's way, m: to a
//                          plan cell along free cells, then what is left of the plan from it)
// + path_distance_bias * (distance of the point forward_point_distance ahead from the plan, m)
// + occdist_scale * (highest cost under the footprint along the rollout)
// + twirling_scale * |w|.
// A rollout is admissible (Fox, Burgard & Thrun 1997) while its footprint, grown by half a cell
// (what the outline's rasterisation may miss), stays off lethal and unknown cells for as long
// as stopping from it takes (one period, then braking); a collision later cuts it short there,
// where it is scored, and such a rollout is chosen only when no whole one is free. A robot that
// already touches something (pushed by a bump) may take any rollout that never gets deeper in
// and comes out: else it could never move again. The distance to the local goal comes from
// Dijkstra on the costmap seeded at every plan cell in the window with the plan's length left
// from it (base_local_planner's MapGrid seeds the local goal alone, and scores a way the plan
// does not take as progress). The search reaches cells nearer a lethal one than half the
// footprint's width but does not go on through them: a gap the robot cannot pass (two walls
// not quite meeting) is not a way. The distances are read between cell centres (bilinear), so a
// short rollout scores the few centimetres it covers. When the plan leaves
// more than rotate_to_heading_angle off the heading, the robot first turns on the spot (if the
// turn is clear); near the goal the speed is bounded so it can stop there.
#pragma once

#include <cstdint>
#include <vector>

#include "whereami/map/distance_transform.hpp"
#include "whereami/nav/controller.hpp"
#include "whereami/util/radix_heap.hpp"

namespace whereami::nav {

struct DwaParams {
  VelocityLimits limits;
  double sim_time = 1.5;                 ///< s, rollout horizon
  double sim_granularity = 0.025;        ///< m, step between footprint checks along a rollout
  double angular_sim_granularity = 0.1;  ///< rad, the same for turning
  int vx_samples = 8;
  int vth_samples = 21;
  double path_distance_bias = 32.0;
  double goal_distance_bias = 24.0;
  double occdist_scale = 0.02;
  double forward_point_distance = 0.325;  ///< m
  double twirling_scale = 0.0;
  double rotate_to_heading_angle = 0.8;  ///< rad, turn on the spot first beyond this
  double lookahead = 0.6;                ///< m along the plan for the heading check
  /// The local costmap's inflation, to tell a cell's clearance from its cost (clearanceCost):
  /// not parameters of their own, shareSettings copies them (as A*'s).
  double inflation_radius = 0.3;      ///< m
  double cost_scaling_factor = 10.0;  ///< 1/m
};
void validate(const DwaParams& params);

class DwaController : public LocalController {
 public:
  explicit DwaController(const DwaParams& params);
  const char* name() const override { return "dwa"; }
  ControlResult computeVelocity(const ControlInput& in) override;

  /// The rollout of (v, w) from `pose` for sim_time (poses every step).
  Path rollout(const geometry::Pose2& pose, const Twist2& cmd) const;

 private:
  struct Seed {
    int cell;
    float distance;  ///< m, where the search starts from at this cell
  };
  /// Dijkstra distances (m) over cells with cost below kInscribed from the seed cells (each
  /// starting at its own distance); cells not reached hold a large value.
  void distanceGrid(const Costmap& costmap, const std::vector<Seed>& seeds,
                    std::vector<float>* out);

  DwaParams params_;
  std::vector<float> path_dist_, goal_dist_;
  std::vector<Seed> seeds_;                ///< the goal distances' seeds, kept between cycles
  std::vector<std::uint8_t> narrow_, seeded_;  ///< per cell, kept between cycles
  std::vector<std::uint8_t> on_path_;      ///< the plan's cells, kept between cycles
  map::DistanceTransform path_transform_;  ///< the distance to them, kept between cycles
  struct Reached {
    int cell;
    float distance;  ///< when it was pushed (a later, shorter one makes this entry stale)
  };
  mutable util::RadixHeap<Reached> open_;  ///< distanceGrid's, kept between cycles
};

}  // namespace whereami::nav
