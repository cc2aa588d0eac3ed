#include "whereami/nav/layers.hpp"

#include <algorithm>
#include <cmath>

#include "whereami/map/cells.hpp"
#include "whereami/map/distance_transform.hpp"

namespace whereami::nav {

// --- static ---------------------------------------------------------------------------------

StaticLayer::StaticLayer(const map::OccupancyGrid& map, bool track_unknown_space)
    : costs_(map.width(), map.height(), map.resolution(), 0.0, 0.0),
      map_yaw_(map.origin().yaw),
      map_origin_(map.origin()),
      track_unknown_(track_unknown_space) {
  const auto occupied = map::cellMask(map, map::CellClass::kOccupied);
  const auto free = map::cellMask(map, map::CellClass::kFree);
  auto& c = costs_.cells();
  for (std::size_t i = 0; i < c.size(); ++i) {
    c[i] = occupied[i] ? kLethal
           : free[i]   ? kFreeSpace
                       : (track_unknown_ ? kNoInformation : kFreeSpace);
  }
}

void StaticLayer::updateCosts(Costmap& master, double) {
  const std::uint8_t beyond = track_unknown_ ? kNoInformation : kFreeSpace;
  // The costmap's cell centres in the map grid's own frame (origin corner, axes along rows).
  const geometry::Pose2 costmap_in_grid = map_origin_.inverse().compose(map_in_costmap_.inverse());
  const double res = costs_.resolution();
  const double c = std::cos(costmap_in_grid.yaw), s = std::sin(costmap_in_grid.yaw);
  // The global costmap on its own map: cell for cell, row by row (a whole-cell offset).
  if (std::fabs(costmap_in_grid.yaw) < 1e-9 && std::fabs(master.resolution() - res) < 1e-12) {
    const double sx = (costmap_in_grid.x + master.originX()) / res;
    const double sy = (costmap_in_grid.y + master.originY()) / res;
    const double rx = std::round(sx), ry = std::round(sy);
    if (std::fabs(sx - rx) < 1e-6 && std::fabs(sy - ry) < 1e-6) {
      const int dx = static_cast<int>(rx), dy = static_cast<int>(ry);
      for (int cy = 0; cy < master.height(); ++cy) {
        const int gy = cy + dy;
        for (int cx = 0; cx < master.width(); ++cx) {
          const int gx = cx + dx;
          master.at(cx, cy) = costs_.contains(gx, gy) ? costs_.at(gx, gy) : beyond;
        }
      }
      return;
    }
  }
  for (int cy = 0; cy < master.height(); ++cy) {
    double y0x, y0y;
    master.cellCentre(0, cy, &y0x, &y0y);
    for (int cx = 0; cx < master.width(); ++cx) {
      const double x = y0x + cx * master.resolution(), y = y0y;
      const double gx = costmap_in_grid.x + c * x - s * y;
      const double gy = costmap_in_grid.y + s * x + c * y;
      const double fx = std::floor(gx / res), fy = std::floor(gy / res);
      std::uint8_t v = beyond;
      if (fx >= 0.0 && fy >= 0.0 && fx < costs_.width() && fy < costs_.height()) {
        v = costs_.at(static_cast<int>(fx), static_cast<int>(fy));
      }
      master.at(cx, cy) = v;  // the first layer: overwrite
    }
  }
}

// --- obstacles ------------------------------------------------------------------------------

LaserObservation observationFromScan(const std::vector<float>& ranges, double angle_min,
                                     double angle_increment, double range_min, double range_max,
                                     const geometry::Pose2& laser, bool flipped,
                                     double clear_range) {
  LaserObservation obs;
  obs.origin = {laser.x, laser.y};
  obs.ends.reserve(ranges.size());
  obs.hit.reserve(ranges.size());
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const double r = ranges[i];
    if (std::isnan(r) || r < range_min) continue;
    const bool hit = std::isfinite(r) && r < range_max;
    const double reach = hit ? r : clear_range;
    double a = angle_min + static_cast<double>(i) * angle_increment;
    if (flipped) a = -a;
    Point2 p;
    laser.transformPoint(reach * std::cos(a), reach * std::sin(a), &p.x, &p.y);
    obs.ends.push_back(p);
    obs.hit.push_back(hit);
  }
  return obs;
}

ObstacleLayer::ObstacleLayer(const ObstacleParams& params) : params_(params) {}

