// Camera landmarks for the EKF: the coloured posts a world file marks `landmark: true`, found
// in a camera image by colour segmentation, each turned into a horizontal bearing, and the
// laser's range along that bearing. Together they are the range-bearing measurement with known
// correspondences of Probabilistic Robotics, table 7.2 (the correspondence is the colour).
//
// Geometry. A landmark is a vertical cylinder. Seen by a level camera (optical y axis
// vertical, as on both shipped robots) its silhouette's left and right edges are image columns
// whose rays are the two tangents to the cylinder; the tangents lie at bearings beta ± asin(r/d)
// around the axis bearing beta, so the MEAN OF THE TWO EDGE BEARINGS is the axis bearing
// exactly, whatever the distance, the shading or how far off-centre it is. The blob's centroid
// (or the midpoint of its edge columns) converted to a bearing is not: the pinhole's
// u = cx - fx tan(bearing) stretches the far-off-axis side, biasing it outwards (0.5 deg for a
// post 0.8 m away and 20 deg off-axis); an intensity-weighted centroid would also lean to the
// lit side.
// Shading only scales r, g and b together, which leaves hue and saturation alone, so the
// silhouette is segmented whole as long as value_min stays below the darkest face.
//
// Range. rangeAlongBearing gives the laser's range to the cylinder's SURFACE (its nearest
// point lies on the ray to the axis); the EKF's landmark is the axis, so
//     range_centre ≈ range_surface + radius.
// The camera and the laser are not at the same place on the robot: the bearing seen from the
// camera must be re-expressed from the laser's origin before looking it up (distanceFromWidth
// gives a first range for that parallax correction).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "whereami/sim/scene.hpp"
#include "whereami/sim/world.hpp"

