#include "whereami/nav/supervisor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <stdexcept>
#include <utility>

namespace whereami::nav {
namespace {

std::string fmt(const char* format, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

bool finitePose(const geometry::Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

geometry::Pose2 globalToLocal(const CycleInput& in) {
  // local <- global = (local <- base) (global <- base)^-1
  return in.robot_local.compose(in.robot_global.inverse());
}

}  // namespace

const char* toString(NavState s) {
  switch (s) {
    case NavState::kIdle:
      return "idle";
    case NavState::kPlanning:
      return "planning";
    case NavState::kControlling:
      return "controlling";
    case NavState::kRecovering:
      return "recovering";
    case NavState::kSucceeded:
      return "succeeded";
    case NavState::kAborted:
      return "aborted";
  }
  return "unknown";
}

const char* toString(RecoveryKind k) {
  switch (k) {
    case RecoveryKind::kClearCostmaps:
      return "clear_costmaps";
    case RecoveryKind::kRotate:
      return "rotate";
    case RecoveryKind::kBackUp:
      return "back_up";
    case RecoveryKind::kClearAll:
      return "clear_all_costmaps";
    case RecoveryKind::kBackOff:
      return "back_off";
  }
  return "unknown";
}

void validate(const SupervisorParams& p) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string(name) + " must be > 0");
  };
  positive(p.controller_frequency, "controller_frequency");
  if (!(p.planner_frequency >= 0.0)) throw std::invalid_argument("planner_frequency must be >= 0");
  positive(p.planner_patience, "planner_patience");
  positive(p.controller_patience, "controller_patience");
  if (!std::isfinite(p.oscillation_timeout)) {
    throw std::invalid_argument("oscillation_timeout must be finite");
  }
  if (!(p.oscillation_distance >= 0.0)) {
    throw std::invalid_argument("oscillation_distance must be >= 0");
  }
  positive(p.conservative_reset_dist, "conservative_reset_dist");
  if (!(p.backup_distance >= 0.0)) throw std::invalid_argument("backup_distance must be >= 0");
  positive(p.backup_speed, "backup_speed");
  positive(p.recovery_rotation_speed, "recovery_rotation_speed");
  positive(p.progress_reset_distance, "progress_reset_distance");
  if (p.max_bumps < 1) throw std::invalid_argument("max_bumps must be >= 1");
  if (!(p.bump_debounce >= 0.0)) throw std::invalid_argument("bump_debounce must be >= 0");
  positive(p.localisation_timeout, "localisation_timeout");
  if (!std::isfinite(p.localisation_jump_distance) || !std::isfinite(p.localisation_jump_angle)) {
    throw std::invalid_argument("localisation_jump_distance and _angle must be finite");
  }
  if (!(p.default_tolerance >= 0.0)) throw std::invalid_argument("default_tolerance must be >= 0");
  positive(p.tolerance.xy_goal_tolerance, "xy_goal_tolerance");
  positive(p.tolerance.yaw_goal_tolerance, "yaw_goal_tolerance");
  validate(p.limits);
}

AsyncPlanner::AsyncPlanner(GlobalPlanner* planner, bool threaded)
    : planner_(planner), threaded_(threaded) {
  if (threaded_) thread_ = std::thread([this] { run(); });
}

AsyncPlanner::~AsyncPlanner() { shutdown(); }

void AsyncPlanner::request(Request request) {
  if (!threaded_ || stop_) {
    const std::uint64_t generation = ++generation_;
    PlanResult r;
    if (stop_) {
      r.reason = "the planner has shut down";
    } else {
      r = planner_->plan(*request.costmap, request.footprint, request.start, request.goal);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (generation == generation_) result_ = std::move(r);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++generation_;
    pending_ = std::move(request);
    result_.reset();
  }
  wake_.notify_one();
}

void AsyncPlanner::cancel() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++generation_;
  pending_.reset();
  result_.reset();
}