void ObstacleLayer::matchGeometry(const Costmap& master) {
  if (marks_.width() != master.width() || marks_.height() != master.height() ||
      marks_.resolution() != master.resolution()) {
    marks_ = Costmap(master.width(), master.height(), master.resolution(), master.originX(),
                     master.originY(), kFreeSpace);
    return;
  }
  marks_.moveOrigin(master.originX(), master.originY(), kFreeSpace);
}

void ObstacleLayer::addObservation(const LaserObservation& obs) {
  if (marks_.empty()) return;
  int ox, oy;
  marks_.worldToCellUnbounded(obs.origin.x, obs.origin.y, &ox, &oy);
  for (std::size_t i = 0; i < obs.ends.size(); ++i) {
    double ex = obs.ends[i].x, ey = obs.ends[i].y;
    const double dx = ex - obs.origin.x, dy = ey - obs.origin.y;
    const double range = std::hypot(dx, dy);
    if (!std::isfinite(range)) continue;
    if (range > params_.raytrace_range && range > 0.0) {
      ex = obs.origin.x + dx * params_.raytrace_range / range;
      ey = obs.origin.y + dy * params_.raytrace_range / range;
    }
    int cx, cy;
    marks_.worldToCellUnbounded(ex, ey, &cx, &cy);
    // Clear up to (not including) the end cell; stop where the ray leaves the grid for good.
    traceLine(ox, oy, cx, cy, [&](int x, int y) {
      if (x == cx && y == cy) return false;
      if (marks_.contains(x, y)) marks_.at(x, y) = kFreeSpace;
      return true;
    });
  }
  for (std::size_t i = 0; i < obs.ends.size(); ++i) {
    if (!obs.hit[i]) continue;
    const double range = std::hypot(obs.ends[i].x - obs.origin.x, obs.ends[i].y - obs.origin.y);
    if (!(range < params_.obstacle_range)) continue;
    int cx, cy;
    if (marks_.worldToCell(obs.ends[i].x, obs.ends[i].y, &cx, &cy)) marks_.at(cx, cy) = kLethal;
  }
}

void ObstacleLayer::updateCosts(Costmap& master, double) {
  if (marks_.width() != master.width() || marks_.height() != master.height()) return;
  const auto& m = marks_.cells();
  auto& out = master.cells();
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (m[i] == kLethal) out[i] = kLethal;
  }
}

void ObstacleLayer::clear() { marks_.fill(kFreeSpace); }

void ObstacleLayer::clearOutside(double x, double y, double distance) {
  for (int cy = 0; cy < marks_.height(); ++cy) {
    for (int cx = 0; cx < marks_.width(); ++cx) {
      double px, py;
      marks_.cellCentre(cx, cy, &px, &py);
      if (std::hypot(px - x, py - y) > distance) marks_.at(cx, cy) = kFreeSpace;
    }
  }
}

// --- bumper ---------------------------------------------------------------------------------

BumperLayer::BumperLayer(const BumperParams& params) : params_(params) {}

