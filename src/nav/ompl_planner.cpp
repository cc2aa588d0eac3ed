#include "whereami/nav/ompl_planner.hpp"

#include <ompl/base/DiscreteMotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/DubinsStateSpace.h>
#include <ompl/base/spaces/ReedsSheppStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/Exception.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <utility>
#include <vector>

#include "whereami/map/distance_transform.hpp"

namespace whereami::nav {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using geometry::normalizeAngle;
using geometry::Pose2;
using Clock = std::chrono::steady_clock;

/// Metres of path a radian turned on the spot counts as in the "se2" metric (SE2StateSpace's
/// own weight of its SO(2) part).
constexpr double kRotationWeight = 0.5;
/// With `simplify`, the planner stops at this share of the budget once it has a path, leaving
/// the rest to the simplifier.
constexpr double kSolveShare = 0.8;
/// Without a roomy path by this share of the budget the planner goes on under the plain rule.
constexpr double kRoomyShare = 0.5;

Pose2 toPose(const ob::State* state) {
  const auto* s = state->as<ob::SE2StateSpace::StateType>();
  return {s->getX(), s->getY(), s->getYaw()};
}

void setPose(ob::State* state, const Pose2& pose) {
  auto* s = state->as<ob::SE2StateSpace::StateType>();
  s->setXY(pose.x, pose.y);
  const double yaw = normalizeAngle(pose.yaw);
  s->setYaw(yaw < M_PI ? yaw : -M_PI);  // SO2StateSpace's bounds: [-pi, pi)
}

/// Poses `spacing` apart at most along a motion of `length`: the number of steps.
int outputSteps(double length, double spacing) {
  return std::max(1, static_cast<int>(std::ceil(length / spacing - 1e-9)));
}

/// A turn-on-the-spot robot's motion between two poses: turn to face the second, drive straight,
/// turn to its heading (a single turn when they share a position).
struct TurnDrive {
  double length = 0.0;   ///< m driven
  double heading = 0.0;  ///< rad, while driving
  double turn1 = 0.0;    ///< rad, signed, at the first pose
  double turn2 = 0.0;    ///< rad, signed, at the second
};

TurnDrive turnDrive(const Pose2& a, const Pose2& b) {
  TurnDrive m;
  m.length = std::hypot(b.x - a.x, b.y - a.y);
  if (m.length < 1e-9) {
    m.length = 0.0;
    m.heading = a.yaw;
    m.turn1 = normalizeAngle(b.yaw - a.yaw);
    return m;
  }
  m.heading = std::atan2(b.y - a.y, b.x - a.x);
  m.turn1 = normalizeAngle(m.heading - a.yaw);
  m.turn2 = normalizeAngle(b.yaw - m.heading);
  return m;
}

/// SE(2) for a robot that turns on the spot. Interpolation follows the turn-drive-turn motion;
/// the distance is the length driven plus kRotationWeight per radian turned, the turns counted
/// the cheaper way of driving the segment (forwards either way), so that it is symmetric and
/// close to a metric and OMPL's nearest-neighbour structure (GNAT) works: searched linearly, as
/// for a space that is not a metric, RRT* found a path across an 80 x 60 m map in 0.5 s in 1
/// plan of 5 (bench_nav_ompl), with GNAT in 5 of 5. Motions are still checked (and returned) the
/// way they go.
class TurnDriveSpace : public ob::SE2StateSpace {
 public:
  TurnDriveSpace() { setName("TurnDrive" + getName()); }
  bool hasSymmetricInterpolate() const override { return false; }
  double getMaximumExtent() const override {
    return getSubspace(0)->getMaximumExtent() + kRotationWeight * 2.0 * M_PI;
  }
  double distance(const ob::State* a, const ob::State* b) const override {
    const Pose2 p = toPose(a), q = toPose(b);
    const TurnDrive there = turnDrive(p, q);
    if (there.length == 0.0) return kRotationWeight * std::fabs(there.turn1);
    const TurnDrive back = turnDrive(q, p);
    return there.length +
           kRotationWeight * std::min(std::fabs(there.turn1) + std::fabs(there.turn2),
                                      std::fabs(back.turn1) + std::fabs(back.turn2));
  }
  void interpolate(const ob::State* from, const ob::State* to, double t,
                   ob::State* state) const override {
    const Pose2 a = toPose(from), b = toPose(to);
    if (t <= 0.0) return setPose(state, a);
    if (t >= 1.0) return setPose(state, b);
    const TurnDrive m = turnDrive(a, b);
    const double r1 = kRotationWeight * std::fabs(m.turn1);
    const double r2 = kRotationWeight * std::fabs(m.turn2);
    const double u = t * (r1 + m.length + r2);  // distance along the motion
    Pose2 p = a;
    if (u <= r1) {
      p.yaw = a.yaw + std::copysign(u / kRotationWeight, m.turn1);
    } else if (u <= r1 + m.length) {
      p.x = a.x + (u - r1) * std::cos(m.heading);
      p.y = a.y + (u - r1) * std::sin(m.heading);
      p.yaw = m.heading;
    } else {
      p = {b.x, b.y, m.heading + std::copysign((u - r1 - m.length) / kRotationWeight, m.turn2)};
    }
    setPose(state, p);
  }
};

/// The turn-drive-turn motion checked pose by pose, no point of the footprint moving more than
/// the longest valid segment (setStateValidityCheckingResolution: one cell) between two checked
/// poses, and the drive checked at every pose plan() returns along it (every `spacing`, in the
/// same arithmetic), so each returned pose has been checked itself. (OMPL's
/// DiscreteMotionValidator samples the motion evenly, which cannot promise that.)
class TurnDriveMotionValidator : public ob::MotionValidator {
 public:
  TurnDriveMotionValidator(const ob::SpaceInformationPtr& si, double sweep_radius, double spacing,
                           std::function<bool(const Pose2&)> valid)
      : ob::MotionValidator(si),
        sweep_radius_(sweep_radius),
        spacing_(spacing),
        valid_pose_(std::move(valid)) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    return count(
        walk(toPose(s1), toPose(s2), [&](const Pose2& p, double) { return valid_pose_(p); }));
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const Pose2 a = toPose(s1), b = toPose(s2);
    Pose2 last = a;
    double last_u = 0.0;
    const bool ok = walk(a, b, [&](const Pose2& p, double u) {
      if (!valid_pose_(p)) return false;
      last = p;
      last_u = u;
      return true;
    });
    if (!ok) {
      const TurnDrive m = turnDrive(a, b);  // the interpolation's parameter: along the motion
      const double total = m.length + kRotationWeight * (std::fabs(m.turn1) + std::fabs(m.turn2));
      last_valid.second = total > 0.0 ? last_u / total : 0.0;
      if (last_valid.first) setPose(last_valid.first, last);
    }
    return count(ok);
  }

