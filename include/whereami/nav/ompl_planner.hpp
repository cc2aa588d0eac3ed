// The `ompl` global planner: sampling-based planning (OMPL 1.5: RRT*, Informed RRT*, PRM*) over
// the robot's poses, each checked with its whole footprint against the costmap, for maps where a
// grid search is slow or a car-like motion model (Dubins, Reeds-Shepp) is wanted. After Nav2's
// smac/OMPL planners and move_base's global_planner interface; OMPL itself: Sucan, Moll and
// Kavraki, "The Open Motion Planning Library", IEEE RAM 2012; RRT* and PRM*: Karaman and
// Frazzoli, IJRR 2011; Informed RRT*: Gammell et al., IROS 2014.
//
// A pose is valid when the footprint's outline there crosses no lethal (or, unless
// allow_unknown, unknown) cell and the centre's cell costs less than lethal_cost (253: the
// centre stays out of inscribed cells, as A*'s). The shortest such path grazes every corner it
// turns round, a cell off, where the localiser's error or a controller cutting the corner
// (regulated pure pursuit) meets the wall. So where there is room the plan is roomy: its
// poses also keep the centre narrowDistance (planner.hpp: where the robot can still turn on the
// spot) from every lethal or unknown cell, but within that distance and two cells of the start
// and the goal (A* penalises the same cells). There is room when a search of the grid finds a
// roomy way at most half as long again as the plain one (and a metre); through a gap narrower
// than twice that distance, or round a long detour, the plain rule applies, and so it does from
// half the budget on for a planner that has found no roomy path by then (a large map: the
// states it has stay valid). The distance transform and the grid searches this takes come out
// of the budget: ~3 ms on the arena, ~100 ms on 1600 x 1200 cells.
//  - "se2": the robot turns on the spot, so a motion between two poses is "turn to face the
//    second, drive straight, turn to its heading"; it is checked pose by pose, no point of the
//    footprint moving more than a cell between two (setStateValidityCheckingResolution), and at
//    every pose returned along it (a validator of our own: OMPL's DiscreteMotionValidator samples
//    evenly, between the returned poses). The returned poses face along the path (the last keeps
//    the goal's yaw), as A*'s, and each vertex's turn is checked as the robot makes it, from the
//    incoming to the outgoing direction.
//  - "dubins" / "reeds_shepp": OMPL's curves of turning_radius (forwards only / either way),
//    checked the same way by OMPL's DiscreteMotionValidator; the returned poses keep the curves'
//    headings. (The Dubins words are computed here: OMPL 1.5.2's own fail an assert now and
//    then on long curves, and Debian's build aborts the process.)
// PRM* uses its roadmap's edges either way, so with "se2" and "dubins" its motions are checked
// both ways. A clear straight (or single-curve) motion to the goal is returned without sampling;
// otherwise the planners refine their path until the budget ends (with simplify, until 80 % of
// it once they have one, the simplifier taking the rest; PRM*, which does not report a path
// before it stops, to the end), so a plan takes most of time_budget.
// Where a robot that turns on the spot cannot turn (facing an obstacle just ahead, in a slot),
// it plans from the first pose straight ahead where it can, and to the last one straight behind
// the goal, and drives the rest. A goal in an obstacle moves to the nearest valid pose within
// default_tolerance; a start in collision (a robot touching a wall) to the nearest valid pose
// within the footprint's circumscribed radius (where it can turn, if there is one), and the path
// still starts where the robot is, its first step unchecked.
//
// Seeding: OMPL draws every generator's seed from one process-wide sequence, whose first seed
// can be set only once, before the first generator exists (ompl::RNG::setSeed). The first
// OmplPlanner made in a process sets it from its `seed` (or leaves OMPL to take the clock when
// 0); later planners cannot change it (seedApplied() says whether theirs is the one in effect,
// processSeed() which one is). A process that makes the same calls in the same order repeats
// its plans only as far as the time budget allows: the planners stop on the clock, so how many
// samples they draw depends on the machine, and PRM* grows its roadmap in a second thread.
// The first planner also turns OMPL's console output (stderr) down to errors: it informs on
// every plan, and warns on every plan that the se2 and dubins spaces are not symmetric.
#pragma once

#include <cstdint>
#include <string>

#include "whereami/nav/planner.hpp"

namespace whereami::nav {

struct OmplParams {
  std::string planner = "rrtstar";  ///< "rrtstar" | "informed_rrtstar" | "prmstar" (OMPL's)
  std::string state_space = "se2";  ///< "se2" (turns on the spot) | "dubins" | "reeds_shepp"
  double turning_radius = 0.5;      ///< m, the curves' radius (dubins, reeds_shepp only)
  double time_budget = 0.5;         ///< s, wall time of one plan: solving, then simplifying
  bool simplify = true;             ///< shorten and smooth the path (OMPL's PathSimplifier)
  double interpolation = 0.0;       ///< m, spacing of the returned poses; <= 0: the resolution
  std::uint32_t seed = 1;           ///< OMPL's process-wide seed, 0: the clock (see above)
  int lethal_cost = 253;            ///< cost (0-255) from which the centre's cell is invalid
  bool allow_unknown = false;       ///< no-information cells count as free
  double default_tolerance = 0.2;   ///< m, a goal in an obstacle may move this far
};

/// Throws std::invalid_argument naming the first field out of range (an unknown planner or
/// state_space, a non-positive time_budget or turning_radius, ...).
void validate(const OmplParams& params);

class OmplPlanner : public GlobalPlanner {
 public:
  /// Validates `params` (std::invalid_argument) and, for the first planner of the process,
  /// seeds OMPL and turns its console messages down to errors.
  explicit OmplPlanner(const OmplParams& params = {});
  const char* name() const override { return "ompl"; }
  /// The path from `start` to `goal` (or the goal moved by default_tolerance) in the costmap's
  /// frame; `cost` is its length (m). `cancel` is polled between OMPL's iterations (from its
  /// worker thread too for PRM*, never two calls at once).
  PlanResult plan(const Costmap& costmap, const Footprint& footprint, const geometry::Pose2& start,
                  const geometry::Pose2& goal, const CancelChecker& cancel = {}) override;

  /// Whether the robot may stand at `pose` (the rule above).
  bool isValid(const Costmap& costmap, const Footprint& footprint,
               const geometry::Pose2& pose) const;

  const OmplParams& params() const { return params_; }
  /// Whether this planner's seed is the process's (false: an earlier planner's is in effect).
  bool seedApplied() const { return seed_applied_; }
  /// The first seed of OMPL's sequence in this process (pass it as `seed` to repeat a run).
  static std::uint32_t processSeed();

 private:
  OmplParams params_;
  bool seed_applied_ = false;
};

}  // namespace whereami::nav
