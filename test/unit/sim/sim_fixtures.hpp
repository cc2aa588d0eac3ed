// Shared fixtures for the simulator tests: the shipped robots and small hand-built scenes.
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include "whereami/sim/robot_model.hpp"
#include "whereami/sim/scene.hpp"

namespace whereami::sim::testing {

inline RobotModel shippedRobot(const std::string& name) {
  std::ifstream f(std::string(WHEREAMI_SOURCE_DIR) + "/urdf/" + name + ".urdf");
  std::stringstream ss;
  ss << f.rdbuf();
  return parseRobotModel(ss.str(), name + ".urdf");
}

inline Solid box(const std::string& name, double cx, double cy, double sx, double sy, double sz) {
  Solid s;
  s.name = name;
  s.size = Eigen::Vector3d(sx, sy, sz);
  s.pose = Eigen::Translation3d(cx, cy, sz / 2) * Eigen::Quaterniond::Identity();
  return s;
}

/// A wall whose near face is the plane x = 2 (between y -2 and 2), 1 m tall.
inline Scene wallAtTwo() {
  Scene s;
  s.solids.push_back(box("wall", 2.1, 0.0, 0.2, 4.0, 1.0));
  return s;
}

}  // namespace whereami::sim::testing