 private:
  bool count(bool ok) const {
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  /// Hands `visit(pose, distance along the motion)` every checked pose from a (excluded) to b
  /// (included), in order; false as soon as `visit` is.
  template <typename Visit>
  bool walk(const Pose2& a, const Pose2& b, Visit&& visit) const {
    const double step = si_->getStateSpace()->getLongestValidSegmentLength();
    const TurnDrive m = turnDrive(a, b);
    auto turnSteps = [&](double turn) {
      return static_cast<int>(std::ceil(std::fabs(turn) * sweep_radius_ / step));
    };
    const double r1 = kRotationWeight * std::fabs(m.turn1);
    const int n1 = turnSteps(m.turn1);
    for (int k = 1; k <= n1; ++k) {
      const double f = static_cast<double>(k) / n1;
      if (!visit({a.x, a.y, a.yaw + f * m.turn1}, f * r1)) return false;
    }
    if (m.length > 0.0) {
      const int n = outputSteps(m.length, spacing_) *
                    std::max(1, static_cast<int>(std::ceil(spacing_ / step - 1e-9)));
      for (int j = 0; j <= n; ++j) {
        const double t = static_cast<double>(j) / n;
        if (!visit({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), m.heading}, r1 + t * m.length)) {
          return false;
        }
      }
      const int n2 = turnSteps(m.turn2);
      for (int k = 1; k <= n2; ++k) {
        const double f = static_cast<double>(k) / n2;
        if (!visit({b.x, b.y, m.heading + f * m.turn2},
                   r1 + m.length + f * kRotationWeight * std::fabs(m.turn2))) {
          return false;
        }
      }
    }
    return visit(b, r1 + m.length + kRotationWeight * std::fabs(m.turn2));
  }

  double sweep_radius_, spacing_;
  std::function<bool(const Pose2&)> valid_pose_;
};

/// OMPL 1.5.2's Dubins words take a turn within 5e-7 rad of a whole one as none and then assert
/// that the curve still ends where it should to within 2e-6, which a long curve misses; Debian's
/// build keeps the asserts, so planning with it aborted the process every minute or two. The
/// same words (Shkel and Lumelsky, "Classification of the Dubins set", 2001, as OMPL writes
/// them), without the asserts.
class SafeDubinsSpace : public ob::DubinsStateSpace {
 public:
  explicit SafeDubinsSpace(double turning_radius) : ob::DubinsStateSpace(turning_radius, false) {}
  double distance(const ob::State* a, const ob::State* b) const override {
    return rho_ * shortest(a, b).length();
  }
  void interpolate(const ob::State* from, const ob::State* to, double t,
                   ob::State* state) const override {
    bool first = true;
    DubinsPath path;
    interpolate(from, to, t, first, path, state);
  }
  void interpolate(const ob::State* from, const ob::State* to, double t, bool& first,
                   DubinsPath& path, ob::State* state) const override {
    if (first) {
      if (t >= 1.0) return copyState(state, to);
      if (t <= 0.0) return copyState(state, from);
      path = shortest(from, to);
      first = false;
    }
    ob::DubinsStateSpace::interpolate(from, path, t, state);
  }

