// From a sensor_msgs/LaserScan and the laser's mount (tf base <- laser) to the core's
// PlanarScan: beams expressed in the base frame, so a laser turned or mounted upside down
// works. Tested without a roscore.
#pragma once

#include <geometry_msgs/Transform.h>
#include <sensor_msgs/LaserScan.h>

#include <string>

#include "whereami/mcl/sensor_model.hpp"

namespace whereami::ros_conv {

/// The laser's planar mount in the base frame.
struct LaserMount {
  double x = 0.0, y = 0.0;  ///< m
  double yaw = 0.0;         ///< rad, of the laser's x axis in the base frame
  bool flipped = false;     ///< the laser's z axis points down (upside down)
  bool level = true;        ///< the scan plane is parallel to the base's xy plane (within ~1°)
};
LaserMount laserMountFrom(const geometry_msgs::Transform& laser_in_base);

/// The range limits the models use: the node's laser_min/max_range when > 0, else the scan's.
mcl::ScanBuildParams scanLimits(const sensor_msgs::LaserScan& scan, double laser_min_range,
                                double laser_max_range, int max_beams);

/// Why the message cannot be used at all (empty string: it can): no beams, a non-finite or
/// zero angle increment, range_max not above range_min...
std::string checkScan(const sensor_msgs::LaserScan& scan);

mcl::PlanarScan planarScanFrom(const sensor_msgs::LaserScan& scan, const LaserMount& mount,
                               const mcl::ScanBuildParams& limits, std::size_t* dropped = nullptr);

}  // namespace whereami::ros_conv