void BumperLayer::addContact(const Footprint& footprint, const geometry::Pose2& robot,
                             const Point2& contact, double now) {
  if (footprint.size() < 3) return;
  // The edge of the footprint nearest the contact point.
  std::size_t best = 0;
  double best_d = INFINITY;
  for (std::size_t i = 0; i < footprint.size(); ++i) {
    const Point2& a = footprint[i];
    const Point2& b = footprint[(i + 1) % footprint.size()];
    const double vx = b.x - a.x, vy = b.y - a.y;
    const double len2 = vx * vx + vy * vy;
    const double t =
        len2 > 0.0 ? std::clamp(((contact.x - a.x) * vx + (contact.y - a.y) * vy) / len2, 0.0, 1.0)
                   : 0.0;
    const double d = std::hypot(contact.x - (a.x + t * vx), contact.y - (a.y + t * vy));
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  const Point2& a = footprint[best];
  const Point2& b = footprint[(best + 1) % footprint.size()];
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  if (!(len > 0.0)) return;
  const double ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
  // Counter-clockwise polygon: the outward normal is the edge direction turned clockwise.
  const double nx = uy, ny = -ux;
  // The contact projected onto the edge's line is the strip's centre.
  const double along = (contact.x - a.x) * ux + (contact.y - a.y) * uy;
  const double mx = a.x + along * ux, my = a.y + along * uy;
  Mark mark;
  mark.until = now + params_.keep_time;
  const double step = 0.02;
  for (double s = -0.5 * params_.mark_width; s <= 0.5 * params_.mark_width + 1e-9; s += step) {
    for (double d = 0.0; d <= params_.mark_depth + 1e-9; d += step) {
      const double bx = mx + s * ux + d * nx, by = my + s * uy + d * ny;
      Point2 p;
      robot.transformPoint(bx, by, &p.x, &p.y);
      mark.cells.push_back(p);
      mark.in_base.push_back({bx, by});
    }
  }
  marks_.push_back(std::move(mark));
}

void BumperLayer::moveLastContact(const geometry::Pose2& robot, double now) {
  if (marks_.empty()) return;
  Mark& m = marks_.back();
  for (std::size_t i = 0; i < m.in_base.size(); ++i) {
    robot.transformPoint(m.in_base[i].x, m.in_base[i].y, &m.cells[i].x, &m.cells[i].y);
  }
  m.until = now + params_.keep_time;
}

void BumperLayer::updateCosts(Costmap& master, double now) {
  marks_.erase(
      std::remove_if(marks_.begin(), marks_.end(), [now](const Mark& m) { return m.until < now; }),
      marks_.end());
  for (const auto& m : marks_) {
    for (const auto& p : m.cells) {
      int cx, cy;
      if (master.worldToCell(p.x, p.y, &cx, &cy)) master.at(cx, cy) = kLethal;
    }
  }
}

std::size_t BumperLayer::activeMarks(double now) const {
  return static_cast<std::size_t>(
      std::count_if(marks_.begin(), marks_.end(), [now](const Mark& m) { return m.until >= now; }));
}

// --- inflation ------------------------------------------------------------------------------

std::uint8_t inflatedCost(double distance, double inscribed_radius, const InflationParams& p) {
  if (distance <= 0.0) return kLethal;
  if (distance <= inscribed_radius) return kInscribed;
  if (distance > p.inflation_radius) return kFreeSpace;
  const double factor = std::exp(-p.cost_scaling_factor * (distance - inscribed_radius));
  return static_cast<std::uint8_t>((kInscribed - 1) * factor);
}

void inflate(Costmap& costmap, double inscribed_radius, const InflationParams& params,
             InflationScratch* scratch) {
  if (costmap.empty()) return;
  InflationScratch own;
  if (!scratch) scratch = &own;
  auto& cells = costmap.cells();
  std::vector<std::uint8_t>& lethal = scratch->lethal;
  lethal.resize(cells.size());
  bool any = false;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    lethal[i] = cells[i] == kLethal;
    any = any || lethal[i];
  }
  if (!any) return;
  const std::vector<float>& d =
      scratch->distance.compute(costmap.width(), costmap.height(), lethal);
  const double res = costmap.resolution();
  // A table over distance in hundredths of a cell: the exp once per distinct distance.
  const double reach = params.inflation_radius / res;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (lethal[i] || d[i] > reach + 1e-6) continue;
    const std::uint8_t cost = inflatedCost(d[i] * res, inscribed_radius, params);
    std::uint8_t& old = cells[i];
    if (old == kNoInformation) {
      if (cost >= kInscribed) old = cost;  // costmap_2d: unknown stays unknown unless inscribed
    } else if (cost > old) {
      old = cost;
    }
  }
}

// --- the layered costmap --------------------------------------------------------------------

LayeredCostmap::LayeredCostmap(const Costmap& geometry, const InflationParams& inflation,
                               const Footprint& footprint, bool rolling_window)
    : master_(geometry),
      inflation_(inflation),
      footprint_(footprint),
      inscribed_(nav::inscribedRadius(footprint)),
      circumscribed_(nav::circumscribedRadius(footprint)),
      rolling_(rolling_window) {}

void LayeredCostmap::addLayer(std::unique_ptr<Layer> layer) {
  layer->matchGeometry(master_);
  layers_.push_back(std::move(layer));
  dirty_ = true;
}

void LayeredCostmap::centreOn(double x, double y) {
  if (!rolling_) return;
  const double ox = master_.originX(), oy = master_.originY();
  master_.moveOrigin(x - 0.5 * master_.sizeX(), y - 0.5 * master_.sizeY(), kFreeSpace);
  if (master_.originX() != ox || master_.originY() != oy) dirty_ = true;
  for (auto& l : layers_) l->matchGeometry(master_);
}

void LayeredCostmap::update(double now) {
  master_.fill(kFreeSpace);
  for (auto& l : layers_) l->updateCosts(master_, now);
  inflate(master_, inscribed_, inflation_, &inflation_scratch_);
  dirty_ = false;
}

void LayeredCostmap::clear() {
  for (auto& l : layers_) l->clear();
  dirty_ = true;
}

}  // namespace whereami::nav