 private:
  // OMPL's: a turn within 5e-7 rad of a whole one is none.
  static double mod2pi(double x) {
    if (x < 0.0 && x > -1e-7) return 0.0;
    const double m = x - 2.0 * M_PI * std::floor(x / (2.0 * M_PI));
    return 2.0 * M_PI - m < 0.5e-6 ? 0.0 : std::max(m, 0.0);
  }
  DubinsPath shortest(const ob::State* a, const ob::State* b) const {
    const auto* s1 = a->as<StateType>();
    const auto* s2 = b->as<StateType>();
    const double dx = s2->getX() - s1->getX(), dy = s2->getY() - s1->getY();
    const double d = std::sqrt(dx * dx + dy * dy) / rho_, th = std::atan2(dy, dx);
    const double alpha = mod2pi(s1->getYaw() - th), beta = mod2pi(s2->getYaw() - th);
    if (d < 1e-6 && std::fabs(alpha - beta) < 1e-6) return DubinsPath(dubinsPathType[0], 0, d, 0);
    const double ca = std::cos(alpha), sa = std::sin(alpha), cb = std::cos(beta),
                 sb = std::sin(beta);
    constexpr double kZero = -1e-7;  // OMPL's: rounding below zero
    DubinsPath best;                 // of infinite length
    auto consider = [&](int type, double t, double p, double q) {
      const DubinsPath path(dubinsPathType[type], mod2pi(t), p, mod2pi(q));
      if (path.length() < best.length()) best = path;
    };
    double tmp = 2.0 + d * d - 2.0 * (ca * cb + sa * sb - d * (sa - sb));  // LSL
    if (tmp >= kZero) {
      const double theta = std::atan2(cb - ca, d + sa - sb);
      consider(0, -alpha + theta, std::sqrt(std::max(tmp, 0.0)), beta - theta);
    }
    tmp = 2.0 + d * d - 2.0 * (ca * cb + sa * sb - d * (sb - sa));  // RSR
    if (tmp >= kZero) {
      const double theta = std::atan2(ca - cb, d - sa + sb);
      consider(1, alpha - theta, std::sqrt(std::max(tmp, 0.0)), -beta + theta);
    }
    tmp = d * d - 2.0 + 2.0 * (ca * cb + sa * sb - d * (sa + sb));  // RSL
    if (tmp >= kZero) {
      const double p = std::sqrt(std::max(tmp, 0.0));
      const double theta = std::atan2(ca + cb, d - sa - sb) - std::atan2(2.0, p);
      consider(2, alpha - theta, p, beta - theta);
    }
    tmp = -2.0 + d * d + 2.0 * (ca * cb + sa * sb + d * (sa + sb));  // LSR
    if (tmp >= kZero) {
      const double p = std::sqrt(std::max(tmp, 0.0));
      const double theta = std::atan2(-ca - cb, d + sa + sb) - std::atan2(-2.0, p);
      consider(3, -alpha + theta, p, -beta + theta);
    }
    tmp = 0.125 * (6.0 - d * d + 2.0 * (ca * cb + sa * sb + d * (sa - sb)));  // RLR
    if (std::fabs(tmp) < 1.0) {
      const double p = 2.0 * M_PI - std::acos(tmp);
      const double theta = std::atan2(ca - cb, d - sa + sb);
      const double t = mod2pi(alpha - theta + 0.5 * p);
      consider(4, t, p, alpha - beta - t + p);
    }
    tmp = 0.125 * (6.0 - d * d + 2.0 * (ca * cb + sa * sb - d * (sa - sb)));  // LRL
    if (std::fabs(tmp) < 1.0) {
      const double p = 2.0 * M_PI - std::acos(tmp);
      const double theta = std::atan2(-ca + cb, d + sa - sb);
      const double t = mod2pi(-alpha + theta + 0.5 * p);
      consider(5, t, p, beta - alpha - t + p);
    }
    return best;
  }
};

/// OMPL's Dubins or Reeds-Shepp space, checked (by OMPL's DiscreteMotionValidator) finely enough
/// that no point of the footprint moves more than the longest valid segment between two checked
/// poses (OMPL's own count measures the straight distance, not the curve), at every pose plan()
/// returns along the curve among them.
template <class Curves>
class SweptCurveSpace : public Curves {
 public:
  SweptCurveSpace(double turning_radius, double sweep_radius, double spacing)
      : Curves(turning_radius), factor_(1.0 + sweep_radius / turning_radius), spacing_(spacing) {}
  unsigned int validSegmentCount(const ob::State* a, const ob::State* b) const override {
    const double step = this->getLongestValidSegmentLength();
    const int per_output =
        std::max(1, static_cast<int>(std::ceil(spacing_ * factor_ / step - 1e-9)));
    return static_cast<unsigned int>(outputSteps(this->distance(a, b), spacing_) * per_output);
  }

 private:
  double factor_, spacing_;
};

