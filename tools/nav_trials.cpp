// nav_trials: the navigation core in closed loop (nav/nav_rig.hpp: move_base's costmaps, A*,
// DWA or RPP, the supervisor, a unicycle whose speed lags its commands) driving to seeded
// random goals on a map, without ROS: hundreds of goals in minutes, to find where the
// controller stalls and measure what a change does to it (docs/nav.md quotes its figures).
//
//   nav_trials [--map FILE] [--robot benchmark|alternative] [--controller dwa|rpp]
//              [--goals N] [--seed S] [--lag L] [--from X,Y,YAW --to X,Y,YAW]
//              [--set NAME=VALUE ...] [--verbose]
//
// The parameters are move_base's, by their ROS names (docs/nav.md; --set
// DWAPlannerROS/occdist_scale=0.01), the shipped config/nav.yaml's by default.
// Goals: random free cells at least 0.5 m from any wall and 3 m from the robot, reachable in
// the map, random headings, one after another from where the last ended, 300 s of sim time
// each at most. --from/--to: that one goal from that pose at rest (a stall found, replayed).
// Per goal: the outcome, the sim time, the recoveries, the longest stand (the robot below
// 0.02 m/s while driving, not recovering, not turning to face the plan) and the supervisor's
// events when anything went wrong. Exit 1 when a goal was not reached.
#include <algorithm>
#include <cmath>
#include <memory>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <map>
#include <string>
#include <variant>

#include "whereami/map/map_loader.hpp"
#include "whereami/nav/nav_rig.hpp"

#ifdef DWA_DEBUG
extern bool g_dwa_debug;
#endif
namespace {

namespace nav = whereami::nav;
using whereami::geometry::Pose2;

struct Options {
  std::string map = std::string(WHEREAMI_SOURCE_DIR) + "/maps/office.yaml";
  std::string robot = "benchmark";
  std::string controller = "dwa";
  int goals = 50;
  unsigned seed = 1;
  double lag = 0.3;
  bool verbose = false;
  bool replay = false;
  Pose2 from, to;
  std::map<std::string, std::string> set;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "nav_trials: %s\nusage: nav_trials [--map FILE] [--robot benchmark|alternative] "
               "[--controller dwa|rpp] [--goals N] [--seed S] [--lag L] "
               "[--from X,Y,YAW --to X,Y,YAW] [--set NAME=VALUE ...] [--verbose]\n",
               why.c_str());
  std::exit(2);
}

Pose2 parsePose(const std::string& flag, const std::string& text) {
  Pose2 p;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf", &p.x, &p.y, &p.yaw) != 3 || !std::isfinite(p.x) ||
      !std::isfinite(p.y) || !std::isfinite(p.yaw)) {
    usage(flag + " wants X,Y,YAW, not '" + text + "'");
  }
  return p;
}

