// World files: a map_server map extruded into walls plus extra solids (docs/world_format.md).
#include "whereami/sim/world.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <tuple>
#include <vector>

#include "whereami/map/map_loader.hpp"
#include "whereami/util/path.hpp"
#include "whereami/util/yaml_file.hpp"

namespace whereami::sim {
namespace {

std::vector<double> numbers(const YAML::Node& node, std::size_t min_count, std::size_t max_count,
                            const std::string& what, const std::string& file) {
  std::ostringstream expect;
  expect << "'" << what << "' must be a list of " << min_count;
  if (max_count != min_count) expect << " to " << max_count;
  expect << " numbers";
  if (!node.IsSequence() || node.size() < min_count || node.size() > max_count) {
    throw WorldError(file, expect.str());
  }
  std::vector<double> out;
  for (const auto& v : node) {
    try {
      out.push_back(v.as<double>());
    } catch (const YAML::Exception&) {
      throw WorldError(file, expect.str());
    }
    if (!std::isfinite(out.back())) throw WorldError(file, "'" + what + "' must be finite");
  }
  return out;
}

Colour colourOf(const YAML::Node& node, const std::string& what, const std::string& file) {
  const auto c = numbers(node, 3, 3, what, file);
  for (double v : c) {
    if (v < 0.0 || v > 1.0) throw WorldError(file, "'" + what + "' components must be in [0, 1]");
  }
  return {static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2])};
}

Solid solidOf(const YAML::Node& node, std::size_t index, const std::string& file) {
  const std::string where = "solids[" + std::to_string(index) + "]";
  if (!node.IsMap()) throw WorldError(file, where + " must be a mapping");
  Solid s;
  s.name = node["name"] ? node["name"].as<std::string>() : where;
  const std::string label = where + " '" + s.name + "'";
  const bool is_box = static_cast<bool>(node["box"]);
  const bool is_cyl = static_cast<bool>(node["cylinder"]);
  if (is_box == is_cyl) throw WorldError(file, label + " needs exactly one of 'box' or 'cylinder'");
  if (is_box) {
    const auto b = numbers(node["box"], 3, 3, label + ".box", file);
    s.shape = SolidShape::kBox;
    s.size = Eigen::Vector3d(b[0], b[1], b[2]);
  } else {
    const auto c = numbers(node["cylinder"], 2, 2, label + ".cylinder", file);
    s.shape = SolidShape::kCylinder;
    s.size = Eigen::Vector3d(2 * c[0], 2 * c[0], c[1]);
  }
  if (!(s.size.minCoeff() > 0.0)) throw WorldError(file, label + " must have positive size");
  if (const YAML::Node path = node["path"]) {
    if (!path.IsSequence() || path.size() < 2) {
      throw WorldError(file, label + ".path must be a list of at least two [x, y] waypoints");
    }
    for (std::size_t k = 0; k < path.size(); ++k) {
      const auto p = numbers(path[k], 2, 2, label + ".path[" + std::to_string(k) + "]", file);
      s.path.emplace_back(p[0], p[1]);
    }
    if (!node["speed"]) throw WorldError(file, label + " has a path but no 'speed' (m/s)");
    s.speed = node["speed"].as<double>();
    if (!(s.speed > 0.0 && s.speed <= 5.0)) {
      throw WorldError(file, label + ".speed must be in (0, 5] m/s");
    }
  } else if (node["speed"]) {
    throw WorldError(file, label + " has a 'speed' but no 'path'");
  }
  if (!node["at"] && s.path.empty()) {
    throw WorldError(file, label + " needs 'at: [x, y]' or '[x, y, yaw]' (or a 'path')");
  }
  const auto at = node["at"] ? numbers(node["at"], 2, 3, label + ".at", file)
                             : std::vector<double>{s.path[0].x(), s.path[0].y()};
  if (!s.path.empty() && node["at"]) {
    throw WorldError(file, label + " has both 'at' and 'path' (a path starts at its first point)");
  }
  const double z = node["z"] ? node["z"].as<double>() : 0.0;  // height of its bottom
  s.pose = Eigen::Translation3d(at[0], at[1], z + s.size.z() / 2) *
           Eigen::AngleAxisd(at.size() > 2 ? at[2] : 0.0, Eigen::Vector3d::UnitZ());
  if (node["colour"]) s.colour = colourOf(node["colour"], label + ".colour", file);
  s.landmark = node["landmark"] && node["landmark"].as<bool>();
  return s;
}

/// A block of named numbers (`laser:` or `odometry:`), each in [lo, hi]; an unknown key is
/// refused, naming it and the ones known.
void conditionsOf(const YAML::Node& node, const std::string& block, const std::string& file,
                  const std::vector<std::tuple<const char*, std::optional<double>*, double, double>>&
                      keys) {
  if (!node.IsMap()) throw WorldError(file, "'" + block + "' must be a mapping");
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    bool known = false;
    for (const auto& [name, out, lo, hi] : keys) {
      if (key != name) continue;
      known = true;
      const double v = kv.second.as<double>();
      if (!(v >= lo && v <= hi)) {
        std::ostringstream m;
        m << block << "." << key << " must be in [" << lo << ", " << hi << "]";
        throw WorldError(file, m.str());
      }
      *out = v;
    }
    if (!known) {
      std::string names;
      for (const auto& k : keys) names += (names.empty() ? "" : ", ") + std::string(std::get<0>(k));
      throw WorldError(file, "unknown field '" + block + "." + key + "' (known: " + names + ")");
    }
  }
}

}  // namespace