bool AsyncPlanner::planningLocked() const {
  return pending_.has_value() || (running_ != 0 && running_ == generation_);
}

bool AsyncPlanner::planning() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return planningLocked();
}

bool AsyncPlanner::take(PlanResult* result, double wait) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!result_ && wait > 0.0) {
    done_.wait_for(lock, std::chrono::duration<double>(wait),
                   [&] { return result_.has_value() || !planningLocked(); });
  }
  if (!result_) return false;
  *result = std::move(*result_);
  result_.reset();
  return true;
}

void AsyncPlanner::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    ++generation_;
    pending_.reset();
    result_.reset();
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void AsyncPlanner::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || pending_.has_value(); });
    if (stop_) return;
    const Request request = std::move(*pending_);
    pending_.reset();
    const std::uint64_t generation = generation_;
    running_ = generation;
    lock.unlock();
    PlanResult r = planner_->plan(*request.costmap, request.footprint, request.start, request.goal,
                                  [&] { return stop_ || generation_ != generation; });
    lock.lock();
    running_ = 0;
    if (!stop_ && generation_ == generation) result_ = std::move(r);
    done_.notify_all();
  }
}

Supervisor::Supervisor(const SupervisorParams& params, GlobalPlanner* planner,
                       LocalController* controller, LayeredCostmap* global_costmap,
                       LayeredCostmap* local_costmap, const Costmap* static_costmap,
                       bool plan_in_thread)
    : params_(params),
      controller_(controller),
      global_(global_costmap),
      local_(local_costmap),
      static_(static_costmap),
      approach_(params.tolerance),
      planning_(planner, plan_in_thread) {
  validate(params_);
  if (params_.recovery_behavior_enabled) {
    sequence_.push_back(RecoveryKind::kClearCostmaps);
    if (params_.clearing_rotation_allowed) sequence_.push_back(RecoveryKind::kRotate);
    sequence_.push_back(RecoveryKind::kBackUp);
    sequence_.push_back(RecoveryKind::kClearAll);
    if (params_.clearing_rotation_allowed) sequence_.push_back(RecoveryKind::kRotate);
  }
}

std::vector<std::string> Supervisor::takeEvents() {
  std::vector<std::string> out;
  out.swap(events_);
  return out;
}

std::string Supervisor::recovery() const {
  return state_ == NavState::kRecovering ? toString(running_) : "";
}

std::string Supervisor::recoveryReason() const {
  return state_ == NavState::kRecovering ? failure_ : "";
}

bool Supervisor::setGoal(const geometry::Pose2& goal, double now, std::string* why) {
  auto refuse = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!finitePose(goal)) return refuse("the goal is not finite (NaN or inf)");
  const Costmap& cm = global_->costmap();
  int gx, gy;
  if (!cm.worldToCell(goal.x, goal.y, &gx, &gy)) {
    return refuse(fmt("the goal (%.2f, %.2f) is outside the map", goal.x, goal.y));
  }
  // In the map's own walls beyond default_tolerance: no planner will get there.
  if (static_ && !static_->empty()) {
    const double res = static_->resolution();
    const int reach = static_cast<int>(std::ceil(params_.default_tolerance / res));
    bool free_near = false;
    int sx, sy;
    if (static_->worldToCell(goal.x, goal.y, &sx, &sy)) {
      for (int y = sy - reach; y <= sy + reach && !free_near; ++y) {
        for (int x = sx - reach; x <= sx + reach && !free_near; ++x) {
          if (!static_->contains(x, y) || static_->at(x, y) >= kInscribed) continue;
          double cx, cy;
          static_->cellCentre(x, y, &cx, &cy);
          free_near = std::hypot(cx - goal.x, cy - goal.y) <= params_.default_tolerance;
        }
      }
    }
    if (!free_near) {
      const std::uint8_t c = static_->get(sx, sy, kNoInformation);
      return refuse(fmt(c == kNoInformation
                            ? "the goal (%.2f, %.2f) is in unknown space of the map"
                            : "the goal (%.2f, %.2f) is in an obstacle of the map (no free cell "
                              "within default_tolerance %.2f m)",
                        goal.x, goal.y, params_.default_tolerance));
    }
  }
  if (active()) event("goal pre-empted by a new one");
  dropPlanRequest();
  goal_ = goal;
  goal_used_ = goal;
  goal_time_ = now;
  last_plan_ok_ = now;
  last_control_ok_ = now;
  last_plan_try_ = -1e9;
  replan_now_ = true;
  reachable_checked_ = false;
  plan_.clear();
  local_plan_.clear();
  reason_.clear();
  failure_.clear();
  next_recovery_ = 0;
  recoveries_run_ = 0;
  bumps_ = 0;
  last_bump_ = -1e9;
  pending_bump_ = false;
  remaining_at_recovery_ = INFINITY;
  progress_time_ = now;
  last_pose_time_ = now;
  approach_.reset();
  settle_start_ = -1.0;
  controller_->reset();
  state_ = NavState::kPlanning;
  event(fmt("new goal (%.2f, %.2f, %.2f)", goal.x, goal.y, goal.yaw));
  return true;
}

