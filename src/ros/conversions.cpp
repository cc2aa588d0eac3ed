#include "whereami/ros/conversions.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace whereami::ros_conv {

geometry_msgs::Pose toPoseMsg(const geometry::Pose2& pose) {
  geometry_msgs::Pose msg;
  msg.position.x = pose.x;
  msg.position.y = pose.y;
  msg.position.z = 0.0;
  msg.orientation.x = 0.0;
  msg.orientation.y = 0.0;
  msg.orientation.z = std::sin(pose.yaw / 2.0);
  msg.orientation.w = std::cos(pose.yaw / 2.0);
  return msg;
}

geometry::Pose2 fromPoseMsg(const geometry_msgs::Pose& pose) {
  const auto& q = pose.orientation;
  const double yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
  return {pose.position.x, pose.position.y, yaw};
}

geometry::Pose2 fromTransformMsg(const geometry_msgs::Transform& transform) {
  geometry_msgs::Pose p;
  p.position.x = transform.translation.x;
  p.position.y = transform.translation.y;
  p.orientation = transform.rotation;
  return fromPoseMsg(p);
}

geometry_msgs::Transform toTransformMsg(const geometry::Pose2& pose) {
  const geometry_msgs::Pose m = toPoseMsg(pose);
  geometry_msgs::Transform t;
  t.translation.x = m.position.x;
  t.translation.y = m.position.y;
  t.translation.z = 0.0;
  t.rotation = m.orientation;
  return t;
}

namespace {
constexpr int kPlanarIndex[3] = {0, 1, 5};  // x, y, yaw among x y z roll pitch yaw
}

Eigen::Matrix3d fromCovarianceMsg(const boost::array<double, 36>& covariance) {
  Eigen::Matrix3d c;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) c(i, j) = covariance[kPlanarIndex[i] * 6 + kPlanarIndex[j]];
  }
  return c;
}

boost::array<double, 36> toCovarianceMsg(const Eigen::Matrix3d& covariance) {
  boost::array<double, 36> m;
  m.fill(0.0);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[kPlanarIndex[i] * 6 + kPlanarIndex[j]] = covariance(i, j);
  }
  return m;
}

nav_msgs::OccupancyGrid toOccupancyGridMsg(const map::OccupancyGrid& grid,
                                           const std::string& frame_id, const ros::Time& stamp) {
  nav_msgs::OccupancyGrid msg;
  msg.header.frame_id = frame_id;
  msg.header.stamp = stamp;
  msg.info.map_load_time = stamp;
  msg.info.resolution = static_cast<float>(grid.resolution());
  msg.info.width = static_cast<uint32_t>(grid.width());
  msg.info.height = static_cast<uint32_t>(grid.height());
  msg.info.origin = toPoseMsg(grid.origin());
  msg.data = grid.data();
  return msg;
}

map::OccupancyGrid fromOccupancyGridMsg(const nav_msgs::OccupancyGrid& msg) {
  // The sizes are checked before anything is allocated: a message that claims 65535 x 65535
  // cells and carries a few would otherwise cost 4 GB.
  const std::uint64_t cells =
      static_cast<std::uint64_t>(msg.info.width) * static_cast<std::uint64_t>(msg.info.height);
  if (msg.info.width > static_cast<std::uint32_t>(std::numeric_limits<int>::max()) ||
      msg.info.height > static_cast<std::uint32_t>(std::numeric_limits<int>::max()) ||
      msg.data.size() != cells) {
    throw std::invalid_argument("OccupancyGrid message: data has " +
                                std::to_string(msg.data.size()) + " cells, info says " +
                                std::to_string(msg.info.width) + " x " +
                                std::to_string(msg.info.height) + " = " + std::to_string(cells));
  }
  map::OccupancyGrid grid(static_cast<int>(msg.info.width), static_cast<int>(msg.info.height),
                          msg.info.resolution, fromPoseMsg(msg.info.origin));
  grid.data() = msg.data;
  return grid;
}

}  // namespace whereami::ros_conv
