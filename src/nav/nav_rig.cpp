#include "whereami/nav/nav_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "whereami/map/cells.hpp"
#include "whereami/map/distance_transform.hpp"
#include "whereami/nav/dwa.hpp"
#include "whereami/nav/rpp.hpp"
#include "whereami/sim/diff_drive.hpp"
#include "whereami/sim/robot_model.hpp"

namespace whereami::nav {
namespace {

constexpr double kStandSpeed = 0.02;  ///< m/s
constexpr double kStandTurn = 1.0;    ///< rad
constexpr double kNearGoal = 0.1;     ///< m

}  // namespace

Footprint footprintFromUrdfFile(const std::string& path, double padding) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be read");
  std::stringstream text;
  text << f.rdbuf();
  return padded(footprintFromModel(sim::parseRobotModel(text.str(), path)), padding);
}

NavRig::NavRig(const map::OccupancyGrid& map, const NavRigParams& params)
    : params_(params), map_(map) {
  if (params_.footprint.size() < 3) throw std::invalid_argument("the footprint needs 3 points");
  for (const auto& q : params_.footprint) {
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) {
      throw std::invalid_argument("the footprint's points must be finite");
    }
  }
  if (!(params_.lag >= 0.0 && params_.lag < 1.0)) {
    throw std::invalid_argument("lag must be in [0, 1)");
  }
  NavNodeParams& nav = params_.nav;
  if (nav.planner != "astar") {
    throw std::invalid_argument("planner must be astar here, not '" + nav.planner + "'");
  }
  if (nav.controller != "dwa" && nav.controller != "rpp") {
    throw std::invalid_argument("controller must be dwa or rpp, not '" + nav.controller + "'");
  }
  const Footprint& fp = params_.footprint;
  const double res = map.resolution(), ox = map.origin().x, oy = map.origin().y;
  // As nav_node: the global costmap inflated to where the robot could turn on the spot when
  // that is more than configured, and A* told.
  auto& inflation = nav.global_costmap.inflation.inflation_radius;
  inflation = std::max(inflation, planningInflationRadius(fp, res, inflation));
  shareSettings(&nav);
  validate(nav);
  cycle_ = 1.0 / nav.supervisor.controller_frequency;
  astar_ = std::make_unique<AStarPlanner>(nav.astar);
  const InflationParams& global_inf = nav.global_costmap.inflation;
  global_ = std::make_unique<LayeredCostmap>(Costmap(map.width(), map.height(), res, ox, oy),
                                             global_inf, fp, false);
  global_->addLayer(std::make_unique<StaticLayer>(map, true));
  global_->addLayer(std::make_unique<BumperLayer>(nav.global_costmap.bumper));
  // The local costmap: the walls the laser would mark (the map's, in the odometry frame,
  // which here is the map's), beyond them free.
  const CostmapNodeParams& lc = nav.local_costmap;
  local_ = std::make_unique<LayeredCostmap>(
      Costmap(std::max(1, static_cast<int>(std::lround(lc.width / lc.resolution))),
              std::max(1, static_cast<int>(std::lround(lc.height / lc.resolution))),
              lc.resolution, 0.0, 0.0),
      lc.inflation, fp, true);
  local_->addLayer(std::make_unique<StaticLayer>(map, false));
  local_->addLayer(std::make_unique<BumperLayer>(lc.bumper));
  static_map_ = Costmap(map.width(), map.height(), res, ox, oy);
  StaticLayer(map, true).updateCosts(static_map_, 0.0);
  inflate(static_map_, inscribedRadius(fp), global_inf);
  global_->update(0.0);
  if (nav.controller == "dwa") {
    controller_ = std::make_unique<DwaController>(nav.dwa);
  } else {
    controller_ = std::make_unique<RppController>(nav.rpp);
  }
  sup_ = std::make_unique<Supervisor>(nav.supervisor, astar_.get(), controller_.get(),
                                      global_.get(), local_.get(), &static_map_, false);
}

NavRig::~NavRig() = default;

void NavRig::place(const geometry::Pose2& pose) {
  robot_ = pose;
  vel_ = {};
}

