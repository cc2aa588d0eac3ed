#include "whereami/ros/laser_scan.hpp"

#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>

#include <cmath>

namespace whereami::ros_conv {

LaserMount laserMountFrom(const geometry_msgs::Transform& t) {
  LaserMount m;
  m.x = t.translation.x;
  m.y = t.translation.y;
  tf2::Quaternion q(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w);
  if (q.length2() < 1e-12) q = tf2::Quaternion(0, 0, 0, 1);
  q.normalize();
  const tf2::Matrix3x3 r(q);
  // The laser's x axis and z axis in the base frame.
  const tf2::Vector3 x_axis = r.getColumn(0), z_axis = r.getColumn(2);
  m.yaw = std::atan2(x_axis.y(), x_axis.x());
  m.flipped = z_axis.z() < 0.0;
  m.level = std::fabs(z_axis.z()) > std::cos(1.0 * M_PI / 180.0);
  return m;
}

mcl::ScanBuildParams scanLimits(const sensor_msgs::LaserScan& scan, double laser_min_range,
                                double laser_max_range, int max_beams) {
  mcl::ScanBuildParams p;
  p.range_min =
      laser_min_range > 0.0 ? std::max<double>(laser_min_range, scan.range_min) : scan.range_min;
  p.range_max =
      laser_max_range > 0.0 ? std::min<double>(laser_max_range, scan.range_max) : scan.range_max;
  p.max_beams = max_beams;
  return p;
}

std::string checkScan(const sensor_msgs::LaserScan& scan) {
  if (scan.ranges.empty()) return "the scan has no beams";
  if (!std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_increment)) {
    return "angle_min or angle_increment is not finite";
  }
  if (scan.ranges.size() > 1 && scan.angle_increment == 0.0f) return "angle_increment is 0";
  if (!std::isfinite(scan.range_max) || !(scan.range_max > 0.0f)) {
    return "range_max is not a positive number";
  }
  if (!std::isfinite(scan.range_min) || !(scan.range_min < scan.range_max)) {
    return "range_min is not below range_max";
  }
  return {};
}

mcl::PlanarScan planarScanFrom(const sensor_msgs::LaserScan& scan, const LaserMount& mount,
                               const mcl::ScanBuildParams& limits, std::size_t* dropped) {
  return mcl::buildPlanarScan(scan.ranges, scan.angle_min, scan.angle_increment, mount.x, mount.y,
                              mount.yaw, mount.flipped, limits, dropped);
}

}  // namespace whereami::ros_conv
