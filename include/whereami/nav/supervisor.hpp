// The navigation supervisor: a small explicit state machine over a global planner, a local
// controller and the two costmaps, free of ROS. Per control cycle the node hands it where the
// robot is (or why that is unknown) and sends the velocity it returns.
//
//   idle --goal--> planning --plan--> controlling --arrived--> succeeded
//                     |  ^                 |
//      no plan for    |  |  done           | no valid command for controller_patience, no
//      planner_patience  |                 | progress (oscillation_distance in
//                     v  |                 v oscillation_timeout), or a bump
//                   recovering: clear costmaps -> rotate -> back up -> clear all costmaps
//                     |
//                     v sequence exhausted, or the goal has no path even in the map
//                   aborted (with the reason)
//
// A goal that cannot be reached in the map itself (a closed room) aborts at once: no recovery
// can open a wall. A bump (the bumper layer marks what was touched) backs the robot off and
// replans, outside the recovery sequence. Progress is ON by default, unlike move_base's
// oscillation check: a robot never sits stuck in silence.
//
// Planning runs through an AsyncPlanner: in the node, in a thread of its own (as move_base's
// planner thread), so a planner that takes its time (OMPL's budget) never holds up the control
// cycle. The cycle hands it a copy of the global costmap and takes the plan when it is ready;
// meanwhile the robot follows the plan it has, or stands still in `planning` when it has none.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/nav/controller.hpp"
#include "whereami/nav/layers.hpp"
#include "whereami/nav/planner.hpp"

namespace whereami::nav {

enum class NavState { kIdle, kPlanning, kControlling, kRecovering, kSucceeded, kAborted };
const char* toString(NavState state);

enum class RecoveryKind { kClearCostmaps, kRotate, kBackUp, kClearAll, kBackOff };
const char* toString(RecoveryKind kind);

struct SupervisorParams {
  double controller_frequency = 10.0;  ///< Hz, the control cycle (Table 3)
  double planner_frequency = 1.0;      ///< Hz, replanning while driving (0: only when needed)
  double planner_patience = 5.0;       ///< s without a valid plan before recovering
  double controller_patience = 5.0;    ///< s without a valid command before recovering
  double oscillation_timeout = 10.0;   ///< s to move oscillation_distance (ON by default; <= 0 off)
  double oscillation_distance = 0.2;   ///< m
  bool recovery_behavior_enabled = true;
  bool clearing_rotation_allowed = true;
  double conservative_reset_dist = 3.0;  ///< m, the first clearing keeps marks nearer than this
  double backup_distance = 0.25;         ///< m, the back-up recovery and a bump's back-off
  double backup_speed = 0.1;             ///< m/s
  double recovery_rotation_speed = 1.0;  ///< rad/s
  double progress_reset_distance = 1.0;  ///< m of plan shortened that re-arms the recoveries
  int max_bumps = 5;                     ///< contacts per goal before aborting
  double bump_debounce = 1.0;            ///< s, contacts closer together are one bump
  double localisation_timeout = 5.0;  ///< s without a robot pose (stopped at once) before aborting
  /// A correction of the localiser (map -> odom) that moves the robot's pose by more than this
  /// (m), or turns it by more than localisation_jump_angle (rad), means the marks the laser and
  /// the bumper made in the global costmap were placed under a pose now known wrong (a
  /// relocalisation, a kidnapped robot): they are forgotten, with the laser's in the local
  /// costmap (the odometry may have jumped too), and the plan is made again. <= 0: off.
  double localisation_jump_distance = 0.5;
  double localisation_jump_angle = 0.5;
  double default_tolerance = 0.2;  ///< m, the planner's: a goal in an obstacle may move
  GoalTolerance tolerance;
  VelocityLimits limits;
};
void validate(const SupervisorParams& params);

/// What the node knows this cycle.
struct CycleInput {
  double now = 0.0;      ///< s
  bool pose_ok = false;  ///< false: `problem` says why (no tf, stale tf, ...)
  std::string problem;
  geometry::Pose2 robot_global;  ///< base in the global (map) frame
  geometry::Pose2 robot_local;   ///< base in the local costmap's frame (odom)
  Twist2 velocity;               ///< measured
  bool sensors_ok = true;        ///< false: `problem` says why (the laser went silent)
};

struct CycleOutput {
  Twist2 cmd;
  bool driving = false;  ///< a goal is active (send cmd; when false, send zero once)
};

/// A global planner run in a thread of its own, or (`threaded` false) in the caller's, where
/// request() plans before it returns (closed loops that must repeat exactly). A request carries
/// its own copy of the costmap and footprint, so they may change while it is planned. A new
/// request, cancel() and shutdown() stop the plan in progress (through the planner's cancel
/// checker) and drop its result: only the newest request's result is ever handed out.
class AsyncPlanner {
 public:
  struct Request {
    std::shared_ptr<const Costmap> costmap;
    Footprint footprint;
    geometry::Pose2 start, goal;
  };

  /// `planner` is the caller's and must outlive this.
  AsyncPlanner(GlobalPlanner* planner, bool threaded);
  ~AsyncPlanner();  ///< shutdown()
  AsyncPlanner(const AsyncPlanner&) = delete;
  AsyncPlanner& operator=(const AsyncPlanner&) = delete;

  void request(Request request);
  void cancel();
  /// The newest request's result, once: false while it is being planned (after waiting up to
  /// `wait` s for it), and when there is none.
  bool take(PlanResult* result, double wait = 0.0);
  /// The newest request is still being planned.
  bool planning() const;
  /// Stop the plan in progress and join the thread (when it returns, the planner is not in
  /// use); a request after it is answered at once, without a plan.
  void shutdown();
  bool threaded() const { return threaded_; }