World loadWorld(const std::string& path) {
  YAML::Node doc;
  try {
    doc = util::readYamlMapping(path, "world file");
  } catch (const util::YamlFileProblem& e) {
    throw WorldError(path, e.what());
  }

  World world;
  world.source = path;
  if (doc["image"]) {  // a plain map_server YAML: walls only
    world.map_yaml = path;
    world.map = map::loadMap(path);
    return world;
  }
  try {
    if (!doc["map"]) throw WorldError(path, "missing field 'map' (the map_server YAML)");
    world.map_yaml = doc["map"].as<std::string>();
    if (world.map_yaml.empty()) throw WorldError(path, "'map' is empty");
    world.map_yaml = util::resolveNextTo(path, world.map_yaml);
    if (doc["wall_height"]) {
      world.wall_height = doc["wall_height"].as<double>();
      if (!(world.wall_height > 0.0)) throw WorldError(path, "'wall_height' must be positive");
    }
    if (doc["wall_colour"]) world.wall_colour = colourOf(doc["wall_colour"], "wall_colour", path);
    if (doc["spawn"]) {
      const auto s = numbers(doc["spawn"], 2, 3, "spawn", path);
      world.spawn = {s[0], s[1], s.size() > 2 ? s[2] : 0.0};
    }
    WorldConditions& c = world.conditions;
    if (const YAML::Node laser = doc["laser"]) {
      conditionsOf(laser, "laser", path,
                   {{"dropout_probability", &c.laser_dropout_probability, 0.0, 1.0},
                    {"no_return_probability", &c.laser_no_return_probability, 0.0, 1.0},
                    {"spurious_probability", &c.laser_spurious_probability, 0.0, 1.0}});
    }
    if (const YAML::Node odom = doc["odometry"]) {
      conditionsOf(odom, "odometry", path,
                   {{"slip_stddev", &c.slip_stddev, 0.0, 1.0},
                    {"slip_burst_rate", &c.slip_burst_rate, 0.0, 100.0},
                    {"slip_burst_duration", &c.slip_burst_duration, 1e-3, 60.0},
                    {"slip_burst_gain", &c.slip_burst_gain, -0.99, 10.0}});
    }
    if (const YAML::Node solids = doc["solids"]) {
      if (!solids.IsSequence()) throw WorldError(path, "'solids' must be a list");
      for (std::size_t i = 0; i < solids.size(); ++i)
        world.solids.push_back(solidOf(solids[i], i, path));
    }
  } catch (const YAML::Exception& e) {
    throw WorldError(path, std::string("bad value: ") + e.what());
  }
  world.map = map::loadMap(world.map_yaml);
  return world;
}

std::vector<Solid> extrudeOccupied(const map::OccupancyGrid& grid, double height,
                                   const Colour& colour, int occupied_min) {
  const int w = grid.width(), h = grid.height();
  std::vector<char> used(static_cast<std::size_t>(w) * h, 0);
  const auto solid = [&](int x, int y) {
    return grid.at(x, y) >= occupied_min && !used[grid.index(x, y)];
  };
  std::vector<Solid> boxes;
  const double res = grid.resolution();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!solid(x, y)) continue;
      int x1 = x;  // run [x, x1]
      while (x1 + 1 < w && solid(x1 + 1, y)) ++x1;
      int y1 = y;  // grow upwards while the whole run is solid
      while (y1 + 1 < h) {
        bool row_ok = true;
        for (int i = x; i <= x1 && row_ok; ++i) row_ok = solid(i, y1 + 1);
        if (!row_ok) break;
        ++y1;
      }
      for (int j = y; j <= y1; ++j)
        for (int i = x; i <= x1; ++i) used[grid.index(i, j)] = 1;
      Solid s;
      s.name = "wall";
      s.size = Eigen::Vector3d((x1 - x + 1) * res, (y1 - y + 1) * res, height);
      double cx, cy;
      grid.origin().transformPoint((x + x1 + 1) * 0.5 * res, (y + y1 + 1) * 0.5 * res, &cx, &cy);
      s.pose = Eigen::Translation3d(cx, cy, height / 2) *
               Eigen::AngleAxisd(grid.origin().yaw, Eigen::Vector3d::UnitZ());
      s.colour = colour;
      boxes.push_back(s);
      x = x1;
    }
  }
  return boxes;
}

Scene buildScene(const World& world) {
  Scene scene;
  scene.solids = extrudeOccupied(world.map, world.wall_height, world.wall_colour);
  scene.solids.insert(scene.solids.end(), world.solids.begin(), world.solids.end());
  return scene;
}

}  // namespace whereami::sim
