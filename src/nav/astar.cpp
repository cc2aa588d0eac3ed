#include "whereami/nav/astar.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace whereami::nav {

std::uint8_t clearanceCost(double distance, double inscribed_radius, double inflation_radius,
                           double cost_scaling_factor) {
  if (distance <= inscribed_radius) return kInscribed;
  if (distance > inflation_radius) return 1;
  const double factor = std::exp(-cost_scaling_factor * (distance - inscribed_radius));
  return static_cast<std::uint8_t>(std::max(1.0, (kInscribed - 1) * factor));
}

double narrowDistance(const Footprint& footprint, double resolution) {
  return circumscribedRadius(footprint) + 1.5 * resolution;
}

double planningInflationRadius(const Footprint& footprint, double resolution, double configured) {
  return std::max(configured, narrowDistance(footprint, resolution) + resolution);
}

void setHeadings(Path* path, double goal_yaw) {
  Path& p = *path;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    p[i].yaw = std::atan2(p[i + 1].y - p[i].y, p[i + 1].x - p[i].x);
  }
  if (!p.empty()) p.back().yaw = goal_yaw;
}

double pathLength(const Path& path) {
  double l = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    l += std::hypot(path[i].x - path[i - 1].x, path[i].y - path[i - 1].y);
  }
  return l;
}

double AStarPlanner::cellWeight(std::uint8_t c) const {
  std::uint8_t v = c;
  if (v == kNoInformation && params_.allow_unknown) v = kFreeSpace;
  double w = params_.neutral_cost + params_.cost_factor * v;
  if (v >= narrow_from_) w += params_.narrow_penalty;
  return w;
}

std::vector<int> AStarPlanner::search(const Costmap& costmap, int start, int goal,
                                      double escape_cells, double* cost,
                                      const CancelChecker& cancel) const {
  const int w = costmap.width(), h = costmap.height();
  const std::size_t n = static_cast<std::size_t>(w) * h;
  if (nodes_.size() != n) {
    nodes_.assign(n, Node{0.0f, -1, 0, 0});
    generation_ = 0;
  }
  if (++generation_ == 0) {
    for (Node& node : nodes_) node.visited = node.closed = 0;
    generation_ = 1;
  }
  Node* const nodes = nodes_.data();
  const auto& cells = costmap.cells();
  const int sx = start % w, sy = start / w, gx = goal % w, gy = goal / w;
  const double escape2 = escape_cells * escape_cells;
  // Per cost value: the weight of entering such a cell, or < 0 when it cannot be entered
  // (-2: only near the start, the escape from a wall).
  float weight[256];
  for (int c = 0; c < 256; ++c) {
    const auto v = static_cast<std::uint8_t>(c);
    if (v == kNoInformation) {
      weight[c] = params_.allow_unknown ? static_cast<float>(cellWeight(v)) : -1.0f;
    } else if (v < params_.lethal_cost) {
      weight[c] = static_cast<float>(cellWeight(v));
    } else {
      weight[c] = v >= kLethal ? -1.0f : -2.0f;
    }
  }
  // Octile distance times the neutral cost: the exact cost of an obstacle-free 8-connected
  // path through free cells, so admissible and consistent, and much tighter than Euclidean
  // (fewer cells expanded on open ground).
  const float diag_extra = static_cast<float>(std::sqrt(2.0) - 1.0);
  const float neutral = static_cast<float>(params_.neutral_cost);
  auto heuristic = [&](int x, int y) {
    const int dx = std::abs(x - gx), dy = std::abs(y - gy);
    return (static_cast<float>(std::max(dx, dy)) +
            diag_extra * static_cast<float>(std::min(dx, dy))) *
           neutral;
  };
  // The open list: a radix heap on f quantised to a thousandth of neutral_cost. A* with a
  // consistent heuristic pops f in non-decreasing order, all a radix heap needs; it was a
  // binary heap, whose sifts were half of the search on a large map. The quantum bounds how far
  // from optimal the path can be: less than one, absolute (the costs themselves stay float).
  const double key_scale = 1000.0 / params_.neutral_cost;
  util::RadixHeap<int>& open = open_;
  open.clear();
  auto push = [&](float f, int cell) {
    open.push(static_cast<std::uint64_t>(f * key_scale), cell);
  };
  nodes[start].g = 0.0f;
  nodes[start].parent = -1;
  nodes[start].visited = generation_;
  push(heuristic(sx, sy), start);
  constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  const float diag = static_cast<float>(std::sqrt(2.0));
  const float kLen[8] = {1.0f, 1.0f, 1.0f, 1.0f, diag, diag, diag, diag};
  std::size_t expanded = 0;
  bool found = false;
  while (!open.empty()) {
    const int cur = open.pop().second;
    if (cur == goal) {
      found = true;
      break;
    }
    // Expanded already (a stale entry: the heuristic is consistent, the first was optimal).
    Node& here = nodes[cur];
    if (here.closed == generation_) continue;
    here.closed = generation_;
    if (cancel && (expanded++ & 4095) == 0 && cancel()) return {};
    const int x = cur % w, y = cur / w;
    const float gc = here.g;
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
      const int nb = ny * w + nx;
      float wt = weight[cells[nb]];
      if (wt < 0.0f) {
        if (wt < -1.5f && double(nx - sx) * (nx - sx) + double(ny - sy) * (ny - sy) <= escape2) {
          wt = static_cast<float>(cellWeight(cells[nb]));
        } else {
          continue;
        }
      }
      const float ng = gc + kLen[k] * wt;
      Node& there = nodes[nb];
      if (there.visited == generation_ && ng >= there.g) continue;
      there.visited = generation_;
      there.g = ng;
      there.parent = cur;
      push(ng + heuristic(nx, ny), nb);
    }
  }
  if (!found) return {};
  std::vector<int> path;
  for (int c = goal; c != -1; c = nodes[c].parent) path.push_back(c);
  std::reverse(path.begin(), path.end());
  if (cost) *cost = nodes[goal].g;
  return path;
}