void Supervisor::cancel() {
  if (active()) event("goal cancelled");
  dropPlanRequest();
  state_ = NavState::kIdle;
  plan_.clear();
  local_plan_.clear();
}

void Supervisor::onContact(const Point2& contact_in_base, double now) {
  (void)contact_in_base;
  if (!active()) return;
  // The same touch, still pressing while the back-off brakes (contact flickers as the robot
  // is pushed back): not a new bump.
  if (now - last_bump_ < params_.bump_debounce) {
    last_bump_ = now;
    return;
  }
  last_bump_ = now;
  ++bumps_;
  if (bumps_ > params_.max_bumps) {
    abort("the robot touched obstacles " + std::to_string(bumps_) +
          " times on the way to this goal");
    return;
  }
  pending_bump_ = true;
}

void Supervisor::onMapChanged() {
  dropPlanRequest();
  replan_now_ = true;
  reachable_checked_ = false;
}

void Supervisor::abort(const std::string& why) {
  dropPlanRequest();
  reason_ = why;
  state_ = NavState::kAborted;
  plan_.clear();
  local_plan_.clear();
  event("aborted: " + why);
}

bool Supervisor::watchLocalisation(const CycleInput& in) {
  if (!in.pose_ok) return false;
  // map <- odom = (map <- base) (odom <- base)^-1
  const geometry::Pose2 odom_in_map = in.robot_global.compose(in.robot_local.inverse());
  const bool had = have_odom_in_map_;
  const geometry::Pose2 before = odom_in_map_;
  have_odom_in_map_ = true;
  odom_in_map_ = odom_in_map;
  if (!had || params_.localisation_jump_distance <= 0.0) return false;
  // Where the old correction put the robot, against where the new one does.
  const geometry::Pose2 was = before.compose(in.robot_local);
  const double moved = std::hypot(in.robot_global.x - was.x, in.robot_global.y - was.y);
  const double turned = std::fabs(geometry::normalizeAngle(in.robot_global.yaw - was.yaw));
  if (moved <= params_.localisation_jump_distance &&
      !(params_.localisation_jump_angle > 0.0 && turned > params_.localisation_jump_angle)) {
    return false;
  }
  global_->clear();  // the laser's and the bumper's marks, made under the old pose
  if (auto* o = local_->layer<ObstacleLayer>()) {
    o->clear();  // the laser's (it marks again at once); the bumper's stay, in odometry
    local_->markDirty();
  }
  std::string what = fmt("the localiser's pose jumped %.2f m, %.2f rad", moved, turned) +
                     fmt(" (from (%.2f, %.2f)", was.x, was.y) +
                     fmt(" to (%.2f, %.2f)): cleared the marks made under the old pose",
                         in.robot_global.x, in.robot_global.y);
  if (active()) {
    dropPlanRequest();  // made from where the robot is not
    replan_now_ = true;
    approach_.reset();
    resetProgress(in);
    what += "; planning again";
  }
  event(what);
  return true;
}