 private:
  void run();
  bool planningLocked() const;

  GlobalPlanner* planner_;
  const bool threaded_;
  mutable std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::optional<Request> pending_;    ///< guarded by mutex_
  std::optional<PlanResult> result_;  ///< guarded by mutex_
  std::uint64_t running_ = 0;         ///< the generation being planned (0: none), mutex_
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class Supervisor {
 public:
  /// The costmaps, planner and controller are the caller's and must outlive the supervisor.
  /// `static_costmap` is the map alone, inflated: the reachability check of a goal.
  /// `plan_in_thread`: plan in a thread of the supervisor's own (the node), not in step().
  Supervisor(const SupervisorParams& params, GlobalPlanner* planner, LocalController* controller,
             LayeredCostmap* global_costmap, LayeredCostmap* local_costmap,
             const Costmap* static_costmap, bool plan_in_thread = false);

  /// Validate and take a new goal (global frame), pre-empting any active one. False (and
  /// `why`) when it is refused: non-finite, outside the map, in an obstacle beyond
  /// default_tolerance. The previous goal, if any, ends as pre-empted.
  bool setGoal(const geometry::Pose2& goal, double now, std::string* why);
  /// Stop and forget the goal (a cancel); a plan in progress is dropped.
  void cancel();
  /// The robot touched something at `contact_in_base` (base frame) at `now`.
  void onContact(const Point2& contact_in_base, double now);
  /// The node replaced the map: replan.
  void onMapChanged();
  /// Watch the localiser's correction (map -> odom, from the cycle's two poses) for a jump
  /// (see SupervisorParams::localisation_jump_distance); on one, clear the marks and replan.
  /// Called every cycle with a pose, goal or none, before the costmaps are updated. True on a
  /// jump.
  bool watchLocalisation(const CycleInput& in);

  CycleOutput step(const CycleInput& in);

  NavState state() const { return state_; }
  bool active() const {
    return state_ == NavState::kPlanning || state_ == NavState::kControlling ||
           state_ == NavState::kRecovering;
  }
  const std::string& reason() const { return reason_; }  ///< the last abort's (or failure's)
  std::string recovery() const;                          ///< the running recovery ("" none)
  std::string recoveryReason() const;                    ///< why it started ("" none)
  const Path& plan() const { return plan_; }             ///< global frame
  const Path& localPlan() const { return local_plan_; }  ///< local frame
  const geometry::Pose2& goal() const { return goal_; }
  int recoveriesRun() const { return recoveries_run_; }
  int bumps() const { return bumps_; }
  /// Messages for the log since the last call (state changes, recoveries, aborts).
  std::vector<std::string> takeEvents();
  const SupervisorParams& params() const { return params_; }
  /// A plan has been requested and not yet come back.
  bool planPending() const { return plan_pending_; }

 private:
  enum class PlanUpdate { kNone, kNew, kFailed };
  void event(const std::string& text) { events_.push_back(text); }
  void abort(const std::string& why);
  void startRecovery(const std::string& why, const CycleInput& in);
  bool runRecovery(const CycleInput& in, Twist2* cmd);  ///< true while it goes on
  void requestPlan(const CycleInput& in);
  /// Take the planner's answer if it has come (waiting up to `wait` s for it).
  PlanUpdate takePlan(const CycleInput& in, double wait);
  void dropPlanRequest();
  bool goalReachableInMap(const geometry::Pose2& from, std::string* why);
  void resetProgress(const CycleInput& in);

  SupervisorParams params_;
  LocalController* controller_;
  LayeredCostmap* global_;
  LayeredCostmap* local_;
  const Costmap* static_;
  GoalApproach approach_;

  NavState state_ = NavState::kIdle;
  geometry::Pose2 goal_, goal_used_;
  std::string reason_, failure_;
  Path plan_, local_plan_;
  std::size_t plan_index_ = 0;  ///< where along plan_ the robot was last cycle
  double goal_time_ = 0.0, last_plan_ok_ = 0.0, last_plan_try_ = -1e9, last_control_ok_ = 0.0;
  bool replan_now_ = true;
  bool plan_pending_ = false;
  bool reachable_checked_ = false;
  // arrival: the goal is declared once the robot is at rest within both tolerances
  static constexpr double kRestSpeed = 0.01;     ///< m/s
  static constexpr double kRestYawRate = 0.02;   ///< rad/s
  static constexpr double kSettleTimeout = 2.0;  ///< s
  double settle_start_ = -1.0;  ///< when it first stood within both tolerances (< 0: not)
  // progress
  geometry::Pose2 progress_pose_;
  double progress_time_ = 0.0;
  double remaining_at_recovery_ = INFINITY;
  double last_pose_time_ = -1.0;
  // the localiser's correction, for jumps
  bool have_odom_in_map_ = false;
  geometry::Pose2 odom_in_map_;
  // recoveries
  std::vector<RecoveryKind> sequence_;
  std::size_t next_recovery_ = 0;
  bool recovery_fresh_ = false;  ///< the running recovery has not seen a cycle yet
  RecoveryKind running_ = RecoveryKind::kClearCostmaps;
  geometry::Pose2 recovery_start_;
  double recovery_turned_ = 0.0, recovery_last_yaw_ = 0.0, recovery_started_ = 0.0;
  bool pending_bump_ = false;
  int recoveries_run_ = 0, bumps_ = 0;
  double last_bump_ = -1e9;
  std::vector<std::string> events_;
  AsyncPlanner planning_;  ///< last: its thread is joined before anything else goes
};

}  // namespace whereami::nav
