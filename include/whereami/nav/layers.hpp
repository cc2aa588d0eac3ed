// Layered costmap (after costmap_2d and Nav2): each layer writes its costs into one master
// grid in turn, then inflation spreads the lethal cells by the footprint.
//  - StaticLayer: the map (occupied -> lethal, free -> free, unknown -> no information), sampled
//    into the costmap's frame (the global costmap is the map itself; the local one rolls in
//    odom);
//  - ObstacleLayer: the laser: marks beam end points nearer than obstacle_range, and clears the
//    cells each beam passed through up to raytrace_range (so a person who walked away leaves no
//    ghost);
//  - BumperLayer: what the robot touched and the laser cannot see (a bench under a raised
//    laser): the touched edge of the footprint, lethal for `keep_time` s;
//  - inflation: costmap_2d's formula over the exact distance to the nearest lethal cell:
//      0 -> lethal; <= inscribed radius -> inscribed;
//      <= inflation_radius -> 252 exp(-cost_scaling_factor (d - inscribed radius)); else 0.
// Layers combine as costmap_2d's updateWithMax: a layer's "no information" leaves the master
// as it is, anything else raises it (the static layer, first, overwrites).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/distance_transform.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/nav/costmap.hpp"
#include "whereami/nav/footprint.hpp"

namespace whereami::nav {

class Layer {
 public:
  virtual ~Layer() = default;
  virtual const char* name() const = 0;
  /// Write this layer's costs into `master`.
  virtual void updateCosts(Costmap& master, double now) = 0;
  /// The master's window moved (rolling costmaps): follow it.
  virtual void matchGeometry(const Costmap& master) { (void)master; }
  /// Forget what was sensed (clear_costmaps); a map layer keeps its map.
  virtual void clear() {}
};

/// The map, read through `map_in_costmap` (identity for a global costmap in the map frame).
class StaticLayer : public Layer {
 public:
  /// `track_unknown_space` false: unknown map cells and space beyond the map read as free.
  StaticLayer(const map::OccupancyGrid& map, bool track_unknown_space);
  const char* name() const override { return "static"; }
  void setMapInCostmap(const geometry::Pose2& map_in_costmap) { map_in_costmap_ = map_in_costmap; }
  void updateCosts(Costmap& master, double now) override;
  const Costmap& costs() const { return costs_; }  ///< the map as costs, in the map's frame

 private:
  Costmap costs_;
  double map_yaw_ = 0.0;  ///< the map origin's yaw (cells are sampled in the map's grid frame)
  geometry::Pose2 map_origin_;
  geometry::Pose2 map_in_costmap_;
  bool track_unknown_ = true;
};

struct ObstacleParams {
  double obstacle_range = 8.0;   ///< m, beams ending nearer than this mark their end cell
  double raytrace_range = 10.0;  ///< m, cells a beam passed through up to this are cleared
};

/// A laser scan in the costmap's frame: where the sensor was, and each beam's end point with
/// whether it hit something (false: no return, the point lies at the range limit).
struct LaserObservation {
  Point2 origin;
  std::vector<Point2> ends;
  std::vector<bool> hit;
};

/// A planar scan's beams as an observation in a costmap's frame. `laser_in_frame`: the laser
/// there (its x axis is the scan's angle 0; `flipped`, upside down: angles mirrored). Beams
/// that are NaN or below range_min are skipped; +inf or at/after range_max hit nothing and
/// clear out to `clear_range`.
LaserObservation observationFromScan(const std::vector<float>& ranges, double angle_min,
                                     double angle_increment, double range_min, double range_max,
                                     const geometry::Pose2& laser_in_frame, bool flipped,
                                     double clear_range);

class ObstacleLayer : public Layer {
 public:
  explicit ObstacleLayer(const ObstacleParams& params);
  const char* name() const override { return "obstacle"; }
  /// Clear along every beam, then mark the hits (costmap_2d's order).
  void addObservation(const LaserObservation& observation);
  void updateCosts(Costmap& master, double now) override;
  void matchGeometry(const Costmap& master) override;
  void clear() override;
  /// Clear everything farther than `distance` from (x, y) (move_base's conservative reset).
  void clearOutside(double x, double y, double distance);
  const Costmap& marks() const { return marks_; }