/// For PRM*, whose roadmap edges are used either way: a motion is valid when it is both ways.
template <class Validator>
class BothWays : public Validator {
 public:
  using Validator::Validator;
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    return Validator::checkMotion(s1, s2) && Validator::checkMotion(s2, s1);
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    if (!Validator::checkMotion(s1, s2, last_valid)) return false;
    if (Validator::checkMotion(s2, s1)) return true;
    last_valid.second = 0.0;
    if (last_valid.first) this->si_->copyState(last_valid.first, s1);
    return false;
  }
};

bool poseValid(const Costmap& costmap, const Footprint& footprint, const Pose2& pose,
               int lethal_cost) {
  int cx, cy;
  if (!costmap.worldToCell(pose.x, pose.y, &cx, &cy)) return false;
  if (costmap.at(cx, cy) >= lethal_cost) return false;
  return footprintCost(costmap, footprint, pose, kLethal) < kLethal;
}

/// `costmap` with no-information cells made free (for allow_unknown), or nullptr when it has
/// none.
std::unique_ptr<Costmap> unknownAsFree(const Costmap& costmap) {
  const auto& cells = costmap.cells();
  if (std::find(cells.begin(), cells.end(), kNoInformation) == cells.end()) return nullptr;
  auto open = std::make_unique<Costmap>(costmap);
  std::replace(open->cells().begin(), open->cells().end(), kNoInformation, kFreeSpace);
  return open;
}

/// The valid pose nearest `centre` within `radius`: the centre itself and every cell centre
/// within reach, nearest first, each tried at `yaws` in order; the first that is also
/// `preferred`, else the first valid one. False when there is none.
template <typename Valid, typename Preferred>
bool nearestValid(const Costmap& costmap, const Pose2& centre, double radius,
                  const std::vector<double>& yaws, Valid&& valid, Preferred&& preferred,
                  Pose2* out) {
  struct Candidate {
    double distance, x, y;
  };
  std::vector<Candidate> candidates{{0.0, centre.x, centre.y}};
  int gx, gy;
  costmap.worldToCellUnbounded(centre.x, centre.y, &gx, &gy);
  const int reach = static_cast<int>(std::ceil(radius / costmap.resolution()));
  for (int y = gy - reach; y <= gy + reach; ++y) {
    for (int x = gx - reach; x <= gx + reach; ++x) {
      if (!costmap.contains(x, y)) continue;
      Candidate c;
      costmap.cellCentre(x, y, &c.x, &c.y);
      c.distance = std::hypot(c.x - centre.x, c.y - centre.y);
      // Among equally near cells, the cheapest.
      if (c.distance <= radius) {
        c.distance += 1e-6 * costmap.at(x, y);
        candidates.push_back(c);
      }
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  bool found = false;
  for (const auto& c : candidates) {
    for (double yaw : yaws) {
      const Pose2 p{c.x, c.y, yaw};
      if (!valid(p)) continue;
      if (preferred(p)) {
        *out = p;
        return true;
      }
      if (!found) *out = p;
      found = true;
    }
  }
  return found;
}

/// Steps (8-connected, a diagonal one step) from cell `from` to cell `to` of `costmap` (row-major
/// indices) through cells where `passable(index)`, or -1 when there is no way. A* on a bucket
/// queue, the heuristic the steps left with nothing in the way.
template <typename Passable>
int gridSteps(const Costmap& costmap, int from, int to, Passable&& passable) {
  const int w = costmap.width(), h = costmap.height();
  const int tx = to % w, ty = to / w;
  auto heuristic = [&](int i) { return std::max(std::abs(i % w - tx), std::abs(i / w - ty)); };
  std::vector<int> steps(costmap.cells().size(), -1);
  std::vector<std::uint8_t> closed(costmap.cells().size(), 0);
  std::vector<std::vector<int>> open;  // by f = steps + heuristic, from f of `from` on
  const int f0 = heuristic(from);
  auto push = [&](int i, int g) {
    const std::size_t b = static_cast<std::size_t>(g + heuristic(i) - f0);
    if (open.size() <= b) open.resize(b + 1);
    open[b].push_back(i);
    steps[i] = g;
  };
  push(from, 0);
  for (std::size_t b = 0; b < open.size(); ++b) {
    while (!open[b].empty()) {
      const int i = open[b].back();
      open[b].pop_back();
      if (closed[i]) continue;
      closed[i] = 1;
      if (i == to) return steps[i];
      const int x = i % w, y = i / w;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if ((!dx && !dy) || nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const int n = ny * w + nx;
          if (closed[n] || (steps[n] >= 0 && steps[n] <= steps[i] + 1)) continue;
          if (n != to && !passable(n)) continue;
          push(n, steps[i] + 1);
        }
      }
    }
  }
  return -1;
}

std::string format(const char* fmt, double value) {
  char text[160];
  std::snprintf(text, sizeof text, fmt, value);
  return text;
}

ob::PlannerPtr makePlanner(const std::string& name, const ob::SpaceInformationPtr& si) {
  if (name == "informed_rrtstar") return std::make_shared<og::InformedRRTstar>(si);
  if (name == "prmstar") return std::make_shared<og::PRMstar>(si);
  return std::make_shared<og::RRTstar>(si);
}

std::mutex& processMutex() {
  static std::mutex m;
  return m;
}
bool process_configured = false;  // guarded by processMutex()

}  // namespace

