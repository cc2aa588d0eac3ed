// The static world the simulator's sensors see and its physics collides with: coloured solids
// in the world (map) frame. Built once from a world file (map cells extruded into walls, plus
// extra solids and landmarks); shared by the physics, the laser and the camera.
#pragma once

#include <Eigen/Geometry>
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
};

struct Scene {
  std::vector<Solid> solids;
  Colour floor{0.55f, 0.55f, 0.52f};
  Colour sky{0.80f, 0.86f, 0.93f};
};

}  // namespace whereami::sim
