// A simulated world: a map_server map whose occupied cells stand as walls, plus extra solids
// (obstacles that are not on the map, coloured camera landmarks) and a spawn pose.
// Format: docs/world_format.md. A plain map_server YAML is a world too (walls only).
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"
#include "whereami/sim/scene.hpp"

namespace whereami::sim {

/// A world file that cannot be used. what() is one line: "<file>: <problem>".
class WorldError : public std::runtime_error {
 public:
  WorldError(const std::string& file, const std::string& problem)
      : std::runtime_error(file + ": " + problem) {}
};

/// The sensor and odometry conditions a world file sets (its `laser:` and `odometry:` blocks,
/// docs/world_format.md); each is unset unless the file gives it, and the world node's own
/// parameters override them.
struct WorldConditions {
  std::optional<double> laser_dropout_probability, laser_no_return_probability,
      laser_spurious_probability;
  std::optional<double> slip_stddev, slip_burst_rate, slip_burst_duration, slip_burst_gain;
};

struct World {
  std::string source;        ///< the world file
  std::string map_yaml;      ///< the map_server YAML it stands on
  map::OccupancyGrid map;    ///< that map, loaded
  double wall_height = 1.0;  ///< m, height of the extruded walls
  Colour wall_colour{0.85f, 0.83f, 0.78f};
  geometry::Pose2 spawn;      ///< default robot pose in the map frame
  std::vector<Solid> solids;  ///< extra solids, in the map frame
  WorldConditions conditions;
};

/// Load a world YAML, or a plain map_server YAML (recognised by its `image` field).
/// Throws WorldError (or map::MapError for the map) naming the file and the problem.
World loadWorld(const std::string& path);

/// Occupied cells (value >= `occupied_min`) merged greedily into few axis-aligned boxes
/// (in the grid's frame) `height` tall, standing on the floor.
std::vector<Solid> extrudeOccupied(const map::OccupancyGrid& grid, double height,
                                   const Colour& colour, int occupied_min = 65);

/// The walls and the extra solids: what physics, laser and camera share.
Scene buildScene(const World& world);

}  // namespace whereami::sim