void validate(const OmplParams& p) {
  if (p.planner != "rrtstar" && p.planner != "informed_rrtstar" && p.planner != "prmstar") {
    throw std::invalid_argument("ompl planner '" + p.planner +
                                "' is not one of rrtstar, informed_rrtstar, prmstar");
  }
  if (p.state_space != "se2" && p.state_space != "dubins" && p.state_space != "reeds_shepp") {
    throw std::invalid_argument("ompl state_space '" + p.state_space +
                                "' is not one of se2, dubins, reeds_shepp");
  }
  if (p.state_space != "se2" && !(p.turning_radius > 0.0 && std::isfinite(p.turning_radius))) {
    throw std::invalid_argument("ompl turning_radius must be a positive number of metres for the " +
                                p.state_space + " state space, not " +
                                std::to_string(p.turning_radius));
  }
  if (!(p.time_budget > 0.0 && std::isfinite(p.time_budget))) {
    throw std::invalid_argument("ompl time_budget must be a positive number of seconds, not " +
                                std::to_string(p.time_budget));
  }
  if (!std::isfinite(p.interpolation)) {
    throw std::invalid_argument("ompl interpolation must be a number of metres (<= 0: the map's)");
  }
  if (p.lethal_cost < 1 || p.lethal_cost > 255) {
    throw std::invalid_argument("ompl lethal_cost must be a cost from 1 to 255, not " +
                                std::to_string(p.lethal_cost));
  }
  if (!(p.default_tolerance >= 0.0 && std::isfinite(p.default_tolerance))) {
    throw std::invalid_argument("ompl default_tolerance must be a number of metres >= 0, not " +
                                std::to_string(p.default_tolerance));
  }
}

OmplPlanner::OmplPlanner(const OmplParams& params) : params_(params) {
  validate(params_);
  std::lock_guard<std::mutex> lock(processMutex());
  if (!process_configured) {
    process_configured = true;
    // OMPL informs on every plan, and warns on every plan that the "se2" and "dubins" spaces
    // are not symmetric (which RRT* handles, and PRM* gets both-ways checks for): errors only.
    ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
    if (params_.seed != 0) ompl::RNG::setSeed(params_.seed);
    seed_applied_ = true;
  } else {
    seed_applied_ = params_.seed != 0 && params_.seed == ompl::RNG::getSeed();
  }
}

std::uint32_t OmplPlanner::processSeed() {
  return static_cast<std::uint32_t>(ompl::RNG::getSeed());
}

bool OmplPlanner::isValid(const Costmap& costmap, const Footprint& footprint,
                          const Pose2& pose) const {
  if (params_.allow_unknown) {
    if (auto open = unknownAsFree(costmap)) {
      return poseValid(*open, footprint, pose, params_.lethal_cost);
    }
  }
  return poseValid(costmap, footprint, pose, params_.lethal_cost);
}