PlanResult AStarPlanner::plan(const Costmap& costmap, const Footprint& footprint,
                              const geometry::Pose2& start, const geometry::Pose2& goal,
                              const CancelChecker& cancel) {
  PlanResult r;
  r.goal_used = goal;
  const double inscribed = inscribedRadius(footprint);
  setNarrowFrom(clearanceCost(narrowDistance(footprint, costmap.resolution()), inscribed,
                              params_.inflation_radius, params_.cost_scaling_factor));
  int sx, sy, gx, gy;
  if (!costmap.worldToCell(start.x, start.y, &sx, &sy)) {
    r.reason = "the robot is outside the costmap";
    return r;
  }
  if (!costmap.worldToCell(goal.x, goal.y, &gx, &gy)) {
    r.reason = "the goal is outside the map";
    return r;
  }
  const int w = costmap.width();
  auto free_enough = [&](int x, int y) {
    const std::uint8_t c = costmap.at(x, y);
    return c == kNoInformation ? params_.allow_unknown : c < params_.lethal_cost;
  };
  if (!free_enough(gx, gy)) {
    // The nearest passable cell within default_tolerance (cheapest among equally near).
    const double res = costmap.resolution();
    const int reach = static_cast<int>(std::ceil(params_.default_tolerance / res));
    double best = INFINITY;
    int bx = -1, by = -1;
    for (int y = gy - reach; y <= gy + reach; ++y) {
      for (int x = gx - reach; x <= gx + reach; ++x) {
        if (!costmap.contains(x, y) || !free_enough(x, y)) continue;
        double cx, cy;
        costmap.cellCentre(x, y, &cx, &cy);
        const double d = std::hypot(cx - goal.x, cy - goal.y);
        if (d > params_.default_tolerance) continue;
        const double key = d + 1e-6 * costmap.at(x, y);
        if (key < best) {
          best = key;
          bx = x;
          by = y;
        }
      }
    }
    if (bx < 0) {
      r.reason = costmap.at(gx, gy) == kNoInformation
                     ? "the goal is in unknown space"
                     : "the goal is in an obstacle (no free cell within default_tolerance " +
                           std::to_string(params_.default_tolerance) + " m)";
      return r;
    }
    gx = bx;
    gy = by;
    costmap.cellCentre(gx, gy, &r.goal_used.x, &r.goal_used.y);
  }
  const double escape = std::max(2.0, circumscribedRadius(footprint) / costmap.resolution());
  double cost = 0.0;
  const std::vector<int> cells = search(costmap, sy * w + sx, gy * w + gx, escape, &cost, cancel);
  if (cells.empty()) {
    r.reason = cancel && cancel() ? "cancelled" : "no path to the goal";
    return r;
  }
  r.cost = cost;
  // Shortcuts: from each kept cell, the farthest later cell reachable in a straight line that
  // is no costlier than the grid path between them (the same metric) and whose footprint,
  // heading along it, stays off lethal cells.
  std::vector<int> kept{cells.front()};
  if (params_.smooth) {
    // Cumulative grid-path cost, to compare a shortcut with the part it replaces.
    std::vector<double> cum(cells.size(), 0.0);
    for (std::size_t i = 1; i < cells.size(); ++i) {
      const int a = cells[i - 1], b = cells[i];
      const bool diag = (a % w != b % w) && (a / w != b / w);
      cum[i] = cum[i - 1] + (diag ? std::sqrt(2.0) : 1.0) * cellWeight(costmap.cells()[b]);
    }
    auto straightCost = [&](int a, int b, double* out) {
      const int ax = a % w, ay = a / w, bx = b % w, by = b / w;
      const double len = std::hypot(bx - ax, by - ay);
      int count = 0;
      double sum = 0.0;
      bool ok = traceLine(ax, ay, bx, by, [&](int x, int y) {
        if (x == ax && y == ay) return true;
        const std::uint8_t c = costmap.at(x, y);
        if (c >= params_.lethal_cost && !(c == kNoInformation && params_.allow_unknown)) {
          return false;
        }
        sum += cellWeight(c);
        ++count;
        return true;
      });
      if (!ok || count == 0) return false;
      *out = sum / count * len;  // mean weight times the length
      return true;
    };
    auto footprintClear = [&](int a, int b) {
      double ax, ay, bx, by;
      costmap.cellCentre(a % w, a / w, &ax, &ay);
      costmap.cellCentre(b % w, b / w, &bx, &by);
      const double yaw = std::atan2(by - ay, bx - ax);
      const double len = std::hypot(bx - ax, by - ay);
      for (double s = 0.0; s <= len; s += 2.0 * costmap.resolution()) {
        const geometry::Pose2 p{ax + s * std::cos(yaw), ay + s * std::sin(yaw), yaw};
        if (footprintCost(costmap, footprint, p, kLethal) >= kLethal) return false;
      }
      return true;
    };
    // Shortcuts reach at most this far along the path (bounds the work on long paths).
    const std::size_t look = static_cast<std::size_t>(std::max(8.0, 3.0 / costmap.resolution()));
    std::size_t i = 0;
    while (i + 1 < cells.size()) {
      std::size_t best = i + 1;
      const std::size_t last = std::min(cells.size() - 1, i + look);
      for (std::size_t j = i + 2; j <= last; ++j) {
        double c = 0.0;
        if (!straightCost(cells[i], cells[j], &c)) break;
        if (c <= cum[j] - cum[i] + 1e-9) best = j;
      }
      while (best > i + 1 && !footprintClear(cells[i], cells[best])) --best;
      kept.push_back(cells[best]);
      i = best;
    }
  } else {
    kept = cells;
  }
  // Densify to about one pose per cell, start and goal exact.
  const double res = costmap.resolution();
  r.path.push_back({start.x, start.y, start.yaw});
  for (std::size_t k = 1; k < kept.size(); ++k) {
    double ax, ay, bx, by;
    if (k == 1) {
      ax = start.x;
      ay = start.y;
    } else {
      costmap.cellCentre(kept[k - 1] % w, kept[k - 1] / w, &ax, &ay);
    }
    if (k + 1 == kept.size()) {
      bx = r.goal_used.x;
      by = r.goal_used.y;
    } else {
      costmap.cellCentre(kept[k] % w, kept[k] / w, &bx, &by);
    }
    const double len = std::hypot(bx - ax, by - ay);
    const int steps = std::max(1, static_cast<int>(std::ceil(len / res)));
    for (int s = 1; s <= steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      r.path.push_back({ax + t * (bx - ax), ay + t * (by - ay), 0.0});
    }
  }
  if (r.path.size() == 1) r.path.push_back({r.goal_used.x, r.goal_used.y, goal.yaw});
  setHeadings(&r.path, goal.yaw);
  r.ok = true;
  return r;
}

}  // namespace whereami::nav
