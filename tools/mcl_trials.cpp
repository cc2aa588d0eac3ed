// mcl_trials: the MCL core against the core simulator, without ROS — many seeded trials in
// seconds, to measure what the localiser's defaults achieve (scripts/whereami bench runs it
// after the benchmarks; docs/mcl.md quotes its figures).
//
//   mcl_trials [--world FILE] [--robot NAME] [--scenario tracking|paper|global|kidnap]
//              [--seeds N] [--first-seed S] [--time T] [--set name=value ...] [--verbose]
//
// Each trial: the robot at a seeded random pose with 0.6 m clearance, wandering (forward,
// turning away from what its laser sees, backing off a contact), MCL fed the simulator's
// wheel odometry and 10 Hz scans. Success (global, kidnap): the estimate within 0.25 m and
// 0.15 rad of the truth, held for 2 s, within the time limit. tracking / paper report the
// position and yaw RMSE over the run after the first 5 s (paper) or from the start.
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "whereami/mcl/mcl.hpp"
#include "whereami/sim/simulator.hpp"
#include "whereami/sim/world.hpp"

namespace {

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
namespace mcl = whereami::mcl;
namespace sim = whereami::sim;

struct Options {
  std::string world = "worlds/arena.yaml";
  std::string robot = "benchmark";
  std::string scenario = "global";
  int seeds = 10;
  int first_seed = 1;
  double time = 30.0;
  bool verbose = false;
  std::map<std::string, std::string> set;
};

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be read");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void apply(mcl::MclParams* p, const std::string& name, const std::string& value) {
  const double v = std::atof(value.c_str());
  auto& f = p->filter;
  if (name == "min_particles")
    f.kld.min_particles = static_cast<std::size_t>(v);
  else if (name == "max_particles")
    f.kld.max_particles = static_cast<std::size_t>(v);
  else if (name == "global_particles")
    f.global_particles = static_cast<std::size_t>(v);
  else if (name == "kld_err")
    f.kld.epsilon = v;
  else if (name == "kld_z")
    f.kld.z = v;
  else if (name == "update_min_d")
    f.update_min_d = v;
  else if (name == "update_min_a")
    f.update_min_a = v;
  else if (name == "resample_interval")
    f.resample_interval = static_cast<int>(v);
  else if (name == "recovery_alpha_slow")
    f.recovery_alpha_slow = v;
  else if (name == "recovery_alpha_fast")
    f.recovery_alpha_fast = v;
  else if (name == "laser_sigma_hit")
    p->laser.sigma_hit = v;
  else if (name == "laser_z_hit")
    p->laser.z_hit = v;
  else if (name == "laser_z_rand")
    p->laser.z_rand = v;
  else if (name == "laser_likelihood_max_dist")
    p->laser.likelihood_max_dist = v;
  else if (name == "laser_model_type") {
    if (!mcl::parseLaserModelType(value, &p->laser.type)) throw std::runtime_error("bad model");
  } else if (name == "odom_alpha1")
    p->motion.alpha1 = v;
  else if (name == "odom_alpha2")
    p->motion.alpha2 = v;
  else if (name == "odom_alpha3")
    p->motion.alpha3 = v;
  else if (name == "odom_alpha4")
    p->motion.alpha4 = v;
  else if (name == "recovery_reset_threshold")
    f.recovery_reset_threshold = v;
  else if (name == "recovery_candidates")
    f.recovery_candidates = static_cast<int>(v);
  else if (name == "laser_independent_beams")
    p->laser.independent_beams = v;
  else if (name == "do_beamskip")
    p->laser.do_beamskip = v != 0.0;
  else if (name == "laser_max_beams") {
  } else
    throw std::runtime_error("unknown parameter " + name);
}

/// A pose with `clearance` m to the nearest obstacle of the map, uniformly over such poses.
Pose2 clearPose(const mcl::LikelihoodMap& map, double clearance, mcl::Rng& rng) {
  for (;;) {
    const Pose2 p = map.sampleFreePose(rng);
    if (map.obstacleDistanceAt(p.x, p.y) >= clearance) return p;
  }
}

struct Wander {
  double backing_until = -1.0, turn_until = -1.0, turn_sign = 1.0;
  void command(sim::Simulator& s, const std::vector<float>& ranges, double t) {
    const auto& lp = s.params().laser;
    if (s.inContact() && backing_until < t) {
      backing_until = t + 1.0;
      turn_until = t + 2.0;
    }
    if (t < backing_until) {
      s.command(-0.15, 0.0);
      return;
    }
    double left = 1e9, right = 1e9, front = 1e9;
    for (std::size_t i = 0; i < ranges.size(); ++i) {
      const double a = lp.angle_min + i * lp.increment();
      const double r = std::isfinite(ranges[i]) ? ranges[i] : 1e9;
      if (std::fabs(a) < 0.45)
        front = std::min(front, r);
      else if (a > 0 && a < 1.2)
        left = std::min(left, r);
      else if (a < 0 && a > -1.2)
        right = std::min(right, r);
    }
    if (t < turn_until || front < 0.7) {
      if (t >= turn_until) {
        turn_sign = left > right ? 1.0 : -1.0;
        turn_until = t + 0.8;
      }
      s.command(0.0, 0.8 * turn_sign);
      return;
    }
    const double w = left < 0.5 ? -0.4 : right < 0.5 ? 0.4 : 0.15 * std::sin(0.3 * t);
    s.command(0.3, w);
  }
};