GoalRun NavRig::drive(const geometry::Pose2& goal, double time_limit,
                      const std::function<void(const NavRig&, const Twist2&)>& on_cycle) {
  GoalRun r;
  std::string why;
  if (!sup_->setGoal(goal, t_, &why)) {
    r.reason = "refused: " + why;
    return r;
  }
  const double t0 = t_, dt = cycle_, lag = params_.lag;
  double stand_from = -1.0, stand_yaw = 0.0, stand_turn = 0.0;
  auto note = [&](const std::string& e) {
    char when[32];
    std::snprintf(when, sizeof when, "t=%.1f s ", t_ - t0);
    r.events.push_back(when + e);
  };
  while (sup_->active() && t_ - t0 < time_limit) {
    CycleInput in;
    in.now = t_;
    in.pose_ok = true;
    in.robot_global = in.robot_local = robot_;
    in.velocity = vel_;
    local_->centreOn(robot_.x, robot_.y);
    local_->update(t_);
    // The global costmap holds the map and what the robot touched: rebuilt (the whole map
    // inflated) only when a layer changed, a clearing recovery or a bump.
    if (global_->dirty()) global_->update(t_);
    const CycleOutput out = sup_->step(in);
    for (const auto& e : sup_->takeEvents()) note(e);
    const Twist2 cmd = out.driving ? out.cmd : Twist2{};
    vel_.v = lag * vel_.v + (1.0 - lag) * cmd.v;
    vel_.w = lag * vel_.w + (1.0 - lag) * cmd.w;
    robot_ = sim::integrateMidpoint(robot_, vel_.v * dt, vel_.w * dt);
    t_ += dt;
    const bool near = std::hypot(robot_.x - goal.x, robot_.y - goal.y) < kNearGoal;
    if (std::fabs(vel_.v) < kStandSpeed && !near && sup_->recovery().empty()) {
      if (stand_from < 0.0) {
        stand_from = t_;
        stand_yaw = robot_.yaw;
        stand_turn = 0.0;
      }
      stand_turn =
          std::max(stand_turn, std::fabs(geometry::normalizeAngle(robot_.yaw - stand_yaw)));
      if (stand_turn < kStandTurn) r.longest_stand = std::max(r.longest_stand, t_ - stand_from);
    } else {
      stand_from = -1.0;
    }
    if (on_cycle) on_cycle(*this, cmd);
  }
  r.time = t_ - t0;
  r.reached = sup_->state() == NavState::kSucceeded;
  r.recoveries = sup_->recoveriesRun();
  r.off = std::hypot(robot_.x - goal.x, robot_.y - goal.y);
  if (!r.reached) r.reason = sup_->active() ? "no end within the time limit" : sup_->reason();
  if (sup_->active()) {
    sup_->cancel();
    for (const auto& e : sup_->takeEvents()) note(e);
  }
  vel_ = {};  // the next goal starts at rest
  return r;
}

geometry::Pose2 NavRig::randomFreePose(std::mt19937* rng, double clearance) {
  if (clearance != goal_clearance_) {
    std::vector<std::uint8_t> blocked = map::cellMask(map_, map::CellClass::kFree);
    for (auto& b : blocked) b = !b;  // occupied or unknown
    map::DistanceTransform dt;
    const std::vector<float>& clear = dt.compute(map_.width(), map_.height(), blocked);
    goal_cells_.clear();
    for (std::size_t i = 0; i < clear.size(); ++i) {
      if (!blocked[i] && clear[i] * map_.resolution() >= clearance) {
        goal_cells_.push_back(static_cast<int>(i));
      }
    }
    goal_clearance_ = clearance;
  }
  if (goal_cells_.empty()) throw std::runtime_error("no free cell that clear of the walls");
  std::uniform_int_distribution<std::size_t> pick(0, goal_cells_.size() - 1);
  std::uniform_real_distribution<double> yaw(-M_PI, M_PI);
  const int c = goal_cells_[pick(*rng)];
  geometry::Pose2 p;
  map_.cellCentre(c % map_.width(), c / map_.width(), &p.x, &p.y);
  p.yaw = yaw(*rng);
  return p;
}

geometry::Pose2 NavRig::randomGoal(std::mt19937* rng, double clearance, double min_distance) {
  for (int tries = 0; tries < 1000; ++tries) {
    const geometry::Pose2 g = randomFreePose(rng, clearance);
    if (std::hypot(g.x - robot_.x, g.y - robot_.y) < min_distance) continue;
    if (astar_->plan(static_map_, params_.footprint, robot_, g).ok) return g;
  }
  throw std::runtime_error("no reachable goal found in 1000 tries");
}

}  // namespace whereami::nav