Options parse(int argc, char** argv) {
  Options o;
  bool from = false, to = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--map") o.map = value();
    else if (a == "--robot") o.robot = value();
    else if (a == "--controller") o.controller = value();
    else if (a == "--goals") o.goals = std::atoi(value().c_str());
    else if (a == "--seed") o.seed = static_cast<unsigned>(std::atol(value().c_str()));
    else if (a == "--lag") o.lag = std::atof(value().c_str());
    else if (a == "--from") o.from = parsePose(a, value()), from = true;
    else if (a == "--to") o.to = parsePose(a, value()), to = true;
    else if (a == "--set") {
      const std::string kv = value();
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) usage("--set wants NAME=VALUE, not '" + kv + "'");
      o.set[kv.substr(0, eq)] = kv.substr(eq + 1);
    } else if (a == "--verbose") o.verbose = true;
    else usage("unknown argument " + a);
  }
  if (o.robot != "benchmark" && o.robot != "alternative") usage("--robot: benchmark|alternative");
  if (o.controller != "dwa" && o.controller != "rpp") usage("--controller: dwa|rpp");
  if (o.goals < 1) usage("--goals must be >= 1");
  if (!(o.lag >= 0.0 && o.lag < 1.0)) usage("--lag must be in [0, 1)");
  if (from != to) usage("--from and --to go together");
  o.replay = from;
  if (o.replay) o.goals = 1;
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  whereami::map::OccupancyGrid map;
  try {
    map = whereami::map::loadMap(o.map);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nav_trials: %s\n", e.what());
    return 2;
  }
  nav::NavRigParams rp;
  try {
    rp.footprint = nav::footprintFromUrdfFile(std::string(WHEREAMI_SOURCE_DIR) + "/urdf/" +
                                              o.robot + ".urdf");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nav_trials: %s\n", e.what());
    return 2;
  }
  rp.nav.controller = o.controller;
  {
    auto table = nav::paramTable(&rp.nav);
    for (const auto& [name, text] : o.set) {
      auto it = std::find_if(table.begin(), table.end(),
                             [&](const nav::ParamRef& r) { return r.name == name; });
      if (it == table.end()) usage("--set: move_base has no parameter '" + name + "'");
      char* end = nullptr;
      if (auto* d = std::get_if<double*>(&it->field)) {
        **d = std::strtod(text.c_str(), &end);
      } else if (auto* i = std::get_if<int*>(&it->field)) {
        **i = static_cast<int>(std::strtol(text.c_str(), &end, 10));
      } else if (auto* b = std::get_if<bool*>(&it->field)) {
        if (text != "true" && text != "false") usage("--set " + name + ": true or false");
        **b = text == "true";
      } else {
        *std::get<std::string*>(it->field) = text;
      }
      if (end && (end == text.c_str() || *end != '\0')) {
        usage("--set " + name + ": '" + text + "' is not a number");
      }
    }
  }
  rp.lag = o.lag;
  std::unique_ptr<nav::NavRig> made;
  try {
    made = std::make_unique<nav::NavRig>(map, rp);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nav_trials: %s\n", e.what());
    return 2;
  }
  nav::NavRig& rig = *made;
  std::mt19937 rng(o.seed);
  try {
    if (o.replay) {
      rig.place(o.from);
    } else {
      rig.place(rig.randomFreePose(&rng, 0.5));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nav_trials: %s: %s\n", o.map.c_str(), e.what());
    return 2;
  }
  int reached = 0, with_recovery = 0, standing = 0;
  double time = 0.0, worst_stand = 0.0;
  for (int g = 1; g <= o.goals; ++g) {
    Pose2 goal = o.to;
    if (!o.replay) {
      try {
        goal = rig.randomGoal(&rng, 0.5, 3.0);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "nav_trials: from (%.2f, %.2f): %s\n", rig.pose().x, rig.pose().y,
                     e.what());
        return 2;
      }
    }
    const nav::GoalRun r = rig.drive(
        goal, 300.0, [&](const nav::NavRig& at, const nav::Twist2& cmd) {
#ifdef DWA_DEBUG
          g_dwa_debug = std::getenv("DWA_AT") &&
                        std::fabs(at.now() + 0.1 - std::atof(std::getenv("DWA_AT"))) < 0.05;
#endif
          if (o.verbose) {
            std::printf("    t=%.1f (%.3f, %.3f, %.3f) cmd (%.3f, %.3f)\n", at.now(),
                        at.pose().x, at.pose().y, at.pose().yaw, cmd.v, cmd.w);
          }
        });
    if (o.verbose || !r.reached || r.recoveries > 0 || r.longest_stand > 2.0) {
      for (const auto& e : r.events) std::printf("  %s\n", e.c_str());
    }
    std::printf("goal %3d (%6.2f, %6.2f, %5.2f) %s %6.1f s, %d recoveries, longest stand %4.1f s, "
                "%.3f m off%s%s\n",
                g, goal.x, goal.y, goal.yaw, r.reached ? "reached" : "FAILED ", r.time,
                r.recoveries, r.longest_stand, r.off, r.reason.empty() ? "" : ": ",
                r.reason.c_str());
    std::fflush(stdout);
    reached += r.reached;
    with_recovery += r.recoveries > 0;
    standing += r.longest_stand > 2.0;
    time += r.time;
    worst_stand = std::max(worst_stand, r.longest_stand);
  }
  std::printf("%s, %s, %d goals: %d reached, %d with a recovery, %d standing > 2 s (worst %.1f s), "
              "%.1f s of sim time per goal\n",
              o.robot.c_str(), o.controller.c_str(), o.goals, reached, with_recovery, standing,
              worst_stand, time / o.goals);
  return reached == o.goals ? 0 : 1;
}