namespace whereami::ekf {

/// A landmark the EKF knows by index: a vertical cylinder standing on the floor.
struct Landmark {
  std::string name;     ///< the world file's solid name
  double x = 0.0;       ///< m, axis position in the map frame
  double y = 0.0;       ///< m, axis position in the map frame
  double radius = 0.0;  ///< m
  double height = 0.0;  ///< m
  sim::Colour colour;   ///< rgb, each 0..1, as unshaded in the world file
};

struct LandmarkDetectorParams {
  /// deg, half-width of each landmark's hue window around the hue of its colour (two
  /// landmarks need hues more than twice this apart).
  double hue_tolerance_deg = 10.0;
  /// 0..1, pixels less saturated are never a landmark (walls, floor, sky and the arena's
  /// brownish crate and bench lie below 0.65; the posts above 0.8).
  double saturation_min = 0.6;
  /// 0..1, pixels darker (max of r, g, b) are never a landmark: hue is noise near black.
  double value_min = 0.2;
  /// px, side of the square kernel of the morphological opening that removes specks and
  /// one-pixel-wide seams; 1 turns it off. Odd.
  int opening_kernel_px = 3;
  /// px, blobs with fewer pixels are ignored (a post 14 m away still covers about 80 px).
  int min_area_px = 20;
  /// bounding-box height / width below which a blob is not a standing post (the arena's are
  /// 4 times taller than wide; 0.4 m from the camera, cut by the image's top, still 1.26).
  double min_aspect = 1.0;
  /// 0..1, blob area / bounding-box area below which a blob is not a post's silhouette.
  double min_fill = 0.6;
  /// A second blob of the landmark's colour with at least this share of the largest one's
  /// area (and min_area_px) makes the landmark ambiguous, so it is not reported: the post is
  /// split by something thin in front of it, or something else wears its colour.
  double ambiguous_area_ratio = 0.3;
  /// px, a blob reaching into this many outermost columns on the left or right is rejected
  /// (1: touching the border): one of its edges may be cut off, so its bearing is unreliable.
  int border_margin_px = 1;
  /// px, standard deviation of each silhouette edge's column (quantisation and blur).
  double edge_stddev_px = 0.5;
  /// rad, floor of the reported bearing standard deviation (calibration, timing, mounting).
  double bearing_stddev_min = 0.0035;
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const LandmarkDetectorParams& params);

/// The world's solids marked `landmark: true`, in file order (the EKF's landmark indices).
/// Throws std::invalid_argument naming the solid(s) when the detector could not find them
/// reliably under `params`: a landmark that is not a cylinder, one whose colour is below the
/// saturation or value floor, two landmarks whose hues are within 2 hue_tolerance_deg of each
/// other, or another solid (or the walls) saturated enough and within a landmark's window.
std::vector<Landmark> landmarksFromWorld(const sim::World& world,
                                         const LandmarkDetectorParams& params = {});

/// Pinhole intrinsics, as in sensor_msgs/CameraInfo's K (pixel centres at integer
/// coordinates). Distortion is not modelled: rectify first.
struct PinholeIntrinsics {
  double fx = 277.13;  ///< px
  double fy = 277.13;  ///< px
  double cx = 159.5;   ///< px
  double cy = 119.5;   ///< px
};

/// A pixel rectangle: columns [x, x + width), rows [y, y + height).
struct PixelBox {
  int x = 0;       ///< px, first column
  int y = 0;       ///< px, first row
  int width = 0;   ///< px
  int height = 0;  ///< px
};

struct LandmarkDetection {
  std::size_t landmark = 0;    ///< index into the landmark list given to detectLandmarks
  double bearing = 0.0;        ///< rad, of the post's axis in the camera body frame (x forward,
                               ///< z up, REP 103): positive to the left
  double bearing_stddev = 0;   ///< rad
  double angular_width = 0.0;  ///< rad, angle the silhouette subtends (2 asin(r / d))
  double centroid_u = 0.0;     ///< px, column of the blob's centroid
  double centroid_v = 0.0;     ///< px, row of the blob's centroid
  int area = 0;                ///< px, of the blob after the opening
  PixelBox box;                ///< the blob's bounding box
};

/// Bearing (camera body frame, positive left) of the ray through pixel column u:
/// atan2(-(u - cx), fx).
double bearingOfColumn(double u, const PinholeIntrinsics& intrinsics);

/// Distance from the camera to the axis of a cylinder of `radius` whose silhouette subtends
/// `angular_width`: radius / sin(angular_width / 2). Coarse (an edge pixel is a large share of
/// a far post's width) but independent of the laser.
double distanceFromWidth(double radius, double angular_width);

/// Find the landmarks in an rgb8 image (`step` bytes per row, >= 3 width). At most one
/// detection per landmark: its largest blob, if that passes the area, shape, border and
/// ambiguity tests; ordered by landmark index. Throws std::invalid_argument on a null image, a bad
/// size or step, non-positive focal lengths or invalid params.
std::vector<LandmarkDetection> detectLandmarks(const uint8_t* rgb, int width, int height,
                                               std::size_t step,
                                               const PinholeIntrinsics& intrinsics,
                                               const std::vector<Landmark>& landmarks,
                                               const LandmarkDetectorParams& params = {});

/// Copy an image given as sensor_msgs/Image's fields into packed rgb8 (width * 3 bytes per
/// row). Accepts rgb8, bgr8, rgba8 and bgra8 (alpha dropped). Returns false and sets `error`
/// (naming the encoding, or the size that does not add up) for anything else: mono and Bayer
/// images carry no hue to find the landmarks by, and 16-bit or YUV encodings are not handled.
bool toRgb8(const std::string& encoding, const uint8_t* data, std::size_t size, int width,
            int height, std::size_t step, std::vector<uint8_t>* rgb, std::string* error);

/// How rangeAlongBearing combines the valid beams of its window.
enum class RangeReduction {
  kMin,     ///< the nearest: the surface point on the ray to the axis, biased low by noise
  kMedian,  ///< robust to single outliers; biased high if the window spills off the post
};

/// The laser's range to whatever lies along `bearing_in_laser` (rad, laser frame): the beams
/// at angle_min + i angle_increment (either sign of increment; full-circle scans wrap) within
/// `half_window_rad` of it, valid if finite and in [range_min, range_max), reduced to one
/// range. std::nullopt if the window holds no valid beam (bearing outside the scan, all NaN,
/// all max range). For a post, keep the window inside its silhouette (a quarter of the
/// detection's angular width, but at least half a beam increment, is a safe choice) and add the
/// post's radius to reach its axis. Throws std::invalid_argument on a zero or non-finite
/// angle_increment, a negative or non-finite window or a non-finite bearing.
std::optional<double> rangeAlongBearing(const std::vector<float>& ranges, double angle_min,
                                        double angle_increment, double range_min, double range_max,
                                        double bearing_in_laser, double half_window_rad,
                                        RangeReduction reduction = RangeReduction::kMin);

}  // namespace whereami::ekf
