#include "whereami/nav/footprint.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace whereami::nav {
namespace {

double cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

double distanceToSegment(const Point2& p, const Point2& a, const Point2& b) {
  const double vx = b.x - a.x, vy = b.y - a.y;
  const double len2 = vx * vx + vy * vy;
  double t = len2 > 0.0 ? ((p.x - a.x) * vx + (p.y - a.y) * vy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.x - (a.x + t * vx), p.y - (a.y + t * vy));
}

}  // namespace

Footprint convexHull(std::vector<Point2> p) {
  std::sort(p.begin(), p.end(), [](const Point2& a, const Point2& b) {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
  });
  p.erase(std::unique(p.begin(), p.end(),
                      [](const Point2& a, const Point2& b) { return a.x == b.x && a.y == b.y; }),
          p.end());
  if (p.size() < 3) return p;
  // Andrew's monotone chain. Points within a hair (cross product 1e-8 m^2: 0.1 um off a
  // 0.1 m edge) of a hull edge are dropped: a URDF's rotated cylinders project onto rows of
  // points that are collinear but for rounding, and every vertex costs in each check.
  constexpr double kCollinear = 1e-8;
  Footprint hull(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p[i]) <= kCollinear) --k;
    hull[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], p[i - 1]) <= kCollinear) --k;
    hull[k++] = p[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

Footprint footprintFromModel(const sim::RobotModel& model) {
  std::vector<Point2> points;
  constexpr int kRound = 16;  // points on a circle
  for (const auto& part : model.collision) {
    const Eigen::Vector3d h = 0.5 * part.size;
    std::vector<Eigen::Vector3d> local;
    switch (part.type) {
      case sim::CollisionPart::Type::kBox:
        for (int i = 0; i < 8; ++i) {
          local.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(),
                             i & 4 ? h.z() : -h.z());
        }
        break;
      case sim::CollisionPart::Type::kCylinder:
        for (int i = 0; i < kRound; ++i) {
          const double a = 2.0 * M_PI * i / kRound;
          for (double z : {-h.z(), h.z()}) {
            local.emplace_back(h.x() * std::cos(a), h.x() * std::sin(a), z);
          }
        }
        break;
      case sim::CollisionPart::Type::kSphere:
        for (int i = 0; i < kRound; ++i) {
          const double a = 2.0 * M_PI * i / kRound;
          local.emplace_back(h.x() * std::cos(a), h.x() * std::sin(a), 0.0);
        }
        break;
    }
    for (const auto& q : local) {
      const Eigen::Vector3d w = part.pose_in_base * q;
      points.push_back({w.x(), w.y()});
    }
  }
  Footprint hull = convexHull(points);
  if (hull.size() < 3) {
    throw std::invalid_argument("the robot model has no collision geometry to make a footprint of");
  }
  return hull;
}

Footprint parseFootprint(const std::string& text) {
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument("footprint '" + text +
                                "' is not a list of [x, y] points: " + e.msg);
  }
  if (!node.IsSequence() || node.size() < 3) {
    throw std::invalid_argument("footprint '" + text +
                                "' must be a list of at least 3 [x, y] points");
  }
  std::vector<Point2> points;
  for (const auto& p : node) {
    if (!p.IsSequence() || p.size() != 2) {
      throw std::invalid_argument("footprint '" + text + "': every point must be [x, y]");
    }
    Point2 q;
    try {
      q = {p[0].as<double>(), p[1].as<double>()};
    } catch (const YAML::Exception&) {
      throw std::invalid_argument("footprint '" + text + "': a coordinate is not a number");
    }
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) {
      throw std::invalid_argument("footprint '" + text + "': a coordinate is not finite");
    }
    points.push_back(q);
  }
  Footprint hull = convexHull(points);
  if (hull.size() < 3) throw std::invalid_argument("footprint '" + text + "' has no area");
  return hull;
}

std::string toString(const Footprint& footprint) {
  std::ostringstream s;
  s.precision(4);
  s << "[";
  for (std::size_t i = 0; i < footprint.size(); ++i) {
    s << (i ? ", " : "") << "[" << footprint[i].x << ", " << footprint[i].y << "]";
  }
  s << "]";
  return s.str();
}

Footprint padded(const Footprint& footprint, double padding) {
  Footprint f = footprint;
  for (auto& p : f) {
    p.x += std::copysign(padding, p.x);
    p.y += std::copysign(padding, p.y);
  }
  return f;
}

Footprint circleFootprint(double radius) {
  if (!(radius > 0.0) || !std::isfinite(radius)) {
    throw std::invalid_argument("robot_radius must be a positive number");
  }
  Footprint f;
  constexpr int kSides = 16;
  // The polygon circumscribes the circle, so the robot is inside it.
  const double r = radius / std::cos(M_PI / kSides);
  for (int i = 0; i < kSides; ++i) {
    const double a = 2.0 * M_PI * (i + 0.5) / kSides;
    f.push_back({r * std::cos(a), r * std::sin(a)});
  }
  return f;
}

