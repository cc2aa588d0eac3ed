// The static world the simulator's sensors see and its physics collides with: coloured solids
// in the world (map) frame. Built once from a world file (map cells extruded into walls, plus
// extra solids and landmarks); shared by the physics, the laser and the camera.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

namespace whereami::sim {

struct Colour {
  float r = 0.7f;  ///< 0..1
  float g = 0.7f;
  float b = 0.7f;
};

enum class SolidShape { kBox, kCylinder };

struct Solid {
  std::string name;
  SolidShape shape = SolidShape::kBox;
  /// Box: full extents along its x, y, z axes (m). Cylinder: (2 r, 2 r, height), axis along z.
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  /// Pose of the solid's centre in the world frame.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Colour colour;
  /// A camera landmark (known to the EKF by name and position).
  bool landmark = false;
  /// A moving solid (a person): the closed loop of waypoints (world frame, m) its centre walks
  /// at `speed` m/s, starting at the first; empty for a solid that stays where it is.
  std::vector<Eigen::Vector2d> path;
  double speed = 0.0;  ///< m/s along `path`
};

/// The point `distance` m along the closed loop through `loop` (from its first point, back to
/// it after the last). A loop of one point, or of no length, is that point.
inline Eigen::Vector2d pointOnLoop(const std::vector<Eigen::Vector2d>& loop, double distance) {
  if (loop.empty()) return Eigen::Vector2d::Zero();
  double perimeter = 0.0;
  for (std::size_t i = 0; i < loop.size(); ++i) {
    perimeter += (loop[(i + 1) % loop.size()] - loop[i]).norm();
  }
  if (!(perimeter > 0.0) || !std::isfinite(distance)) return loop.front();
  double d = std::fmod(distance, perimeter);
  if (d < 0.0) d += perimeter;
  for (std::size_t i = 0; i < loop.size(); ++i) {
    const Eigen::Vector2d& a = loop[i];
    const Eigen::Vector2d& b = loop[(i + 1) % loop.size()];
    const double len = (b - a).norm();
    if (d <= len && len > 0.0) return a + (b - a) * (d / len);
    d -= len;
  }
  return loop.front();
}

struct Scene {
  std::vector<Solid> solids;
  Colour floor{0.55f, 0.55f, 0.52f};
  Colour sky{0.80f, 0.86f, 0.93f};
};

}  // namespace whereami::sim
