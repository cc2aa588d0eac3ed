// The robot's footprint: a convex polygon in the base frame (base_footprint: on the ground,
// under the axle the robot turns about), what planners, controllers and the costmap check
// against the grid. From the URDF (every link's collision geometry projected onto the floor:
// for our robots the chassis box and the wheels, so the alternative robot's chassis, ahead of
// its axle, is where it is), from costmap_2d's `footprint` string, or a circle of
// `robot_radius`.
#pragma once

#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/nav/costmap.hpp"
#include "whereami/sim/robot_model.hpp"

namespace whereami::nav {

struct Point2 {
  double x = 0.0, y = 0.0;  ///< m, in the base frame
};
using Footprint = std::vector<Point2>;  ///< convex polygon, counter-clockwise

/// The convex hull of every collision part of `model`, projected onto the floor.
Footprint footprintFromModel(const sim::RobotModel& model);

/// costmap_2d's `footprint` parameter: "[[x, y], [x, y], ...]", at least 3 points.
/// Throws std::invalid_argument saying what is wrong.
Footprint parseFootprint(const std::string& text);
std::string toString(const Footprint& footprint);

/// A 16-gon approximating a circle of `radius` about the base origin (costmap_2d's
/// robot_radius). Throws std::invalid_argument when radius is not positive.
Footprint circleFootprint(double radius);

/// `footprint` grown by `padding` m (costmap_2d's footprint_padding: each vertex moved outwards
/// by `padding` along both axes).
Footprint padded(const Footprint& footprint, double padding);

/// The convex hull of `points` (counter-clockwise, no repeated or collinear points).
Footprint convexHull(std::vector<Point2> points);

/// Distance from the base origin to the nearest edge of the footprint (0 when the origin is
/// outside it) and to its farthest vertex: costmap_2d's inscribed and circumscribed radii.
double inscribedRadius(const Footprint& footprint);
double circumscribedRadius(const Footprint& footprint);
/// The narrowest gap (m) the convex footprint could pass through in any heading: its minimum
/// width (over its edges, the farthest vertex from the edge's line). 0 for fewer than 3 points.
double footprintWidth(const Footprint& footprint);

/// `footprint` placed at `pose` (in the costmap's frame).
Footprint transformed(const Footprint& footprint, const geometry::Pose2& pose);

/// The highest cost under the footprint's outline at `pose` (as costmap_2d's footprintCost:
/// an obstacle inside the outline has crossed it first); `outside` for cells beyond the grid.
/// kNoInformation (255) counts as the highest cost: a caller that may cross unknown space
/// treats it so itself.
std::uint8_t footprintCost(const Costmap& costmap, const Footprint& footprint,
                           const geometry::Pose2& pose, std::uint8_t outside = kLethal);

/// How many cells the footprint covers at `pose` (outline and interior, on the grid) are
/// lethal or unknown: how deep a robot that already touches an obstacle is in it.
int footprintLethalCells(const Costmap& costmap, const Footprint& footprint,
                         const geometry::Pose2& pose);

/// Every cell covered by the footprint at `pose` (outline and interior), clipped to the grid.
std::vector<std::pair<int, int>> footprintCells(const Costmap& costmap, const Footprint& footprint,
                                                const geometry::Pose2& pose);

}  // namespace whereami::nav
