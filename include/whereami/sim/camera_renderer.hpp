// The simulator's camera: renders a Scene off-screen (OSMesa, software OpenGL; no X server,
// no GPU) through an exact pinhole model into an rgb8 image laid out as sensor_msgs/Image
// expects. Free of ROS; the camera node wraps it.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "whereami/sim/scene.hpp"

namespace whereami::sim {

/// Pinhole intrinsics, as in sensor_msgs/CameraInfo's K (no distortion). Pixel centres lie at
/// integer coordinates: pixel (0, 0) is the top-left pixel and covers [-0.5, 0.5]².
struct CameraIntrinsics {
  int width = 320;  ///< pixels
  int height = 240;
  double fx = 277.13;  ///< focal lengths, pixels (default: 60° horizontal FOV at 320 px)
  double fy = 277.13;
  double cx = 159.5;  ///< principal point, pixels
  double cy = 119.5;
  double near_clip = 0.02;  ///< m; nothing nearer (along the optical axis) is drawn
  double far_clip = 50.0;   ///< m; nothing farther is drawn

  /// Square pixels, principal point at the image centre, fx = (width / 2) / tan(fov / 2).
  static CameraIntrinsics fromFov(int width, int height, double horizontal_fov_rad);
};

/// Off-screen renderer of one camera. Each instance owns its own OSMesa context and makes it
/// current in every call, so several instances may be used (from one thread) in one process.
///
/// Drawn: the floor (plane z = 0, a square ±far_clip around the camera, flat scene.floor
/// colour), the solids (scene colours with a fixed per-face shading factor of 0.55..0.95,
/// so the faces of a box differ while hues stay recognisable), and scene.sky elsewhere.
/// A camera point (X, Y, Z) with Z > 0 lands at pixel u = fx X / Z + cx, v = fy Y / Z + cy.
class CameraRenderer {
 public:
  /// Throws std::invalid_argument on bad intrinsics (non-positive size or focal length,
  /// not 0 < near_clip < far_clip), std::runtime_error if OSMesa cannot create a context.
  explicit CameraRenderer(const CameraIntrinsics& intrinsics);
  ~CameraRenderer();
  CameraRenderer(const CameraRenderer&) = delete;
  CameraRenderer& operator=(const CameraRenderer&) = delete;
  /// Movable; a moved-from renderer throws std::logic_error from setScene() and render().
  CameraRenderer(CameraRenderer&&) noexcept;
  CameraRenderer& operator=(CameraRenderer&&) noexcept;

  /// Uploads the scene's static geometry once (into a display list); calling it again replaces
  /// the scene. Until it is first called the scene is empty (default floor and sky colours).
  void setScene(const Scene& scene);

  /// Renders the scene as seen from a camera whose OPTICAL frame (z forward, x right, y down;
  /// REP 103's optical convention) has pose `optical_in_world`. Resizes `rgb` to
  /// width * height * 3 bytes: rgb8, row-major, top row first.
  void render(const Eigen::Isometry3d& optical_in_world, std::vector<uint8_t>* rgb);

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }

 private:
  struct Impl;  // the OSMesa context, its colour buffer and the scene's display list
  CameraIntrinsics intrinsics_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace whereami::sim
