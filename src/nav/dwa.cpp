#include "whereami/nav/dwa.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "whereami/map/distance_transform.hpp"
#include "whereami/nav/planner.hpp"

namespace whereami::nav {
namespace {
constexpr float kFar = 1e9f;
}

void validate(const DwaParams& p) {
  validate(p.limits);
  if (!(p.sim_time > 0.0)) throw std::invalid_argument("sim_time must be > 0");
  if (!(p.sim_granularity > 0.0)) throw std::invalid_argument("sim_granularity must be > 0");
  if (!(p.angular_sim_granularity > 0.0)) {
    throw std::invalid_argument("angular_sim_granularity must be > 0");
  }
  if (p.vx_samples < 1 || p.vth_samples < 1) {
    throw std::invalid_argument("vx_samples and vth_samples must be >= 1");
  }
  for (double v : {p.path_distance_bias, p.goal_distance_bias, p.occdist_scale,
                   p.forward_point_distance, p.twirling_scale, p.lookahead}) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument("the DWA scales and distances must be finite and >= 0");
    }
  }
}

DwaController::DwaController(const DwaParams& params) : params_(params) { validate(params_); }

Path DwaController::rollout(const geometry::Pose2& pose, const Twist2& cmd) const {
  const double dist = std::fabs(cmd.v) * params_.sim_time;
  const double ang = std::fabs(cmd.w) * params_.sim_time;
  const int steps =
      std::max(1, static_cast<int>(std::ceil(std::max(dist / params_.sim_granularity,
                                                      ang / params_.angular_sim_granularity))));
  const double dt = params_.sim_time / steps;
  Path out;
  out.reserve(steps + 1);
  geometry::Pose2 p = pose;
  out.push_back(p);
  for (int i = 0; i < steps; ++i) {
    // Exact arc integration of a constant (v, w).
    if (std::fabs(cmd.w) < 1e-9) {
      p.x += cmd.v * dt * std::cos(p.yaw);
      p.y += cmd.v * dt * std::sin(p.yaw);
    } else {
      const double r = cmd.v / cmd.w, y1 = p.yaw + cmd.w * dt;
      p.x += r * (std::sin(y1) - std::sin(p.yaw));
      p.y -= r * (std::cos(y1) - std::cos(p.yaw));
      p.yaw = geometry::normalizeAngle(y1);
    }
    out.push_back(p);
  }
  return out;
}

void DwaController::distanceGrid(const Costmap& costmap, const std::vector<Seed>& seeds,
                                 std::vector<float>* out) {
  const int w = costmap.width(), h = costmap.height();
  std::vector<float>& d = *out;
  d.assign(static_cast<std::size_t>(w) * h, kFar);
  // Dijkstra on a radix heap (util/radix_heap.hpp), keys in thousandths of a cell: within
  // that of the exact distances, in half the time of a binary heap (this grid was half of a
  // control cycle).
  util::RadixHeap<Reached>& open = open_;
  open.clear();
  const float res = static_cast<float>(costmap.resolution());
  const double key_scale = 1000.0 / res;
  seeded_.assign(d.size(), 0);
  for (const Seed& s : seeds) {
    seeded_[static_cast<std::size_t>(s.cell)] = 1;
    if (s.distance >= d[s.cell]) continue;
    d[s.cell] = s.distance;
    open.push(static_cast<std::uint64_t>(s.distance * key_scale), {s.cell, s.distance});
  }
  const float diag = res * std::sqrt(2.0f);
  const auto& cells = costmap.cells();
  while (!open.empty()) {
    const Reached r = open.pop().second;
    const int c = r.cell;
    const float dc = d[c];
    if (r.distance > dc) continue;  // a stale entry: a shorter way was found after it
    // A cell narrower than the robot is reached but not gone through (seeds excepted): see
    // the header.
    if (narrow_[static_cast<std::size_t>(c)] && !seeded_[static_cast<std::size_t>(c)]) continue;
    const int x = c % w, y = c / w;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const int n = ny * w + nx;
        if (cells[n] >= kInscribed) continue;
        const float nd = dc + (dx && dy ? diag : res);
        if (nd < d[n]) {
          d[n] = nd;
          open.push(static_cast<std::uint64_t>(nd * key_scale), {n, nd});
        }
      }
    }
  }
}