void Supervisor::resetProgress(const CycleInput& in) {
  progress_pose_ = in.robot_global;
  progress_time_ = in.now;
}

bool Supervisor::goalReachableInMap(const geometry::Pose2& from, std::string* why) {
  if (!static_ || static_->empty()) return true;
  const Costmap& cm = *static_;
  int sx, sy;
  if (!cm.worldToCell(from.x, from.y, &sx, &sy)) {
    *why = "the robot is outside the map";
    return false;
  }
  const int w = cm.width(), h = cm.height();
  const double escape = std::max(2.0, global_->circumscribedRadius() / cm.resolution());
  std::vector<std::uint8_t> seen(cm.cells().size(), 0);
  std::deque<int> open{sy * w + sx};
  seen[sy * w + sx] = 1;
  const double tol = std::max(params_.default_tolerance, cm.resolution());
  while (!open.empty()) {
    const int c = open.front();
    open.pop_front();
    const int x = c % w, y = c / w;
    double cx, cy;
    cm.cellCentre(x, y, &cx, &cy);
    if (std::hypot(cx - goal_.x, cy - goal_.y) <= tol) return true;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if ((!dx && !dy) || nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const int n = ny * w + nx;
        if (seen[n]) continue;
        const std::uint8_t v = cm.cells()[n];
        const bool near_start = std::hypot(nx - sx, ny - sy) <= escape;
        if (v >= kLethal || (v >= kInscribed && !near_start)) continue;
        seen[n] = 1;
        open.push_back(n);
      }
    }
  }
  *why = fmt("no path to the goal (%.2f, %.2f) even in the map: it is closed off from the robot",
             goal_.x, goal_.y);
  return false;
}

void Supervisor::requestPlan(const CycleInput& in) {
  last_plan_try_ = in.now;
  replan_now_ = false;
  plan_pending_ = true;
  planning_.request({std::make_shared<const Costmap>(global_->costmap()), global_->footprint(),
                     in.robot_global, goal_});
}

Supervisor::PlanUpdate Supervisor::takePlan(const CycleInput& in, double wait) {
  PlanResult r;
  if (!plan_pending_ || !planning_.take(&r, wait)) return PlanUpdate::kNone;
  plan_pending_ = false;
  if (r.ok) {
    plan_ = std::move(r.path);
    plan_index_ = 0;
    goal_used_ = goal_;
    goal_used_.x = r.goal_used.x;
    goal_used_.y = r.goal_used.y;
    last_plan_ok_ = in.now;
    return PlanUpdate::kNew;
  }
  failure_ = "no plan: " + r.reason;
  return PlanUpdate::kFailed;
}

void Supervisor::dropPlanRequest() {
  if (!plan_pending_) return;
  plan_pending_ = false;
  planning_.cancel();
}

void Supervisor::startRecovery(const std::string& reason, const CycleInput& in) {
  const double now = in.now;
  const std::string why = reason + fmt(" at (%.2f, %.2f)", in.robot_global.x, in.robot_global.y);
  failure_ = why;
  if (next_recovery_ >= sequence_.size()) {
    std::string tried;
    for (auto k : sequence_) tried += std::string(tried.empty() ? "" : ", ") + toString(k);
    abort(why + (sequence_.empty() ? " (recoveries disabled)"
                                   : "; recoveries tried: " + tried + "; giving up"));
    return;
  }
  dropPlanRequest();  // made on the costmap before the recovery changes it
  running_ = sequence_[next_recovery_++];
  state_ = NavState::kRecovering;
  recovery_started_ = now;
  recovery_fresh_ = true;
  recovery_turned_ = 0.0;
  ++recoveries_run_;
  event(std::string("recovery ") + toString(running_) + ": " + why);
}