struct TrialResult {
  bool success = false;
  double time_to_success = NAN;
  double rmse_pos = 0.0, rmse_yaw = 0.0, max_pos = 0.0;
  double mean_update_ms = 0.0;
  std::size_t final_particles = 0;
  std::uint64_t collisions = 0;
};

TrialResult runTrial(const Options& o, const sim::World& world, const sim::Scene& scene,
                     const sim::RobotModel& robot, const mcl::MclParams& params, int seed) {
  mcl::Rng rng(static_cast<std::uint64_t>(seed) * 7919u + 17u);
  mcl::Mcl filter(params, static_cast<std::uint64_t>(seed));
  filter.setMap(world.map);
  const Pose2 spawn = clearPose(filter.map(), 0.6, rng);
  sim::SimulatorParams sp;
  sp.seed = static_cast<std::uint64_t>(seed);
  sp.odometry.slip_stddev = std::getenv("SLIP") ? std::atof(std::getenv("SLIP")) : 0.01;
  // The world file's conditions (a hard world's dropouts, spurious returns, slip bursts).
  const sim::WorldConditions& wc = world.conditions;
  sp.laser.dropout_probability = wc.laser_dropout_probability.value_or(0.0);
  sp.laser.no_return_probability = wc.laser_no_return_probability.value_or(0.0);
  sp.laser.spurious_probability = wc.laser_spurious_probability.value_or(0.0);
  if (wc.slip_stddev) sp.odometry.slip_stddev = *wc.slip_stddev;
  sp.odometry.slip_burst_rate = wc.slip_burst_rate.value_or(0.0);
  sp.odometry.slip_burst_duration = wc.slip_burst_duration.value_or(sp.odometry.slip_burst_duration);
  sp.odometry.slip_burst_gain = wc.slip_burst_gain.value_or(sp.odometry.slip_burst_gain);
  sim::Simulator s(scene, robot, sp, spawn);

  const bool global = o.scenario == "global";
  const bool kidnap = o.scenario == "kidnap";
  const double kidnap_at = 5.0;
  if (global) {
    filter.globalLocalisation();
  } else if (o.scenario == "paper") {
    // amcl's default initial covariance around the true pose
    Eigen::Matrix3d cov = Eigen::Vector3d(0.25, 0.25, std::pow(M_PI / 12, 2)).asDiagonal();
    filter.initialise(spawn, cov);
  } else {
    Eigen::Matrix3d cov = Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal();
    filter.initialise(spawn, cov);
  }
  const Eigen::Isometry3d& lb = robot.laser_in_base;
  const double lyaw = std::atan2(lb.linear()(1, 0), lb.linear()(0, 0));
  mcl::ScanBuildParams limits;
  limits.range_min = sp.laser.range_min;
  limits.range_max = sp.laser.range_max;
  limits.max_beams = 60;
  Wander wander;
  std::vector<float> ranges;
  TrialResult r;
  double held_since = -1.0, sum_pos = 0.0, sum_yaw = 0.0, update_s = 0.0;
  int samples = 0, updates = 0;
  bool kidnapped = !kidnap;
  double clock0 = 0.0;  // start of the measured period
  Pose2 odom_in_map;
  bool have_offset = false;
  while (s.time() < o.time + (kidnap ? kidnap_at : 0.0)) {
    const unsigned due = s.step();
    if (!(due & sim::Simulator::kLaser)) continue;
    s.scan(&ranges);
    const double t = s.time();
    if (kidnap && !kidnapped && t >= kidnap_at) {
      Pose2 to;
      do {
        to = clearPose(filter.map(), 0.6, rng);
        // (a pose on an unmapped solid is refused by the simulator: draw again)
      } while (std::hypot(to.x - s.truePose().x, to.y - s.truePose().y) < 2.0 || !s.teleport(to));
      kidnapped = true;
      clock0 = t;
      continue;
    }
    wander.command(s, ranges, t);
    const auto scan =
        mcl::buildPlanarScan(ranges, sp.laser.angle_min, sp.laser.increment(), lb.translation().x(),
                             lb.translation().y(), lyaw, false, limits);
    const auto t0 = std::chrono::steady_clock::now();
    const auto u = filter.update(s.odometry().pose(), scan);
    if (u.updated) {
      update_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++updates;
    }
    if (u.updated || !have_offset) {
      // map <- odom from the last update, as the node publishes it on tf
      odom_in_map = filter.estimate().pose.compose(s.odometry().pose().inverse());
      have_offset = true;
    }
    if (!kidnapped) continue;
    const Pose2 truth = s.truePose(), est = odom_in_map.compose(s.odometry().pose());
    const double ep = std::hypot(est.x - truth.x, est.y - truth.y);
    const double ey = std::fabs(normalizeAngle(est.yaw - truth.yaw));
    const bool within = ep <= 0.25 && ey <= 0.15;
    if (within) {
      if (held_since < 0) held_since = t;
      if (!r.success && t - held_since >= 2.0) {
        r.success = true;
        r.time_to_success = held_since - clock0;
      }
    } else {
      held_since = -1.0;
    }
    const bool measured = o.scenario == "tracking" || (o.scenario == "paper" && t >= 5.0) ||
                          ((global || kidnap) && r.success);
    if (measured) {
      sum_pos += ep * ep;
      sum_yaw += ey * ey;
      r.max_pos = std::max(r.max_pos, ep);
      ++samples;
    }
    if (o.verbose && static_cast<int>(t * 10) % 10 == 0) {
      const Pose2 rel = truth.inverse().compose(est);
      std::printf(
          "  t %5.1f robot-frame err (%.3f, %.3f) truth (%.2f %.2f %.2f) err %.3f m %.3f rad n %zu "
          "w_slow %.4f w_fast %.4f clusters %zu\n",
          t, rel.x, rel.y, truth.x, truth.y, truth.yaw, ep, ey, filter.particles().size(),
          filter.wSlow(), filter.wFast(), filter.estimate().clusters);
    }
  }
  if (samples > 0) {
    r.rmse_pos = std::sqrt(sum_pos / samples);
    r.rmse_yaw = std::sqrt(sum_yaw / samples);
  }
  r.mean_update_ms = updates ? 1e3 * update_s / updates : 0.0;
  r.final_particles = filter.particles().size();
  r.collisions = s.collisions();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--world")
      o.world = next();
    else if (a == "--robot")
      o.robot = next();
    else if (a == "--scenario")
      o.scenario = next();
    else if (a == "--seeds")
      o.seeds = std::atoi(next().c_str());
    else if (a == "--first-seed")
      o.first_seed = std::atoi(next().c_str());
    else if (a == "--time")
      o.time = std::atof(next().c_str());
    else if (a == "--verbose")
      o.verbose = true;
    else if (a == "--set") {
      const std::string kv = next();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) throw std::runtime_error("--set wants name=value");
      o.set[kv.substr(0, eq)] = kv.substr(eq + 1);
    } else {
      std::cerr << "usage: mcl_trials [--world FILE] [--robot NAME] [--scenario "
                   "tracking|paper|global|kidnap] [--seeds N] [--first-seed S] [--time T] "
                   "[--set name=value]... [--verbose]\n";
      return 2;
    }
  }
  try {
    const std::string root = WHEREAMI_SOURCE_DIR;
    auto resolve = [&](const std::string& p) {
      return p.empty() || p[0] == '/' ? p : root + "/" + p;
    };
    const sim::World world = sim::loadWorld(resolve(o.world));
    const sim::Scene scene = sim::buildScene(world);
    const std::string urdf_path = resolve("urdf/" + o.robot + ".urdf");
    const sim::RobotModel robot = sim::parseRobotModel(readFile(urdf_path), urdf_path);
    mcl::MclParams params;
    for (const auto& [k, v] : o.set) apply(&params, k, v);
    mcl::validate(params);
    int ok = 0;
    double sum_time = 0.0, worst_rmse = 0.0, worst_yaw = 0.0, ms = 0.0;
    for (int k = 0; k < o.seeds; ++k) {
      const int seed = o.first_seed + k;
      const TrialResult r = runTrial(o, world, scene, robot, params, seed);
      std::printf(
          "seed %3d  %s  t %6.2f s  rmse %.3f m %.3f rad  max %.3f m  update %.2f ms  n %zu  "
          "collisions %lu\n",
          seed, r.success ? "ok  " : "FAIL", r.time_to_success, r.rmse_pos, r.rmse_yaw, r.max_pos,
          r.mean_update_ms, r.final_particles, static_cast<unsigned long>(r.collisions));
      if (r.success) {
        ++ok;
        sum_time += r.time_to_success;
      }
      worst_rmse = std::max(worst_rmse, r.rmse_pos);
      worst_yaw = std::max(worst_yaw, r.rmse_yaw);
      ms += r.mean_update_ms;
    }
    std::printf(
        "%s %s %s: %d/%d localised, mean time %.2f s, worst rmse %.3f m %.3f rad, "
        "update %.2f ms\n",
        o.world.c_str(), o.robot.c_str(), o.scenario.c_str(), ok, o.seeds, ok ? sum_time / ok : NAN,
        worst_rmse, worst_yaw, ms / std::max(1, o.seeds));
  } catch (const std::exception& e) {
    std::cerr << "mcl_trials: error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