double inscribedRadius(const Footprint& f) {
  if (f.size() < 3) return 0.0;
  double best = INFINITY;
  bool inside = true;
  const Point2 o{0.0, 0.0};
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Point2& a = f[i];
    const Point2& b = f[(i + 1) % f.size()];
    if (cross(a, b, o) < 0.0) inside = false;
    best = std::min(best, distanceToSegment(o, a, b));
  }
  return inside ? best : 0.0;
}

double footprintWidth(const Footprint& f) {
  if (f.size() < 3) return 0.0;
  double best = INFINITY;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Point2& a = f[i];
    const Point2& b = f[(i + 1) % f.size()];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    if (len < 1e-12) continue;
    double far = 0.0;
    for (const auto& p : f) {
      far = std::max(far, std::fabs((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)) / len);
    }
    best = std::min(best, far);
  }
  return std::isfinite(best) ? best : 0.0;
}

double circumscribedRadius(const Footprint& f) {
  double best = 0.0;
  for (const auto& p : f) best = std::max(best, std::hypot(p.x, p.y));
  return best;
}

Footprint transformed(const Footprint& footprint, const geometry::Pose2& pose) {
  Footprint out(footprint.size());
  for (std::size_t i = 0; i < footprint.size(); ++i) {
    pose.transformPoint(footprint[i].x, footprint[i].y, &out[i].x, &out[i].y);
  }
  return out;
}

std::uint8_t footprintCost(const Costmap& costmap, const Footprint& footprint,
                           const geometry::Pose2& pose, std::uint8_t outside) {
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  std::uint8_t worst = 0;
  int first_x = 0, first_y = 0, prev_x = 0, prev_y = 0;
  for (std::size_t i = 0; i <= footprint.size(); ++i) {
    int cx, cy;
    if (i < footprint.size()) {
      const Point2& p = footprint[i];
      costmap.worldToCellUnbounded(pose.x + c * p.x - s * p.y, pose.y + s * p.x + c * p.y, &cx,
                                   &cy);
    } else {
      cx = first_x;
      cy = first_y;
    }
    if (i == 0) {
      first_x = cx;
      first_y = cy;
    } else {
      const bool whole = traceLine(prev_x, prev_y, cx, cy, [&](int x, int y) {
        worst = std::max(worst, costmap.get(x, y, outside));
        return worst < kLethal;
      });
      if (!whole) return worst;
    }
    prev_x = cx;
    prev_y = cy;
  }
  return worst;
}

int footprintLethalCells(const Costmap& costmap, const Footprint& footprint,
                         const geometry::Pose2& pose) {
  // The whole area, not the outline: backing a robot out of an obstacle it is pressed into
  // takes its area out of it monotonically, while the outline's sides can cross more of the
  // obstacle's cells than its front did (and a robot stuck in a mark would never get out).
  int count = 0;
  for (const auto& [x, y] : footprintCells(costmap, footprint, pose)) {
    if (costmap.get(x, y, kNoInformation) >= kLethal) ++count;
  }
  return count;
}

std::vector<std::pair<int, int>> footprintCells(const Costmap& costmap, const Footprint& footprint,
                                                const geometry::Pose2& pose) {
  std::vector<std::pair<int, int>> cells;
  if (footprint.size() < 3 || costmap.empty()) return cells;
  const Footprint f = transformed(footprint, pose);
  double min_y = INFINITY, max_y = -INFINITY;
  for (const auto& p : f) {
    min_y = std::min(min_y, p.y);
    max_y = std::max(max_y, p.y);
  }
  const double res = costmap.resolution();
  // Scan-line fill at each cell row's centre, plus the outline so thin slivers count too.
  int row0, row1, dummy;
  costmap.worldToCellUnbounded(0.0, min_y, &dummy, &row0);
  costmap.worldToCellUnbounded(0.0, max_y, &dummy, &row1);
  for (int cy = std::max(row0, 0); cy <= std::min(row1, costmap.height() - 1); ++cy) {
    const double y = costmap.originY() + (cy + 0.5) * res;
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const Point2& a = f[i];
      const Point2& b = f[(i + 1) % f.size()];
      if ((a.y <= y && b.y >= y) || (b.y <= y && a.y >= y)) {
        const double x = a.y == b.y ? a.x : a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
        lo = std::min({lo, x, a.y == b.y ? b.x : x});
        hi = std::max({hi, x, a.y == b.y ? b.x : x});
      }
    }
    if (!(lo <= hi)) continue;
    int x0, x1, unused;
    costmap.worldToCellUnbounded(lo, y, &x0, &unused);
    costmap.worldToCellUnbounded(hi, y, &x1, &unused);
    for (int cx = std::max(x0, 0); cx <= std::min(x1, costmap.width() - 1); ++cx) {
      cells.emplace_back(cx, cy);
    }
  }
  int prev_x = 0, prev_y = 0;
  for (std::size_t i = 0; i <= f.size(); ++i) {
    int cx, cy;
    const Point2& p = f[i % f.size()];
    costmap.worldToCellUnbounded(p.x, p.y, &cx, &cy);
    if (i > 0) {
      traceLine(prev_x, prev_y, cx, cy, [&](int x, int y) {
        if (costmap.contains(x, y)) cells.emplace_back(x, y);
        return true;
      });
    }
    prev_x = cx;
    prev_y = cy;
  }
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  return cells;
}

}  // namespace whereami::nav