bool Supervisor::runRecovery(const CycleInput& in, Twist2* cmd) {
  *cmd = Twist2{};
  const Costmap& local = local_->costmap();
  const Footprint& fp = local_->footprint();
  const double dt = 1.0 / params_.controller_frequency;
  switch (running_) {
    case RecoveryKind::kClearCostmaps:
      for (LayeredCostmap* c : {global_, local_}) {
        if (auto* o = c->layer<ObstacleLayer>()) {
          const geometry::Pose2& r = c == global_ ? in.robot_global : in.robot_local;
          o->clearOutside(r.x, r.y, params_.conservative_reset_dist);
          c->markDirty();
        }
      }
      return false;
    case RecoveryKind::kClearAll:
      for (LayeredCostmap* c : {global_, local_}) {
        if (auto* o = c->layer<ObstacleLayer>()) {
          o->clear();
          c->markDirty();
        }
      }
      return false;
    case RecoveryKind::kRotate: {
      if (recovery_fresh_) recovery_last_yaw_ = in.robot_local.yaw;
      recovery_fresh_ = false;
      recovery_turned_ +=
          std::fabs(geometry::normalizeAngle(in.robot_local.yaw - recovery_last_yaw_));
      recovery_last_yaw_ = in.robot_local.yaw;
      if (recovery_turned_ >= 2.0 * M_PI - 0.1) return false;
      if (in.now - recovery_started_ > 4.0 * M_PI / params_.recovery_rotation_speed + 5.0) {
        event("recovery rotate: timed out");
        return false;
      }
      const double step = params_.recovery_rotation_speed * dt * 2.0;
      if (!rotationClear(local, fp, in.robot_local, step)) {
        event("recovery rotate: the turn is blocked; skipped");
        return false;
      }
      Twist2 want{0.0, params_.recovery_rotation_speed};
      *cmd = clampToLimits(want, in.velocity, params_.limits, dt);
      cmd->v = 0.0;
      return true;
    }
    case RecoveryKind::kBackUp:
    case RecoveryKind::kBackOff: {
      if (recovery_fresh_) recovery_start_ = in.robot_local;
      recovery_fresh_ = false;
      const double moved =
          std::hypot(in.robot_local.x - recovery_start_.x, in.robot_local.y - recovery_start_.y);
      if (moved >= params_.backup_distance) return false;
      if (in.now - recovery_started_ > params_.backup_distance / params_.backup_speed + 5.0) {
        event(std::string("recovery ") + toString(running_) + ": timed out");
        return false;
      }
      // The footprint a little behind, straight back.
      geometry::Pose2 behind = in.robot_local;
      const double look = std::min(0.1, params_.backup_distance - moved + 0.02);
      behind.x -= look * std::cos(behind.yaw);
      behind.y -= look * std::sin(behind.yaw);
      // Blocked when reversing meets something new: the front may still touch what was hit
      // (the odometry slips while the robot brakes against it).
      if (footprintCost(local, fp, behind, kNoInformation) >= kLethal &&
          footprintLethalCells(local, fp, behind) >
              footprintLethalCells(local, fp, in.robot_local)) {
        event(std::string("recovery ") + toString(running_) + ": blocked behind; stopped");
        return false;
      }
      cmd->v = -params_.backup_speed;
      return true;
    }
  }
  return false;
}