 private:
  ObstacleParams params_;
  Costmap marks_;  ///< lethal where marked, free elsewhere; the master's geometry
};

struct BumperParams {
  double keep_time = 60.0;   ///< s a touched obstacle stays lethal
  double mark_width = 0.6;   ///< m, width of the marked strip along the touched edge
  double mark_depth = 0.15;  ///< m, how far the strip reaches beyond the edge
};

class BumperLayer : public Layer {
 public:
  explicit BumperLayer(const BumperParams& params);
  const char* name() const override { return "bumper"; }
  /// A contact at `contact_in_base` (base frame) while the robot was at `robot_in_costmap`:
  /// the strip of the footprint's edge nearest that point, widened to mark_width and reaching
  /// mark_depth outwards, turns lethal until now + keep_time.
  void addContact(const Footprint& footprint, const geometry::Pose2& robot_in_costmap,
                  const Point2& contact_in_base, double now);
  /// While the robot stays pressed against what it touched its wheels slip, and the odometry
  /// (so the pose in this costmap) runs on while the robot does not: the last mark then moves
  /// with the robot, still in front of the touched side, and its keep time restarts.
  void moveLastContact(const geometry::Pose2& robot_in_costmap, double now);
  void updateCosts(Costmap& master, double now) override;
  std::size_t activeMarks(double now) const;
  /// A user's clear_costmaps forgets the marks; the supervisor's recoveries clear only the
  /// obstacle layers (the laser cannot see what was touched, so it cannot confirm it gone).
  void clear() override { marks_.clear(); }

  struct Mark {
    std::vector<Point2> cells;    ///< centres of the marked cells, in the costmap's frame
    std::vector<Point2> in_base;  ///< the same points in the robot's frame
    double until = 0.0;
  };
  const std::vector<Mark>& marks() const { return marks_; }

 private:
  BumperParams params_;
  std::vector<Mark> marks_;
};

struct InflationParams {
  double inflation_radius = 0.3;      ///< m
  double cost_scaling_factor = 10.0;  ///< 1/m
};

/// The inflated cost of a cell `distance` m from the nearest lethal cell (costmap_2d).
std::uint8_t inflatedCost(double distance, double inscribed_radius, const InflationParams& p);

/// What inflate() can keep from one call to the next: the lethal mask and the distance
/// transform's images (about 6 bytes a cell), so that a costmap inflated every cycle does not
/// allocate and free them every cycle.
struct InflationScratch {
  std::vector<std::uint8_t> lethal;
  map::DistanceTransform distance;
};

/// Inflate `costmap` in place around its lethal cells (exact Euclidean distance transform),
/// working in `scratch` (nullptr: in memory of its own, freed on return).
void inflate(Costmap& costmap, double inscribed_radius, const InflationParams& params,
             InflationScratch* scratch = nullptr);

/// The master grid and its layers, in one frame.
class LayeredCostmap {
 public:
  LayeredCostmap(const Costmap& geometry, const InflationParams& inflation,
                 const Footprint& footprint, bool rolling_window);
  void addLayer(std::unique_ptr<Layer> layer);
  template <typename T>
  T* layer() const {
    for (const auto& l : layers_) {
      if (auto* t = dynamic_cast<T*>(l.get())) return t;
    }
    return nullptr;
  }
  /// A rolling window centres itself on (x, y); a fixed one ignores this.
  void centreOn(double x, double y);
  /// Rebuild the master: the layers in order, then inflation.
  void update(double now);
  void clear();
  /// Something a layer holds changed (an observation, a contact): the next update matters.
  /// A move of the rolling window, clear() and a new layer mark it too; update() unmarks it.
  void markDirty() { dirty_ = true; }
  bool dirty() const { return dirty_; }
  const Costmap& costmap() const { return master_; }
  const Footprint& footprint() const { return footprint_; }
  double inscribedRadius() const { return inscribed_; }
  double circumscribedRadius() const { return circumscribed_; }
  bool rolling() const { return rolling_; }
  const InflationParams& inflation() const { return inflation_; }

 private:
  Costmap master_;
  InflationParams inflation_;
  Footprint footprint_;
  double inscribed_ = 0.0, circumscribed_ = 0.0;
  bool rolling_ = false;
  bool dirty_ = true;
  std::vector<std::unique_ptr<Layer>> layers_;
  InflationScratch inflation_scratch_;
};

}  // namespace whereami::nav