PlanResult OmplPlanner::plan(const Costmap& costmap, const Footprint& footprint, const Pose2& start,
                             const Pose2& goal, const CancelChecker& cancel) {
  const Clock::time_point t0 = Clock::now();
  const auto budget = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(params_.time_budget));
  const Clock::time_point deadline = t0 + budget;
  const Clock::time_point solved_by =
      t0 + std::chrono::duration_cast<Clock::duration>(budget * kSolveShare);

  PlanResult r;
  r.goal_used = goal;
  int cx, cy;
  if (costmap.empty()) {
    r.reason = "the costmap is empty";
    return r;
  }
  if (!costmap.worldToCell(start.x, start.y, &cx, &cy)) {
    r.reason = "the robot is outside the costmap";
    return r;
  }
  if (!costmap.worldToCell(goal.x, goal.y, &cx, &cy)) {
    r.reason = "the goal is outside the map";
    return r;
  }
  const std::unique_ptr<Costmap> open =
      params_.allow_unknown ? unknownAsFree(costmap) : std::unique_ptr<Costmap>();
  const Costmap& map = open ? *open : costmap;
  const std::function<bool(const Pose2&)> valid = [&](const Pose2& p) {
    return poseValid(map, footprint, p, params_.lethal_cost);
  };
  const bool se2 = params_.state_space == "se2";
  const double sweep = circumscribedRadius(footprint);
  const double step = map.resolution();  // of footprint travel between checked poses
  const double spacing = params_.interpolation > 0.0 ? params_.interpolation : map.resolution();

  if (!valid(goal)) {
    auto any = [](const Pose2&) { return true; };
    if (!nearestValid(map, goal, params_.default_tolerance, {goal.yaw}, valid, any, &r.goal_used)) {
      if (costmap.at(cx, cy) == kNoInformation && !params_.allow_unknown) {
        r.reason = "the goal is in unknown space";
      } else {
        r.reason =
            format("the goal is in an obstacle (no valid pose within default_tolerance %.2f m)",
                   params_.default_tolerance);
      }
      return r;
    }
  }
  // A robot touching a wall plans from the nearest valid pose within its circumscribed radius,
  // turning as little as it can; one that turns on the spot, from the nearest where it can turn
  // a quarter either way if there is one (just off a wall it faces, it could not turn at all).
  using Validity = std::function<bool(const Pose2&)>;
  auto canTurnWith = [&](const Validity& ok, const Pose2& p) {
    if (!se2) return true;
    const int n = static_cast<int>(std::ceil(M_PI / 2 * sweep / step));
    for (int k = 1; k <= n; ++k) {
      const double turn = M_PI / 2 * k / n;
      if (!ok({p.x, p.y, p.yaw + turn}) || !ok({p.x, p.y, p.yaw - turn})) return false;
    }
    return true;
  };
  auto canTurn = [&](const Pose2& p) { return canTurnWith(valid, p); };
  Pose2 from = start;
  const bool escape = !valid(start);
  if (escape) {
    std::vector<double> yaws{start.yaw};
    for (int k = 1; k <= 8; ++k) {
      yaws.push_back(start.yaw + k * M_PI / 8);
      if (k < 8) yaws.push_back(start.yaw - k * M_PI / 8);
    }
    if (!nearestValid(map, start, sweep, yaws, valid, canTurn, &from)) {
      r.reason = format("the start is in collision (no valid pose within %.2f m)", sweep);
      return r;
    }
    from.yaw = normalizeAngle(from.yaw);
  }

  // The cancel checker, never called twice at once (PRM* polls from two threads), and sticky.
  std::mutex cancel_mutex;
  std::atomic<bool> cancelled{false};
  auto isCancelled = [&] {
    if (cancelled) return true;
    if (!cancel) return false;
    std::lock_guard<std::mutex> lock(cancel_mutex);
    if (!cancelled && cancel()) cancelled = true;
    return cancelled.load();
  };
  if (isCancelled()) {
    r.reason = "cancelled";
    return r;
  }

  // Roomy where there is room: the centre at least narrowDistance from every obstacle (or
  // unknown cell, unless allow_unknown), where the robot can turn on the spot and a controller
  // that cuts corners stays clear, except within that distance (and two cells) of the start and
  // the goal. Paths that merely keep the footprint off lethal cells graze every corner they
  // turn round. There is room when a search of the grid finds a roomy way at most half as long
  // again as the plain one (and a metre). A planner that has no roomy path by half the budget
  // (a large map, a tight way) goes on under the plain rule, its tree still valid.
  const double narrow = narrowDistance(footprint, map.resolution());
  std::vector<std::uint8_t> blocked(map.cells().size());
  for (std::size_t i = 0; i < blocked.size(); ++i) blocked[i] = map.cells()[i] >= kLethal;
  const std::vector<float> clearance = map::distanceTo(map.width(), map.height(), blocked);
  const float narrow_cells = static_cast<float>(narrow / map.resolution());
  const double end_radius = narrow + 2.0 * map.resolution();
  auto nearEnds = [&](double x, double y) {
    return std::hypot(x - from.x, y - from.y) <= end_radius ||
           std::hypot(x - r.goal_used.x, y - r.goal_used.y) <= end_radius;
  };
  const Validity roomy = [&](const Pose2& p) {
    if (!valid(p)) return false;
    if (nearEnds(p.x, p.y)) return true;
    int x, y;
    map.worldToCell(p.x, p.y, &x, &y);
    return clearance[map.index(x, y)] >= narrow_cells;
  };
  int fx, fy, gx, gy;
  map.worldToCell(from.x, from.y, &fx, &fy);
  map.worldToCell(r.goal_used.x, r.goal_used.y, &gx, &gy);
  const int from_cell = static_cast<int>(map.index(fx, fy));
  const int goal_cell = static_cast<int>(map.index(gx, gy));
  auto centreOk = [&](int i) { return map.cells()[i] < params_.lethal_cost; };
  const int roomy_steps = gridSteps(map, from_cell, goal_cell, [&](int i) {
    if (!centreOk(i)) return false;
    if (clearance[i] >= narrow_cells) return true;
    double x, y;
    map.cellCentre(i % map.width(), i / map.width(), &x, &y);
    return nearEnds(x, y);
  });
  const bool use_roomy =
      roomy_steps >= 0 && roomy_steps <= 1.5 * gridSteps(map, from_cell, goal_cell, centreOk) +
                                             static_cast<int>(std::ceil(1.0 / map.resolution()));

  std::atomic<bool> plain{!use_roomy};
  const Clock::time_point relax_at =
      t0 + std::chrono::duration_cast<Clock::duration>(budget * kRoomyShare);
  const Validity rule = [&](const Pose2& p) { return plain ? valid(p) : roomy(p); };

  // The plan under the validity `ok`: its path (poses every `spacing`) into `out`; false, with
  // `out->reason`, when there is none.
  auto attempt = [&](const Validity& ok, PlanResult* out) {
    ob::StateSpacePtr space;
    if (se2) {
      space = std::make_shared<TurnDriveSpace>();
    } else if (params_.state_space == "dubins") {
      space = std::make_shared<SweptCurveSpace<SafeDubinsSpace>>(params_.turning_radius, sweep,
                                                                 spacing);
    } else {
      space = std::make_shared<SweptCurveSpace<ob::ReedsSheppStateSpace>>(params_.turning_radius,
                                                                          sweep, spacing);
    }
    ob::RealVectorBounds bounds(2);
    bounds.setLow(0, map.originX());
    bounds.setHigh(0, map.originX() + map.sizeX());
    bounds.setLow(1, map.originY());
    bounds.setHigh(1, map.originY() + map.sizeY());
    space->as<ob::SE2StateSpace>()->setBounds(bounds);

    auto si = std::make_shared<ob::SpaceInformation>(space);
    si->setStateValidityChecker([&](const ob::State* st) { return ok(toPose(st)); });
    // The motion as the robot drives it, and what PRM* checks (both ways when it differs).
    ob::MotionValidatorPtr forward, checker;
    const bool both_ways = params_.planner == "prmstar" && !space->hasSymmetricInterpolate();
    if (se2) {
      forward = std::make_shared<TurnDriveMotionValidator>(si, sweep, spacing, ok);
      if (both_ways) {
        checker = std::make_shared<BothWays<TurnDriveMotionValidator>>(si, sweep, spacing, ok);
      }
    } else {
      forward = std::make_shared<ob::DiscreteMotionValidator>(si);
      if (both_ways) checker = std::make_shared<BothWays<ob::DiscreteMotionValidator>>(si);
    }
    si->setMotionValidator(checker ? checker : forward);
    // One cell between checked poses: the longest valid segment, a fraction of the extent.
    si->setStateValidityCheckingResolution(std::min(0.5, step / space->getMaximumExtent()));
    si->setup();

    ob::ScopedState<> s(space), g(space);
    setPose(s.get(), from);
    setPose(g.get(), r.goal_used);
    // Where the robot cannot turn on the spot (it faces an obstacle just ahead or is in a tight
    // corner), the sampling planners would have to line up with the one straight motion out, or
    // in, by chance: plan from the first pose straight ahead of the start where it can turn a
    // quarter either way, and to the last one straight behind the goal, and drive the rest.
    ob::ScopedState<> plan_from(s), plan_to(g);
    bool departure = false, approach = false;
    auto straightTo = [&](const Pose2& p, double direction, ob::ScopedState<>* to) {
      for (double d = step; d <= 4.0 * sweep + 1e-9; d += step) {
        const Pose2 q{p.x + direction * d * std::cos(p.yaw), p.y + direction * d * std::sin(p.yaw),
                      p.yaw};
        if (!ok(q)) return false;
        if (canTurnWith(ok, q)) {
          setPose(to->get(), q);
          return true;
        }
      }
      return false;
    };
    if (se2 && !si->checkMotion(s.get(), g.get())) {
      departure = !escape && !canTurnWith(ok, from) && straightTo(from, 1.0, &plan_from) &&
                  forward->checkMotion(s.get(), plan_from.get());
      if (!departure) plan_from = s;
      approach = !canTurnWith(ok, r.goal_used) && straightTo(r.goal_used, -1.0, &plan_to) &&
                 forward->checkMotion(plan_to.get(), g.get());
      if (!approach) plan_to = g;
    }
    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    pdef->setStartAndGoalStates(plan_from, plan_to);
    auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
    pdef->setOptimizationObjective(objective);
    // RRT* and Informed RRT* report each better path as they go (the problem holds one only once
    // solve() returns); PRM* does not, so it runs until the deadline, plain from half of it.
    std::atomic<bool> solved{false};
    pdef->setIntermediateSolutionCallback([&](const ob::Planner*,
                                              const std::vector<const ob::State*>&,
                                              const ob::Cost&) { solved = true; });

    og::PathGeometric path(si);
    std::unique_ptr<og::PathGeometric> raw;  // the planner's, before simplification
    if (si->checkMotion(plan_from.get(), plan_to.get())) {
      // A straight (se2) or single-curve motion that is clear is the shortest path there is.
      path = og::PathGeometric(si, plan_from.get(), plan_to.get());
    } else {
      const ob::PlannerPtr planner = makePlanner(params_.planner, si);
      planner->setProblemDefinition(pdef);
      planner->setup();
      const ob::PlannerTerminationCondition stop_cancelled(isCancelled);
      const ob::PlannerTerminationCondition stop_solving([&] {
        const Clock::time_point now = Clock::now();
        const bool found = solved || pdef->hasExactSolution();
        if (!found && !plain && now >= relax_at) plain = true;
        return now >= deadline || (params_.simplify && now >= solved_by && found);
      });
      const ob::PlannerStatus status =
          planner->solve(ob::plannerOrTerminationCondition(stop_cancelled, stop_solving));
      if (isCancelled()) {
        out->reason = "cancelled";
        return false;
      }
      if (status != ob::PlannerStatus::EXACT_SOLUTION) {
        out->reason = format("no path found within %.2f s", params_.time_budget);
        return false;
      }
      path = *pdef->getSolutionPath()->as<og::PathGeometric>();
      if (params_.simplify) {
        raw = std::make_unique<og::PathGeometric>(path);
        og::PathSimplifier simplifier(si, pdef->getGoal(), objective);
        const ob::PlannerTerminationCondition stop_simplifying(
            [&] { return Clock::now() >= deadline; });
        simplifier.simplify(path,
                            ob::plannerOrTerminationCondition(stop_cancelled, stop_simplifying));
        if (isCancelled()) {
          out->reason = "cancelled";
          return false;
        }
      }
    }

    // The robot follows the path facing along it and turns at each vertex straight from the
    // incoming to the outgoing direction: make each vertex's heading the incoming one where the
    // next motion stays valid that way, so what was checked is what it does.
    auto alignHeadings = [&](og::PathGeometric& p) {
      std::vector<ob::State*>& states = p.getStates();
      ob::State* saved = si->allocState();
      for (std::size_t i = 1; i + 1 < states.size(); ++i) {
        const Pose2 a = toPose(states[i - 1]), b = toPose(states[i]);
        if (std::hypot(b.x - a.x, b.y - a.y) < 1e-9) continue;
        si->copyState(saved, states[i]);
        setPose(states[i], {b.x, b.y, std::atan2(b.y - a.y, b.x - a.x)});
        if (!forward->checkMotion(states[i], states[i + 1])) si->copyState(states[i], saved);
      }
      si->freeState(saved);
    };
    // Every motion of the path as driven: the simplifier's shortcuts start and end part way
    // along motions it checked whole, so their own checked poses are new.
    auto drivable = [&](const og::PathGeometric& p) {
      for (std::size_t i = 1; i < p.getStateCount(); ++i) {
        if (!forward->checkMotion(p.getState(i - 1), p.getState(i))) return false;
      }
      return true;
    };
    auto complete = [&](og::PathGeometric& p) {
      if (departure) p.prepend(s.get());
      if (approach) p.append(g.get());
      if (se2) alignHeadings(p);
    };
    complete(path);
    if (!drivable(path) && raw) {
      path = *raw;
      complete(path);
    }
    if (!drivable(path)) {
      out->reason = "OMPL's path failed its final check";
      return false;
    }

    // Poses `spacing` apart at most (the ones the motion validator checked), start and goal
    // exact.
    Path& poses = out->path;
    const std::vector<ob::State*>& states = path.getStates();
    poses.push_back(start);
    if (escape) {  // straight out, unchecked
      const int n = outputSteps(std::hypot(from.x - start.x, from.y - start.y), spacing);
      for (int j = 1; j < n; ++j) {
        const double t = static_cast<double>(j) / n;
        poses.push_back(
            {start.x + t * (from.x - start.x), start.y + t * (from.y - start.y), start.yaw});
      }
      poses.push_back(from);
    }
    if (se2) {
      for (std::size_t k = 1; k < states.size(); ++k) {
        const Pose2 a = toPose(states[k - 1]), b = toPose(states[k]);
        const double length = std::hypot(b.x - a.x, b.y - a.y);
        if (length < 1e-9) continue;
        const int n = outputSteps(length, spacing);
        for (int j = 1; j < n; ++j) {
          const double t = static_cast<double>(j) / n;
          poses.push_back({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), 0.0});
        }
        poses.push_back(b);
      }
    } else {
      ob::State* between = si->allocState();
      for (std::size_t k = 1; k < states.size(); ++k) {
        const int n = outputSteps(space->distance(states[k - 1], states[k]), spacing);
        for (int j = 1; j < n; ++j) {
          space->interpolate(states[k - 1], states[k], static_cast<double>(j) / n, between);
          poses.push_back(toPose(between));
        }
        poses.push_back(toPose(states[k]));
      }
      si->freeState(between);
    }
    return true;
  };

  PlanResult found;
  try {
    if (!attempt(rule, &found)) {
      r.reason = isCancelled() ? "cancelled" : found.reason;
      return r;
    }
  } catch (const ompl::Exception& e) {
    r.reason = std::string("OMPL: ") + e.what();
    return r;
  }
  r.path = std::move(found.path);
  if (r.path.size() == 1) r.path.push_back(r.goal_used);
  r.path.back() = r.goal_used;
  if (se2) setHeadings(&r.path, r.goal_used.yaw);
  r.cost = pathLength(r.path);
  r.ok = true;
  return r;
}

}  // namespace whereami::nav