CycleOutput Supervisor::step(const CycleInput& in) {
  CycleOutput out;
  if (!active()) return out;
  out.driving = true;
  // Where the robot is: without it nothing moves; for too long, the goal is given up.
  if (!in.pose_ok || !in.sensors_ok) {
    if (in.now - last_pose_time_ > params_.localisation_timeout) {
      abort("stopped: " + in.problem + " for " + fmt("%.1f s", in.now - last_pose_time_));
      out.driving = false;
    }
    return out;  // zero command
  }
  last_pose_time_ = in.now;
  const double dt = 1.0 / params_.controller_frequency;

  if (pending_bump_) {
    pending_bump_ = false;
    dropPlanRequest();
    running_ = RecoveryKind::kBackOff;
    state_ = NavState::kRecovering;
    recovery_started_ = in.now;
    recovery_fresh_ = true;
    failure_ = "bumped into something the costmap did not show";
    event(failure_ + ": backing off and replanning");
  }

  if (state_ == NavState::kRecovering) {
    Twist2 cmd;
    if (runRecovery(in, &cmd)) {
      out.cmd = cmd;
      return out;
    }
    // Done: plan afresh, with fresh patience.
    state_ = NavState::kPlanning;
    failure_.clear();
    replan_now_ = true;
    last_plan_ok_ = last_control_ok_ = in.now;
    resetProgress(in);
    remaining_at_recovery_ = plan_.empty() ? INFINITY : pathLength(plan_);
    return out;
  }

  if (!reachable_checked_) {
    reachable_checked_ = true;
    std::string why;
    if (!goalReachableInMap(in.robot_global, &why)) {
      abort(why);
      out.driving = false;
      return out;
    }
  }

  // A plan asked for this cycle may be worth a short wait (A*'s comes in milliseconds); one
  // that takes longer is picked up in a later cycle.
  const double plan_wait = 0.25 * dt;
  if (state_ == NavState::kPlanning) {
    const bool asked = !plan_pending_;
    if (asked) requestPlan(in);
    if (takePlan(in, asked ? plan_wait : 0.0) == PlanUpdate::kNew) {
      state_ = NavState::kControlling;
      last_control_ok_ = in.now;
      resetProgress(in);
      if (!std::isfinite(remaining_at_recovery_)) remaining_at_recovery_ = pathLength(plan_);
    } else if (in.now - last_plan_ok_ > params_.planner_patience) {
      if (plan_pending_ && failure_.empty()) failure_ = "no plan: the planner has not answered";
      startRecovery(failure_ + fmt(" for %.1f s", in.now - last_plan_ok_), in);
    }
    return out;
  }

  // Controlling, on the plan it has while a new one is being made.
  const bool replan_due =
      params_.planner_frequency > 0.0 && in.now - last_plan_try_ >= 1.0 / params_.planner_frequency;
  bool asked = false;
  if ((replan_now_ || replan_due) && !plan_pending_ &&
      !approach_.positionReached(in.robot_global, goal_used_)) {
    requestPlan(in);
    asked = true;
  }
  if (takePlan(in, asked ? plan_wait : 0.0) == PlanUpdate::kFailed &&
      in.now - last_plan_ok_ > params_.planner_patience) {
    startRecovery(failure_ + fmt(" for %.1f s", in.now - last_plan_ok_), in);
    return out;
  }

  // Arrival: position latched, then the goal's yaw on the spot.
  const geometry::Pose2 g2l = globalToLocal(in);
  if (approach_.positionReached(in.robot_global, goal_used_)) {
    if (approach_.yawReached(in.robot_global, goal_)) {
      // Within both tolerances, but a robot still turning (or rolling) can coast out of them
      // after it is told to stop: keep turning to the aim (well inside the tolerance), and
      // declare the goal only once odometry says it is at rest there (else turn again). A
      // robot whose odometry never reads still, or that cannot settle on the aim, is taken as
      // arrived after kSettleTimeout while it is within the tolerance.
      if (settle_start_ < 0.0) settle_start_ = in.now;
      const bool at_rest =
          std::fabs(in.velocity.v) <= kRestSpeed && std::fabs(in.velocity.w) <= kRestYawRate;
      const bool settled = at_rest && approach_.yawAimed(in.robot_global, goal_);
      if (!settled && in.now - settle_start_ < kSettleTimeout) {
        out.cmd = approach_.rotateCommand(in.robot_global, goal_, in.velocity, params_.limits, dt);
        resetProgress(in);
        local_plan_.clear();
        return out;
      }
      dropPlanRequest();
      state_ = NavState::kSucceeded;
      plan_.clear();
      local_plan_.clear();
      event(fmt("goal reached (%.3f m, %.3f rad off by the localiser)",
                std::hypot(in.robot_global.x - goal_.x, in.robot_global.y - goal_.y),
                std::fabs(geometry::normalizeAngle(in.robot_global.yaw - goal_.yaw))));
      out.driving = false;
      return out;
    }
    settle_start_ = -1.0;  // out of tolerance (again): turn
    const double err = geometry::normalizeAngle(goal_.yaw - in.robot_global.yaw);
    const Costmap& local = local_->costmap();
    if (!rotationClear(local, local_->footprint(), in.robot_local, err)) {
      // The short way is blocked: the long way round, or give up the heading honestly.
      const double other = err > 0 ? err - 2.0 * M_PI : err + 2.0 * M_PI;
      if (!rotationClear(local, local_->footprint(), in.robot_local, other)) {
        abort(
            fmt("at the goal position, but turning to its heading %.2f rad would hit an "
                "obstacle",
                goal_.yaw));
        out.driving = false;
        return out;
      }
      out.cmd = approach_.rotateCommand(in.robot_global, goal_, in.velocity, params_.limits, dt);
      out.cmd.w = std::copysign(std::fabs(out.cmd.w), other);
    } else {
      out.cmd = approach_.rotateCommand(in.robot_global, goal_, in.velocity, params_.limits, dt);
    }
    resetProgress(in);  // turning on the spot is progress here
    local_plan_.clear();
    return out;
  }

  settle_start_ = -1.0;
  ControlInput ci;
  ci.costmap = &local_->costmap();
  ci.footprint = local_->footprint();
  ci.pose = in.robot_local;
  ci.velocity = in.velocity;
  ci.dt = dt;
  const Path pruned = prunePath(plan_, in.robot_global, &plan_index_);
  ci.path.reserve(pruned.size());
  for (const auto& p : pruned) ci.path.push_back(g2l.compose(p));
  ci.goal = g2l.compose(goal_used_);
  const ControlResult r = controller_->computeVelocity(ci);
  if (r.ok) {
    last_control_ok_ = in.now;
    out.cmd = r.cmd;
    local_plan_ = r.local_plan;
  } else {
    local_plan_.clear();
    replan_now_ = true;  // the plan may run through something new: plan again next cycle
    failure_ = "the controller found no valid command: " + r.reason;
    if (in.now - last_control_ok_ > params_.controller_patience) {
      startRecovery(failure_ + fmt(" for %.1f s", in.now - last_control_ok_), in);
      return out;
    }
  }

  // Progress: the robot must move oscillation_distance every oscillation_timeout.
  const double moved =
      std::hypot(in.robot_global.x - progress_pose_.x, in.robot_global.y - progress_pose_.y);
  if (moved >= params_.oscillation_distance) {
    resetProgress(in);
    // Re-arm the recoveries once the remaining route has really shrunk.
    const double remaining = pathLength(pruned);
    if (remaining < remaining_at_recovery_ - params_.progress_reset_distance) {
      next_recovery_ = 0;
      remaining_at_recovery_ = remaining;
    }
  } else if (params_.oscillation_timeout > 0.0 &&
             in.now - progress_time_ > params_.oscillation_timeout) {
    startRecovery(fmt("no progress: moved %.2f m in %.1f s (less than oscillation_distance %.2f m)",
                      moved, in.now - progress_time_, params_.oscillation_distance),
                  in);
    out.cmd = Twist2{};
  }
  return out;
}

}  // namespace whereami::nav