ControlResult DwaController::computeVelocity(const ControlInput& in) {
  ControlResult r;
  const Costmap& cm = *in.costmap;
  Footprint fp = padded(in.footprint, 0.5 * cm.resolution());
  // Already touching: drop the padding; still touching, escape mode (see the header).
  int start_depth = 0;
  if (footprintCost(cm, fp, in.pose, kNoInformation) >= kLethal) {
    fp = in.footprint;
    start_depth = footprintLethalCells(cm, fp, in.pose);
  }
  const VelocityLimits& lim = params_.limits;
  if (in.path.empty()) {
    r.reason = "no plan to follow";
    return r;
  }
  // The plan inside the local window seeds the path distances; its last point there is the
  // local goal.
  std::vector<int> path_cells;
  std::vector<double> path_along;  // m along the plan from its start to each of path_cells
  int goal_cell = -1;
  std::size_t goal_index = 0;
  double travelled = 0.0;
  for (std::size_t i = 0; i < in.path.size(); ++i) {
    if (i > 0) {
      travelled += std::hypot(in.path[i].x - in.path[i - 1].x, in.path[i].y - in.path[i - 1].y);
    }
    int cx, cy;
    if (!cm.worldToCell(in.path[i].x, in.path[i].y, &cx, &cy)) break;
    const int c = static_cast<int>(cm.index(cx, cy));
    if (cm.cells()[c] >= kInscribed) continue;  // a plan point that is now blocked
    path_cells.push_back(c);
    path_along.push_back(travelled);
    goal_cell = c;
    goal_index = i;
  }
  if (goal_cell < 0) {
    r.reason = "the plan is blocked or outside the local costmap";
    return r;
  }
  // Off the plan: the straight distance to its nearest cell (an exact distance transform);
  // to the local goal: along free cells, so a rollout is not drawn through a wall.
  {
    on_path_.assign(cm.cells().size(), 0);
    for (int c : path_cells) on_path_[static_cast<std::size_t>(c)] = 1;
    const std::vector<float>& cells = path_transform_.compute(cm.width(), cm.height(), on_path_);
    const float res = static_cast<float>(cm.resolution());
    path_dist_.resize(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) path_dist_[i] = cells[i] * res;
  }
  // Where the robot cannot pass: nearer an obstacle than half its width, read from the
  // inflated cost as A* reads its narrow cells (clearanceCost). Cells below kInscribed can be
  // that near when the base's origin is not its middle (the alternative robot's is 0.11 m from
  // its rear): a 0.15 m gap where two of the office's walls meet let the search through into
  // the next room.
  {
    const std::uint8_t from =
        clearanceCost(0.5 * footprintWidth(in.footprint), inscribedRadius(in.footprint),
                      params_.inflation_radius, params_.cost_scaling_factor);
    const auto& cells = cm.cells();
    narrow_.resize(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) narrow_[i] = cells[i] >= from;
  }
  // To the local goal the plan's way: every plan cell seeds the search with what is left of
  // the plan from it, so a cell's distance is the way to the plan and then along it. Seeded
  // at the local goal alone (base_local_planner's goal map) a way round something that the
  // plan does not take, or a corner cut tighter than the plan's, scored as progress, and
  // the robot could stand at a corridor's corner or a door turning back and forth, each
  // rollout along the plan scoring no better than standing.
  seeds_.clear();
  for (std::size_t k = 0; k < path_cells.size(); ++k) {
    seeds_.push_back({path_cells[k], static_cast<float>(path_along.back() - path_along[k])});
  }
  distanceGrid(cm, seeds_, &goal_dist_);
  const geometry::Pose2& local_goal = in.path[goal_index];
  const bool final_goal = goal_index + 1 == in.path.size();
  const double dist_to_goal = std::hypot(in.goal.x - in.pose.x, in.goal.y - in.pose.y);

  // Heading check: the plan point `lookahead` ahead.
  double along = 0.0;
  geometry::Pose2 carrot = in.path.back();
  for (std::size_t i = 1; i < in.path.size(); ++i) {
    along += std::hypot(in.path[i].x - in.path[i - 1].x, in.path[i].y - in.path[i - 1].y);
    if (along >= params_.lookahead) {
      carrot = in.path[i];
      break;
    }
  }
  const double to_carrot = std::hypot(carrot.x - in.pose.x, carrot.y - in.pose.y);
  if (to_carrot > 1e-3) {
    const double heading_err = geometry::normalizeAngle(
        std::atan2(carrot.y - in.pose.y, carrot.x - in.pose.x) - in.pose.yaw);
    if (std::fabs(heading_err) > params_.rotate_to_heading_angle &&
        rotationClear(cm, fp, in.pose, heading_err)) {
      Twist2 cmd;
      const double w = std::min(lim.max_vel_theta,
                                std::sqrt(2.0 * lim.acc_lim_theta * 0.5 * std::fabs(heading_err)));
      cmd.w = std::copysign(std::max(w, lim.min_in_place_vel_theta), heading_err);
      r.cmd = clampToLimits(cmd, in.velocity, lim, in.dt);
      r.local_plan = rollout(in.pose, r.cmd);
      r.ok = true;
      return r;
    }
  }

  // The dynamic window.
  const double vmin = std::max(lim.min_vel_x, in.velocity.v - lim.acc_lim_x * in.dt);
  double vmax = std::min(lim.max_vel_x, in.velocity.v + lim.acc_lim_x * in.dt);
  {
    // Slow enough to stop at the goal: v <= sqrt(2 b d), a profile that braking at b follows,
    // with b a quarter of acc_lim_x. Braking is asked of the measured speed a period at a
    // time, so a base that lags its commands, or a cycle that comes late on a loaded machine,
    // brakes at less than the limit: with b = a/2 (the bound before) the robot fell behind the
    // profile, came in at 0.45 m/s and stopped 0.10 m past its goal (CI, 2026-12-22). Applied
    // whether or not the plan's last cell is free; far from the goal it is above max_vel_x.
    vmax = std::min(vmax, std::max(0.05, std::sqrt(0.5 * lim.acc_lim_x * dist_to_goal)));
    vmax = std::max(vmax, vmin);
  }
  const double wmin = std::max(-lim.max_vel_theta, in.velocity.w - lim.acc_lim_theta * in.dt);
  const double wmax = std::min(lim.max_vel_theta, in.velocity.w + lim.acc_lim_theta * in.dt);
  const int nv = params_.vx_samples, nw = params_.vth_samples;
  double best = INFINITY;
  bool best_cut = true;
  Twist2 best_cmd;
  Path best_traj;
  const int w = cm.width(), h = cm.height();
  // A distance at a point, interpolated between the four cell centres round it: a rollout
  // 2 cm long must score its 2 cm. Read cell by cell, every short rollout ended in the cell it
  // began in, scored the same as turning on the spot, and a robot just started (its window
  // up to 0.1 m/s) could stand in a door turning back and forth. Next to a cell the search
  // did not reach (a wall), the point's own cell.
  auto gridAt = [&](const std::vector<float>& g, double x, double y) {
    int cx, cy;
    if (!cm.worldToCell(x, y, &cx, &cy)) return kFar;
    const float own = g[static_cast<std::size_t>(cy) * w + cx];
    if (own >= kFar) return kFar;
    if (w < 2 || h < 2) return own;
    const double gx = (x - cm.originX()) / cm.resolution() - 0.5;
    const double gy = (y - cm.originY()) / cm.resolution() - 0.5;
    const int x0 = std::clamp(static_cast<int>(std::floor(gx)), 0, w - 2);
    const int y0 = std::clamp(static_cast<int>(std::floor(gy)), 0, h - 2);
    const float tx = static_cast<float>(std::clamp(gx - x0, 0.0, 1.0));
    const float ty = static_cast<float>(std::clamp(gy - y0, 0.0, 1.0));
    const std::size_t i = static_cast<std::size_t>(y0) * w + x0;
    const float a = g[i], b = g[i + 1], c = g[i + w], d = g[i + w + 1];
    if (a >= kFar || b >= kFar || c >= kFar || d >= kFar) return own;
    return (a + (b - a) * tx) * (1.0f - ty) + (c + (d - c) * tx) * ty;
  };
  std::size_t rejected = 0, tried = 0;
  for (int i = 0; i < nv; ++i) {
    const double v = nv == 1 ? vmax : vmin + (vmax - vmin) * i / (nv - 1);
    for (int j = 0; j < nw; ++j) {
      const double wv = nw == 1 ? 0.0 : wmin + (wmax - wmin) * j / (nw - 1);
      if (std::fabs(v) < 1e-3 && std::fabs(wv) < lim.min_in_place_vel_theta * 0.5) continue;
      ++tried;
      const Twist2 cmd{v, wv};
      const Path traj = rollout(in.pose, cmd);
      std::uint8_t worst = 0;
      bool ok = true;
      int depth = start_depth;
      // Admissible (Fox, Burgard & Thrun 1997): free for as long as it takes to stop from
      // this command after one more period; a collision later only cuts the rollout short.
      const double t_stop =
          std::max(std::fabs(v) / lim.acc_lim_x, std::fabs(wv) / lim.acc_lim_theta) + in.dt;
      const double step_t = params_.sim_time / static_cast<double>(traj.size() - 1);
      std::size_t last = traj.size() - 1;
      bool collided = false;
      for (std::size_t k = 1; k < traj.size(); ++k) {
        const std::uint8_t c = footprintCost(cm, fp, traj[k], kNoInformation);
        if (c >= kLethal) {
          if (start_depth > 0) {
            const int d = footprintLethalCells(cm, fp, traj[k]);
            if (d > depth) {
              ok = false;
              break;
            }
            depth = d;
            continue;
          }
          if (k * step_t <= t_stop) ok = false;
          last = k - 1;
          collided = true;
          break;
        }
        depth = 0;
        worst = std::max(worst, c);
        // Past the goal: no need to look further (the approach slows down there anyway).
        if (final_goal &&
            std::hypot(traj[k].x - in.goal.x, traj[k].y - in.goal.y) <
                0.5 * std::hypot(traj[0].x - in.goal.x, traj[0].y - in.goal.y) &&
            std::fabs(v) * params_.sim_time > dist_to_goal) {
          last = k;
          break;
        }
      }
      if (ok && depth > 0) ok = false;  // still touching at the end: not out
      if (!ok || last == 0) {
        ++rejected;
        continue;
      }
      const geometry::Pose2& end = traj[last];
      const float pd = gridAt(path_dist_, end.x, end.y);
      const float gd = gridAt(goal_dist_, end.x, end.y);
      const double fx = end.x + params_.forward_point_distance * std::cos(end.yaw);
      const double fy = end.y + params_.forward_point_distance * std::sin(end.yaw);
      float fd = gridAt(path_dist_, fx, fy);
      if (fd >= kFar) fd = pd;
      if (pd >= kFar || gd >= kFar) {
        ++rejected;
        continue;
      }
      double score = params_.path_distance_bias * pd + params_.goal_distance_bias * gd +
                     params_.occdist_scale * worst + params_.twirling_scale * std::fabs(wv);
      // Near the final goal the forward point would pull past it: align only when far.
      if (!(final_goal && dist_to_goal < 2.0 * params_.forward_point_distance)) {
        score += params_.path_distance_bias * fd;
      } else {
        // At the end the precise position counts: the end point's straight distance.
        score += params_.goal_distance_bias * 2.0 *
                 std::hypot(end.x - local_goal.x, end.y - local_goal.y);
      }
      // A rollout cut short by a later collision is taken only when no whole one is free.
      const bool cut = collided;
      if (cut != best_cut ? !cut : score < best) {
        best = score;
        best_cut = cut;
        best_cmd = cmd;
        best_traj.assign(traj.begin(), traj.begin() + static_cast<std::ptrdiff_t>(last) + 1);
      }
    }
  }
  if (!std::isfinite(best)) {
    r.reason = "every trajectory collides (" + std::to_string(rejected) + " of " +
               std::to_string(tried) + " rollouts blocked)";
    return r;
  }
  r.ok = true;
  r.cmd = clampToLimits(best_cmd, in.velocity, lim, in.dt);
  r.local_plan = std::move(best_traj);
  return r;
}

}  // namespace whereami::nav
