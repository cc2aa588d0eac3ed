// Camera landmarks: the arena rendered from many known camera poses (every post that is fully
// in view and unoccluded found at its true axis bearing, none found out of view or hidden, no
// wall, crate or bench taken for one), the edge-bearing estimate against the centroid under
// perspective and shading, the blob tests on synthetic images, the world's landmark list and
// its hue checks, image encoding conversion, and the laser range along a bearing.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/ekf/landmarks.hpp"
#include "whereami/geometry/pose2.hpp"
#include "whereami/sim/camera_renderer.hpp"
#include "whereami/sim/world.hpp"

using namespace whereami::ekf;
namespace sim = whereami::sim;

namespace {

constexpr double kDeg = M_PI / 180.0;
/// Both shipped robots carry the camera 0.1 m above the floor (base_link 0.1 m up, camera on it).
constexpr double kCameraHeight = 0.1;

PinholeIntrinsics pinholeOf(const sim::CameraIntrinsics& k) { return {k.fx, k.fy, k.cx, k.cy}; }

/// Optical frame (z forward, x right, y down) of a level camera whose body (x forward, z up)
/// stands at (x, y, kCameraHeight) with `yaw` in the map frame.
Eigen::Isometry3d opticalInMap(double x, double y, double yaw) {
  Eigen::Matrix3d optical_in_body;  // columns: optical x, y, z in the body frame
  optical_in_body << 0, 0, 1,       //
      -1, 0, 0,                     //
      0, -1, 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, kCameraHeight);
  pose.linear() =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * optical_in_body;
  return pose;
}

double yawOf(const Eigen::Isometry3d& pose) {
  return std::atan2(pose.linear()(1, 0), pose.linear()(0, 0));
}

/// Distance along the ray o + t dir (unit dir) at which it first enters a solid's footprint
/// (rotated box or circle), or +inf.
double rayEntry(const sim::Solid& s, const Eigen::Vector2d& o, const Eigen::Vector2d& dir) {
  const Eigen::Vector2d c = s.pose.translation().head<2>();
  const double inf = std::numeric_limits<double>::infinity();
  if (s.shape == sim::SolidShape::kCylinder) {
    const double r = 0.5 * s.size.x();
    const Eigen::Vector2d oc = o - c;
    const double b = oc.dot(dir), q = oc.squaredNorm() - r * r;
    const double disc = b * b - q;
    if (disc < 0.0) return inf;
    const double t = -b - std::sqrt(disc);
    return t >= 0.0 ? t : (q <= 0.0 ? 0.0 : inf);
  }
  const Eigen::Rotation2Dd to_box(-yawOf(s.pose));
  const Eigen::Vector2d p = to_box * (o - c), v = to_box * dir;
  const Eigen::Vector2d h = 0.5 * s.size.head<2>();
  double t0 = 0.0, t1 = inf;
  for (int a = 0; a < 2; ++a) {
    if (std::abs(v[a]) < 1e-12) {
      if (std::abs(p[a]) > h[a]) return inf;
      continue;
    }
    double ta = (-h[a] - p[a]) / v[a], tb = (h[a] - p[a]) / v[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return inf;
  }
  return t0;
}

/// What the camera should make of one landmark.
enum class Expect { kDetect, kNone, kUnsure };

struct Truth {
  double bearing = 0.0;     ///< rad, of the axis in the camera body frame
  double half_angle = 0.0;  ///< rad, asin(r / d)
  double distance = 0.0;    ///< m, camera to axis
  Expect expect = Expect::kUnsure;
};

/// Ground truth for landmark `l` seen from a camera at (x, y, yaw), by 2D ray casts against
/// the scene's other solids: kDetect when the whole silhouette is in the image (two columns
/// clear of the rejection margin) and no ray across it meets another solid; kNone when the axis
/// is outside the field of view, or every ray across it meets a solid at least as tall as the
/// post; kUnsure otherwise (partly hidden or cut off: a detection is allowed, not required).
Truth truthOf(const Landmark& l, const sim::Scene& scene, const sim::CameraIntrinsics& k, double x,
              double y, double yaw) {
  Truth t;
  const double dx = l.x - x, dy = l.y - y;
  const double fwd = std::cos(yaw) * dx + std::sin(yaw) * dy;
  const double left = -std::sin(yaw) * dx + std::cos(yaw) * dy;
  t.bearing = std::atan2(left, fwd);
  t.distance = std::hypot(dx, dy);
  t.half_angle = std::asin(l.radius / t.distance);
  const double half_fov = std::atan((k.cx + 0.5) / k.fx);  // cx centred: both sides alike
  if (std::abs(t.bearing) >= half_fov) {
    t.expect = Expect::kNone;
    return t;
  }
  auto column = [&](double bearing) { return k.cx - k.fx * std::tan(bearing); };
  const bool whole_in_image = std::abs(t.bearing) + t.half_angle < half_fov &&
                              column(t.bearing + t.half_angle) > 2.5 &&
                              column(t.bearing - t.half_angle) < k.width - 3.5;
  int clear = 0, hidden = 0;
  const int rays = 41;
  for (int i = 0; i < rays; ++i) {
    const double phi = (2.0 * i / (rays - 1) - 1.0) * 0.999 * t.half_angle;
    const double b = yaw + t.bearing + phi;
    const Eigen::Vector2d o(x, y), dir(std::cos(b), std::sin(b));
    // Where this ray meets the post's surface.
    const double s = t.distance * std::sin(phi);
    const double reach =
        t.distance * std::cos(phi) - std::sqrt(std::max(0.0, l.radius * l.radius - s * s));
    bool blocked = false, blocked_tall = false;
    for (const sim::Solid& solid : scene.solids) {
      if (solid.name == l.name) continue;
      if (rayEntry(solid, o, dir) < reach) {
        blocked = true;
        if (solid.size.z() >= l.height) blocked_tall = true;
      }
    }
    clear += blocked ? 0 : 1;
    hidden += blocked_tall ? 1 : 0;
  }
  if (hidden == rays)
    t.expect = Expect::kNone;
  else if (clear == rays && whole_in_image)
    t.expect = Expect::kDetect;
  return t;
}

/// The arena world, its scene, its landmarks and a camera with the default intrinsics.
class Arena : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new sim::World(sim::loadWorld(WHEREAMI_SOURCE_DIR "/worlds/arena.yaml"));
    scene_ = new sim::Scene(sim::buildScene(*world_));
    landmarks_ = new std::vector<Landmark>(landmarksFromWorld(*world_));
    camera_ = new sim::CameraRenderer(sim::CameraIntrinsics());
    camera_->setScene(*scene_);
  }
  static void TearDownTestSuite() {
    delete camera_;
    delete landmarks_;
    delete scene_;
    delete world_;
  }

  const sim::CameraIntrinsics& k() const { return camera_->intrinsics(); }

  std::vector<LandmarkDetection> detect(double x, double y, double yaw,
                                        std::vector<uint8_t>* image = nullptr) const {
    std::vector<uint8_t> local;
    std::vector<uint8_t>& img = image != nullptr ? *image : local;
    camera_->render(opticalInMap(x, y, yaw), &img);
    return detectLandmarks(img.data(), k().width, k().height, 3 * k().width, pinholeOf(k()),
                           *landmarks_);
  }

  /// Fails if (x, y) is within `clearance` of a solid (a pose inside a wall sees nothing).
  void requireFree(double x, double y, double clearance = 0.2) const {
    for (const sim::Solid& s : scene_->solids) {
      for (int i = 0; i < 16; ++i) {
        const double a = 2.0 * M_PI * i / 16;
        const double entry = rayEntry(s, {x, y}, {std::cos(a), std::sin(a)});
        ASSERT_GT(entry, clearance)
            << "camera at (" << x << ", " << y << ") is too close to " << s.name;
      }
    }
  }

  static sim::World* world_;
  static sim::Scene* scene_;
  static std::vector<Landmark>* landmarks_;
  static sim::CameraRenderer* camera_;
};

sim::World* Arena::world_ = nullptr;
sim::Scene* Arena::scene_ = nullptr;
std::vector<Landmark>* Arena::landmarks_ = nullptr;
sim::CameraRenderer* Arena::camera_ = nullptr;

TEST_F(Arena, LandmarksAreTheSixPostsInFileOrder) {
  const std::vector<Landmark>& l = *landmarks_;
  ASSERT_EQ(l.size(), 6u);
  const char* names[] = {"landmark_red",    "landmark_green",   "landmark_blue",
                         "landmark_yellow", "landmark_magenta", "landmark_cyan"};
  for (std::size_t i = 0; i < l.size(); ++i) {
    EXPECT_EQ(l[i].name, names[i]);
    EXPECT_DOUBLE_EQ(l[i].radius, 0.12);
    EXPECT_DOUBLE_EQ(l[i].height, 1.0);
  }
  EXPECT_DOUBLE_EQ(l[0].x, -5.6);
  EXPECT_DOUBLE_EQ(l[0].y, 4.1);
  EXPECT_DOUBLE_EQ(l[5].x, 2.0);
  EXPECT_DOUBLE_EQ(l[5].y, -4.1);
  EXPECT_FLOAT_EQ(l[3].colour.r, 0.95f);
  EXPECT_FLOAT_EQ(l[3].colour.g, 0.85f);
  EXPECT_FLOAT_EQ(l[3].colour.b, 0.10f);
}

// The main check: a grid of poses over the arena, a full turn at each. Every post that is
// wholly in view and unobstructed is found within 0.5 deg of its axis (the bound;
// the edges are quantised to half a pixel, 0.1 deg, so the observed error is far smaller);
// posts out of view or hidden behind walls are not found; and any detection of a partly
// hidden post still lies on it. A wall, crate or bench blob would break the last rule.
TEST_F(Arena, EveryClearPostIsFoundAtItsAxisBearingAndNothingElseIs) {
  const double positions[][2] = {{0.0, 0.0},  {-1.5, 3.3}, {2.5, 0.5},  {-4.5, -1.5},
                                 {4.5, -2.3}, {3.5, 0.5},  {-1.6, 0.4}, {1.5, -3.3},
                                 {-3.7, 4.0}, {5.3, 3.2},  {-5.3, -3.6}};
  int checked = 0, absent_checked = 0, unsure_detected = 0;
  double worst = 0.0;
  std::vector<int> found(landmarks_->size(), 0);
  for (const auto& p : positions) {
    requireFree(p[0], p[1]);
    for (int step = 0; step < 36; ++step) {
      const double yaw = step * 10.0 * kDeg;
      const auto detections = detect(p[0], p[1], yaw);
      std::vector<const LandmarkDetection*> by_landmark(landmarks_->size(), nullptr);
      for (const LandmarkDetection& d : detections) {
        ASSERT_LT(d.landmark, landmarks_->size());
        ASSERT_EQ(by_landmark[d.landmark], nullptr) << "two detections of one landmark";
        by_landmark[d.landmark] = &d;
      }
      for (std::size_t i = 0; i < landmarks_->size(); ++i) {
        const Landmark& l = (*landmarks_)[i];
        const Truth t = truthOf(l, *scene_, k(), p[0], p[1], yaw);
        const LandmarkDetection* d = by_landmark[i];
        const std::string where = l.name + " from (" + std::to_string(p[0]) + ", " +
                                  std::to_string(p[1]) + ") yaw " + std::to_string(step * 10) +
                                  " deg, true bearing " + std::to_string(t.bearing / kDeg) + " deg";
        switch (t.expect) {
          case Expect::kDetect:
            ASSERT_NE(d, nullptr) << "missed " << where;
            EXPECT_NEAR(d->bearing, t.bearing, 0.5 * kDeg) << where;
            EXPECT_NEAR(d->angular_width, 2.0 * t.half_angle, 2.5 / k().fx) << where;
            worst = std::max(worst, std::abs(d->bearing - t.bearing));
            ++checked;
            ++found[i];
            break;
          case Expect::kNone:
            EXPECT_EQ(d, nullptr) << "detected " << where << " (out of view or hidden)";
            ++absent_checked;
            break;
          case Expect::kUnsure:
            if (d != nullptr) {
              EXPECT_LE(std::abs(d->bearing - t.bearing), t.half_angle)
                  << "off the post: " << where;
              ++unsure_detected;
            }
            break;
        }
      }
    }
  }
  // Not vacuous: many clear views, every post among them, many absent ones.
  EXPECT_GE(checked, 60);
  EXPECT_GE(absent_checked, 1000);
  for (std::size_t i = 0; i < found.size(); ++i) {
    EXPECT_GE(found[i], 2) << (*landmarks_)[i].name << " never seen clearly";
  }
  EXPECT_LT(worst, 0.15 * kDeg) << "edge quantisation alone should keep it near 0.1 deg";
  RecordProperty("clear_views", checked);
  RecordProperty("worst_error_mdeg", static_cast<int>(std::lround(worst / kDeg * 1000)));
  std::printf(
      "[ info ] %d clear detections (worst error %.3f deg), %d absent checked, %d "
      "partly hidden detected\n",
      checked, worst / kDeg, absent_checked, unsure_detected);
}

// Views filled with the crate, the bench and the walls (their hues are closest to red and
// yellow): nothing but a real post in view is reported, and the crate and the bench really are
// in the image.
TEST_F(Arena, CrateBenchAndWallsAreNotLandmarks) {
  struct View {
    double x, y, yaw;
    const char* solid;
  };
  const View views[] = {
      {3.6, 0.6, -0.15, "crate"},    {4.0, -0.6, 0.8, "crate"},
      {3.9, 1.2, -0.7, "crate"},     {-1.6, 0.3, M_PI / 2, "low_bench"},
      {-2.6, 0.6, 0.7, "low_bench"}, {-0.5, 2.0, -2.6, "low_bench"},
      {0.0, 0.0, M_PI / 2, "walls"}, {-4.5, -2.0, M_PI, "walls"},
  };
  for (const View& v : views) {
    requireFree(v.x, v.y);
    std::vector<uint8_t> img;
    const auto detections = detect(v.x, v.y, v.yaw, &img);
    for (const LandmarkDetection& d : detections) {
      const Landmark& l = (*landmarks_)[d.landmark];
      const Truth t = truthOf(l, *scene_, k(), v.x, v.y, v.yaw);
      EXPECT_NE(t.expect, Expect::kNone) << "looking at the " << v.solid << ": " << l.name;
      EXPECT_LE(std::abs(d.bearing - t.bearing), t.half_angle) << v.solid << ": " << l.name;
    }
    // The solid covers a good part of the image: count pixels of its (shaded) colour.
    const sim::Colour c = [&] {
      if (std::string(v.solid) == "walls") return world_->wall_colour;
      for (const sim::Solid& s : scene_->solids) {
        if (s.name == v.solid) return s.colour;
      }
      return sim::Colour{};
    }();
    int matching = 0;
    for (std::size_t i = 0; i < img.size(); i += 3) {
      // Shading scales r, g, b alike: compare the pixel's channel ratios with the colour's.
      const double s = img[i] / 255.0 / c.r;
      if (s < 0.5 || s > 1.0) continue;
      if (std::abs(img[i + 1] / 255.0 - s * c.g) < 0.02 &&
          std::abs(img[i + 2] / 255.0 - s * c.b) < 0.02) {
        ++matching;
      }
    }
    EXPECT_GT(matching, 1500) << "the " << v.solid << " is hardly in view from (" << v.x << ", "
                              << v.y << ")";
  }
}

// A post cut by the image border has one edge outside the image: no detection. Turned until it
// is wholly inside, it is found, on either side.
TEST_F(Arena, PostCutByTheBorderIsRejectedUntilWhollyInView) {
  // From the origin the green post is 6.9 m away at 36.2 deg, its half-angle 1.0 deg.
  const Landmark& green = (*landmarks_)[1];
  const double to_green = std::atan2(green.y, green.x);
  ASSERT_EQ(truthOf(green, *scene_, k(), 0, 0, to_green).expect, Expect::kDetect);
  const double half_fov = std::atan((k().cx + 0.5) / k().fx);
  for (int side = -1; side <= 1; side += 2) {
    // Axis exactly on the border: half the post is outside.
    EXPECT_TRUE(detect(0, 0, to_green - side * half_fov).empty()) << "side " << side;
    // Axis just inside but an edge still across the border.
    EXPECT_TRUE(detect(0, 0, to_green - side * (half_fov - 0.5 * kDeg)).empty()) << "side " << side;
    // Wholly inside, by 7 px.
    const double yaw = to_green - side * (half_fov - 2.5 * kDeg);
    const auto d = detect(0, 0, yaw);
    ASSERT_EQ(d.size(), 1u) << "side " << side;
    EXPECT_EQ(d[0].landmark, 1u);
    EXPECT_NEAR(d[0].bearing, whereami::geometry::normalizeAngle(to_green - yaw), 0.5 * kDeg);
  }
}

/// A scene of one red post of the arena's size, its axis at (x, y).
sim::Scene onePost(double x, double y) {
  sim::Solid post;
  post.name = "post";
  post.shape = sim::SolidShape::kCylinder;
  post.size = Eigen::Vector3d(0.24, 0.24, 1.0);
  post.pose = Eigen::Translation3d(x, y, 0.5) * Eigen::Quaterniond::Identity();
  post.colour = {0.90f, 0.10f, 0.10f};
  post.landmark = true;
  sim::Scene scene;
  scene.solids.push_back(post);
  return scene;
}

Landmark redPost(double x, double y) {
  Landmark l;
  l.name = "post";
  l.x = x;
  l.y = y;
  l.radius = 0.12;
  l.height = 1.0;
  l.colour = {0.90f, 0.10f, 0.10f};
  return l;
}

// Why the bearing comes from the edges: a post 0.8 m away, 20 deg off-axis. The pinhole
// stretches its far-off-axis side, so the centroid's column (and the box's middle column)
// turned into a bearing lean outwards by about 0.5 deg; the mean of the edge bearings does not.
TEST(LandmarkBearing, MeanOfEdgeBearingsBeatsTheCentroidOffAxis) {
  const sim::CameraIntrinsics k;
  const double b = 20.0 * kDeg;
  const double x = 0.8 * std::cos(b), y = 0.8 * std::sin(b);
  sim::CameraRenderer camera(k);
  camera.setScene(onePost(x, y));
  std::vector<uint8_t> img;
  camera.render(opticalInMap(0, 0, 0), &img);
  const auto d =
      detectLandmarks(img.data(), k.width, k.height, 3 * k.width, pinholeOf(k), {redPost(x, y)});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].bearing, b, 0.1 * kDeg);
  const double centroid_error = bearingOfColumn(d[0].centroid_u, pinholeOf(k)) - b;
  const double middle_error =
      bearingOfColumn(d[0].box.x + 0.5 * (d[0].box.width - 1), pinholeOf(k)) - b;
  EXPECT_GT(centroid_error, 0.25 * kDeg);  // outwards: towards larger |bearing|
  EXPECT_GT(middle_error, 0.25 * kDeg);
  EXPECT_GT(centroid_error, 3.0 * std::abs(d[0].bearing - b));
  // The subtended angle gives the distance to the axis (coarsely: a pixel is 0.2 deg of 14).
  EXPECT_NEAR(distanceFromWidth(0.12, d[0].angular_width), 0.8, 0.02);
}

// Close in front, the post's top and bottom leave the image and it grows wide: at 0.4 m it is
// still taller than wide (the min_aspect default leaves room), and found dead ahead.
TEST(LandmarkBearing, PostCloseInFrontIsStillFound) {
  const sim::CameraIntrinsics k;
  sim::CameraRenderer camera(k);
  camera.setScene(onePost(0.4, 0.0));
  std::vector<uint8_t> img;
  camera.render(opticalInMap(0, 0, 0), &img);
  const auto d = detectLandmarks(img.data(), k.width, k.height, 3 * k.width, pinholeOf(k),
                                 {redPost(0.4, 0.0)});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].bearing, 0.0, 0.1 * kDeg);
  const double aspect = static_cast<double>(d[0].box.height) / d[0].box.width;
  EXPECT_GT(aspect, 1.2);
  EXPECT_LT(aspect, 1.4);
  EXPECT_NEAR(distanceFromWidth(0.12, d[0].angular_width), 0.4, 0.01);
}

// Shading: the renderer's fixed light leaves one side of a post bright and the other dark
// (0.55..0.95), so from different sides the brightness gradient across the silhouette points
// different ways. Segmentation by hue and saturation keeps the whole silhouette: its width is
// the predicted one and the bearing stays exact from every side, while a brightness-weighted
// centroid would wander with the light.
TEST(LandmarkBearing, ShadingDoesNotMoveTheBearing) {
  const sim::CameraIntrinsics k;
  sim::CameraRenderer camera(k);
  camera.setScene(onePost(0.0, 0.0));
  double weighted_min = 1e9, weighted_max = -1e9;
  for (int i = 0; i < 12; ++i) {
    const double around = i * 30.0 * kDeg;  // the camera's position on a 1.5 m circle
    const double cam_x = 1.5 * std::cos(around), cam_y = 1.5 * std::sin(around);
    const double bearing = (i % 2 ? 12.0 : -12.0) * kDeg;  // where the post should appear
    const double yaw = around + M_PI - bearing;
    std::vector<uint8_t> img;
    camera.render(opticalInMap(cam_x, cam_y, yaw), &img);
    const auto d =
        detectLandmarks(img.data(), k.width, k.height, 3 * k.width, pinholeOf(k), {redPost(0, 0)});
    ASSERT_EQ(d.size(), 1u) << "azimuth " << i * 30;
    EXPECT_NEAR(d[0].bearing, bearing, 0.1 * kDeg) << "azimuth " << i * 30;
    const double half = std::asin(0.12 / 1.5);
    const double u_left = k.cx - k.fx * std::tan(bearing + half);
    const double u_right = k.cx - k.fx * std::tan(bearing - half);
    EXPECT_NEAR(d[0].box.x - 0.5, u_left, 1.0) << "azimuth " << i * 30;
    EXPECT_NEAR(d[0].box.x + d[0].box.width - 0.5, u_right, 1.0) << "azimuth " << i * 30;
    // Brightness-weighted centroid of the post's pixels, as a bearing error.
    double sum_w = 0.0, sum_wu = 0.0;
    for (int v = d[0].box.y; v < d[0].box.y + d[0].box.height; ++v) {
      for (int u = d[0].box.x; u < d[0].box.x + d[0].box.width; ++u) {
        const uint8_t* p = &img[(static_cast<std::size_t>(v) * k.width + u) * 3];
        if (p[0] < 2 * p[1] || p[0] < 2 * p[2]) continue;  // not the red post
        sum_w += p[0];
        sum_wu += p[0] * static_cast<double>(u);
      }
    }
    const double weighted_error = bearingOfColumn(sum_wu / sum_w, pinholeOf(k)) -
                                  bearingOfColumn(d[0].centroid_u, pinholeOf(k));
    weighted_min = std::min(weighted_min, weighted_error);
    weighted_max = std::max(weighted_max, weighted_error);
  }
  EXPECT_GT(weighted_max - weighted_min, 0.3 * kDeg) << "the light should pull a weighted "
                                                        "centroid one way, then the other";
}

// --- Synthetic images: the blob tests, one at a time -----------------------------------------

struct Rgb {
  uint8_t r, g, b;
};

constexpr Rgb kRed{230, 26, 26};
constexpr Rgb kGreen{26, 191, 38};
constexpr Rgb kBlue{26, 64, 230};

class Canvas {
 public:
  Canvas(int width, int height, std::size_t padding = 0)
      : width_(width), height_(height), step_(3 * width + padding), data_(step_ * height, 0) {
    fill(0, 0, width, height, {128, 128, 120});
    // Padding that would read as a red blob hugging the right border if it were looked at.
    for (int v = 0; v < height; ++v) {
      for (std::size_t i = 3 * width; i + 2 < step_; i += 3) {
        data_[v * step_ + i] = 230;
        data_[v * step_ + i + 1] = 26;
        data_[v * step_ + i + 2] = 26;
      }
    }
  }
  /// Columns [u0, u1), rows [v0, v1).
  void fill(int u0, int v0, int u1, int v1, Rgb c) {
    for (int v = v0; v < v1; ++v) {
      for (int u = u0; u < u1; ++u) {
        uint8_t* p = &data_[v * step_ + 3 * u];
        p[0] = c.r;
        p[1] = c.g;
        p[2] = c.b;
      }
    }
  }
  std::vector<LandmarkDetection> detect(const std::vector<Landmark>& landmarks,
                                        const LandmarkDetectorParams& params = {}) const {
    return detectLandmarks(data_.data(), width_, height_, step_, PinholeIntrinsics(), landmarks,
                           params);
  }

 private:
  int width_, height_;
  std::size_t step_;
  std::vector<uint8_t> data_;
};

std::vector<Landmark> redGreenBlue() {
  std::vector<Landmark> l(3, redPost(0, 0));
  l[0].name = "red";
  l[1].name = "green";
  l[1].colour = {0.10f, 0.75f, 0.15f};
  l[2].name = "blue";
  l[2].colour = {0.10f, 0.25f, 0.90f};
  return l;
}

TEST(DetectLandmarks, RectangleGivesItsEdgeBearingBoxAndArea) {
  Canvas c(320, 240);
  c.fill(200, 50, 210, 110, kRed);
  const auto d = c.detect(redGreenBlue());
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].landmark, 0u);
  const PinholeIntrinsics k;
  const double left = bearingOfColumn(199.5, k), right = bearingOfColumn(209.5, k);
  EXPECT_NEAR(d[0].bearing, 0.5 * (left + right), 1e-12);
  EXPECT_LT(d[0].bearing, 0.0);  // right of the image centre: negative (REP 103)
  EXPECT_NEAR(d[0].angular_width, left - right, 1e-12);
  EXPECT_EQ(d[0].box.x, 200);
  EXPECT_EQ(d[0].box.y, 50);
  EXPECT_EQ(d[0].box.width, 10);
  EXPECT_EQ(d[0].box.height, 60);
  EXPECT_EQ(d[0].area, 600);
  EXPECT_NEAR(d[0].centroid_u, 204.5, 1e-9);
  EXPECT_NEAR(d[0].centroid_v, 79.5, 1e-9);
  EXPECT_GE(d[0].bearing_stddev, LandmarkDetectorParams().bearing_stddev_min);
  EXPECT_LT(d[0].bearing_stddev, 0.01);
}

TEST(DetectLandmarks, BearingIsPositiveToTheLeftAndZeroAtThePrincipalPoint) {
  Canvas c(320, 240);
  c.fill(155, 50, 165, 110, kGreen);  // centred on cx = 159.5
  c.fill(20, 50, 30, 110, kBlue);     // far left
  const auto d = c.detect(redGreenBlue());
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].landmark, 1u);  // ordered by landmark index
  EXPECT_EQ(d[1].landmark, 2u);
  EXPECT_NEAR(d[0].bearing, 0.0, 1e-12);
  EXPECT_NEAR(d[1].bearing, std::atan2(159.5 - 24.5, 277.13), 1e-3);
}

TEST(DetectLandmarks, BlobTouchingTheLeftOrRightBorderIsRejected) {
  const auto landmarks = redGreenBlue();
  Canvas left(320, 240), right(320, 240), top(320, 240), inside(320, 240);
  left.fill(0, 50, 10, 110, kRed);
  right.fill(310, 50, 320, 110, kRed);
  top.fill(100, 0, 110, 60, kRed);  // cut at the top: the bearing is still good
  inside.fill(1, 50, 11, 110, kRed);
  EXPECT_TRUE(left.detect(landmarks).empty());
  EXPECT_TRUE(right.detect(landmarks).empty());
  EXPECT_EQ(top.detect(landmarks).size(), 1u);
  EXPECT_EQ(inside.detect(landmarks).size(), 1u);
  LandmarkDetectorParams wide;
  wide.border_margin_px = 5;
  EXPECT_TRUE(inside.detect(landmarks, wide).empty());
}

TEST(DetectLandmarks, ShapeAndSizeTests) {
  const auto landmarks = redGreenBlue();
  Canvas flat(320, 240), ring(320, 240), tiny(320, 240), line(320, 240);
  flat.fill(100, 100, 160, 110, kRed);  // lying down: wider than tall
  ring.fill(100, 50, 130, 110, kRed);   // a hollow frame: fills 36 % of its box
  ring.fill(104, 54, 126, 106, {128, 128, 120});
  tiny.fill(100, 100, 103, 106, kRed);  // 18 px
  line.fill(100, 20, 101, 200, kRed);   // 1 px wide: opened away
  EXPECT_TRUE(flat.detect(landmarks).empty());
  EXPECT_TRUE(ring.detect(landmarks).empty());
  EXPECT_TRUE(tiny.detect(landmarks).empty());
  EXPECT_TRUE(line.detect(landmarks).empty());
  // Each test is the one that rejects: relaxed, the blob is found.
  LandmarkDetectorParams p;
  p.min_aspect = 0.1;
  EXPECT_EQ(flat.detect(landmarks, p).size(), 1u);
  p = LandmarkDetectorParams();
  p.min_fill = 0.3;
  EXPECT_EQ(ring.detect(landmarks, p).size(), 1u);
  p = LandmarkDetectorParams();
  p.min_area_px = 10;
  EXPECT_EQ(tiny.detect(landmarks, p).size(), 1u);
  p = LandmarkDetectorParams();
  p.opening_kernel_px = 1;
  EXPECT_EQ(line.detect(landmarks, p).size(), 1u);
}

TEST(DetectLandmarks, LargestBlobWinsUnlessASecondRivalsIt) {
  const auto landmarks = redGreenBlue();
  Canvas small_rival(320, 240), big_rival(320, 240);
  small_rival.fill(100, 50, 120, 150, kRed);  // 2000 px
  small_rival.fill(250, 50, 256, 80, kRed);   // 180 px: a speck of the same colour
  const auto d = small_rival.detect(landmarks);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].box.x, 100);
  EXPECT_EQ(d[0].area, 2000);
  // A post split in two by something thin in front: neither half's edges are the post's.
  big_rival.fill(100, 50, 110, 150, kRed);
  big_rival.fill(112, 50, 120, 150, kRed);
  EXPECT_TRUE(big_rival.detect(landmarks).empty());
}

TEST(DetectLandmarks, HueSaturationAndValueWindows) {
  const auto landmarks = redGreenBlue();
  struct Case {
    Rgb colour;
    int expect;  // landmark index, -1: none
  };
  const Case cases[] = {
      {kRed, 0},
      {{120, 14, 14}, 0},     // the red post's darkest shade (0.55)
      {{230, 60, 26}, 0},     // hue 9 deg: still red (tolerance 10 deg)
      {{230, 100, 26}, -1},   // hue 22 deg: orange, the bench's side of red
      {{178, 140, 76}, -1},   // the crate's colour
      {{230, 140, 140}, -1},  // pink: saturation 0.39
      {{38, 5, 5}, -1},       // too dark: value 0.15
      {{26, 191, 38}, 1},
      {{26, 64, 230}, 2},
      {{204, 214, 237}, -1},  // the sky
  };
  for (const Case& cs : cases) {
    Canvas c(320, 240);
    c.fill(100, 50, 115, 130, cs.colour);
    const auto d = c.detect(landmarks);
    const std::string what = std::to_string(cs.colour.r) + "," + std::to_string(cs.colour.g) + "," +
                             std::to_string(cs.colour.b);
    if (cs.expect < 0) {
      EXPECT_TRUE(d.empty()) << what;
    } else {
      ASSERT_EQ(d.size(), 1u) << what;
      EXPECT_EQ(d[0].landmark, static_cast<std::size_t>(cs.expect)) << what;
    }
  }
}

TEST(DetectLandmarks, PaddedRowsAreSkipped) {
  Canvas packed(320, 240), padded(320, 240, 17);
  packed.fill(150, 40, 170, 140, kBlue);
  padded.fill(150, 40, 170, 140, kBlue);
  const auto a = packed.detect(redGreenBlue()), b = padded.detect(redGreenBlue());
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);  // the red padding is not an image column
  EXPECT_EQ(b[0].landmark, 2u);
  EXPECT_DOUBLE_EQ(a[0].bearing, b[0].bearing);
  EXPECT_EQ(a[0].area, b[0].area);
}

TEST(DetectLandmarks, StddevGrowsWithEdgeNoiseAndHasAFloor) {
  Canvas c(320, 240);
  c.fill(150, 40, 170, 140, kRed);
  LandmarkDetectorParams p;
  p.edge_stddev_px = 0.0;
  const double floor_only = c.detect(redGreenBlue(), p)[0].bearing_stddev;
  EXPECT_DOUBLE_EQ(floor_only, p.bearing_stddev_min);
  p.edge_stddev_px = 2.0;
  const double noisy = c.detect(redGreenBlue(), p)[0].bearing_stddev;
  // Two edges of 2 px each, averaged: sqrt(2) px at fx 277 px.
  EXPECT_NEAR(noisy, std::hypot(std::sqrt(2.0) / 277.13, p.bearing_stddev_min), 1e-5);
}

TEST(DetectLandmarks, RejectsBadInput) {
  std::vector<uint8_t> img(320 * 240 * 3, 0);
  const auto l = redGreenBlue();
  const PinholeIntrinsics k;
  EXPECT_THROW(detectLandmarks(nullptr, 320, 240, 960, k, l), std::invalid_argument);
  EXPECT_THROW(detectLandmarks(img.data(), 0, 240, 960, k, l), std::invalid_argument);
  EXPECT_THROW(detectLandmarks(img.data(), 320, 240, 959, k, l), std::invalid_argument);
  PinholeIntrinsics bad = k;
  bad.fx = 0.0;
  EXPECT_THROW(detectLandmarks(img.data(), 320, 240, 960, bad, l), std::invalid_argument);
  EXPECT_TRUE(detectLandmarks(img.data(), 320, 240, 960, k, {}).empty());
}

// --- Parameters and the world's landmark list ------------------------------------------------

TEST(LandmarkDetectorParams, DefaultsAreValidAndEachBadValueIsNamed) {
  EXPECT_NO_THROW(validate(LandmarkDetectorParams()));
  const std::vector<std::pair<std::string, std::function<void(LandmarkDetectorParams&)>>> bad{
      {"hue_tolerance_deg", [](auto& p) { p.hue_tolerance_deg = 0.0; }},
      {"hue_tolerance_deg", [](auto& p) { p.hue_tolerance_deg = std::nan(""); }},
      {"saturation_min", [](auto& p) { p.saturation_min = 1.5; }},
      {"value_min", [](auto& p) { p.value_min = -0.1; }},
      {"opening_kernel_px", [](auto& p) { p.opening_kernel_px = 4; }},
      {"min_area_px", [](auto& p) { p.min_area_px = 0; }},
      {"min_aspect", [](auto& p) { p.min_aspect = -1.0; }},
      {"min_fill", [](auto& p) { p.min_fill = 1.2; }},
      {"ambiguous_area_ratio", [](auto& p) { p.ambiguous_area_ratio = 0.0; }},
      {"border_margin_px", [](auto& p) { p.border_margin_px = -1; }},
      {"edge_stddev_px", [](auto& p) { p.edge_stddev_px = -0.5; }},
      {"bearing_stddev_min", [](auto& p) { p.bearing_stddev_min = 0.0; }},
  };
  for (const auto& [name, spoil] : bad) {
    LandmarkDetectorParams p;
    spoil(p);
    try {
      validate(p);
      ADD_FAILURE() << name << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

sim::Solid cylinderSolid(const std::string& name, sim::Colour colour, bool landmark = true) {
  sim::Solid s;
  s.name = name;
  s.shape = sim::SolidShape::kCylinder;
  s.size = Eigen::Vector3d(0.2, 0.2, 1.0);
  s.pose = Eigen::Translation3d(1.0, 2.0, 0.5) * Eigen::Quaterniond::Identity();
  s.colour = colour;
  s.landmark = landmark;
  return s;
}

/// The message landmarksFromWorld throws, or "" if it does not.
std::string complaint(const sim::World& world) {
  try {
    landmarksFromWorld(world);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(LandmarksFromWorld, OnlyLandmarksAndTheirGeometry) {
  sim::World w;
  w.solids.push_back(cylinderSolid("post_a", {0.9f, 0.1f, 0.1f}));
  sim::Solid box = cylinderSolid("box", {0.5f, 0.5f, 0.5f}, false);
  box.shape = sim::SolidShape::kBox;
  w.solids.push_back(box);
  w.solids.push_back(cylinderSolid("post_b", {0.1f, 0.1f, 0.9f}));
  w.solids.back().pose.translation() = Eigen::Vector3d(-3.0, 0.5, 0.5);
  const auto l = landmarksFromWorld(w);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].name, "post_a");
  EXPECT_EQ(l[1].name, "post_b");
  EXPECT_DOUBLE_EQ(l[0].x, 1.0);
  EXPECT_DOUBLE_EQ(l[0].y, 2.0);
  EXPECT_DOUBLE_EQ(l[1].x, -3.0);
  EXPECT_DOUBLE_EQ(l[0].radius, 0.1);
  EXPECT_DOUBLE_EQ(l[0].height, 1.0);
}

TEST(LandmarksFromWorld, HuesTooCloseNameBothLandmarks) {
  sim::World w;
  w.solids.push_back(cylinderSolid("red_post", {0.9f, 0.1f, 0.1f}));
  w.solids.push_back(cylinderSolid("blue_post", {0.1f, 0.1f, 0.9f}));
  w.solids.push_back(cylinderSolid("scarlet_post", {0.9f, 0.25f, 0.1f}));  // hue 11 deg
  const std::string why = complaint(w);
  EXPECT_NE(why.find("red_post"), std::string::npos) << why;
  EXPECT_NE(why.find("scarlet_post"), std::string::npos) << why;
  EXPECT_EQ(why.find("blue_post"), std::string::npos) << why;
  // Across the hue circle's seam too: 355 deg and 5 deg are 10 deg apart.
  w.solids.resize(1);
  w.solids.push_back(cylinderSolid("crimson_post", {0.9f, 0.1f, 0.17f}));
  EXPECT_NE(complaint(w).find("crimson_post"), std::string::npos);
  // A finer tolerance tells them apart.
  LandmarkDetectorParams fine;
  fine.hue_tolerance_deg = 2.0;
  EXPECT_EQ(landmarksFromWorld(w, fine).size(), 2u);
}

TEST(LandmarksFromWorld, UndetectableLandmarksAndLookalikesAreNamed) {
  sim::World grey;
  grey.solids.push_back(cylinderSolid("grey_post", {0.6f, 0.55f, 0.5f}));
  EXPECT_NE(complaint(grey).find("grey_post"), std::string::npos);

  sim::World box;
  box.solids.push_back(cylinderSolid("box_post", {0.9f, 0.1f, 0.1f}));
  box.solids.back().shape = sim::SolidShape::kBox;
  EXPECT_NE(complaint(box).find("box_post"), std::string::npos);

  sim::World lookalike;
  lookalike.solids.push_back(cylinderSolid("red_post", {0.9f, 0.1f, 0.1f}));
  lookalike.solids.push_back(cylinderSolid("red_bin", {0.8f, 0.12f, 0.1f}, false));
  const std::string why = complaint(lookalike);
  EXPECT_NE(why.find("red_bin"), std::string::npos) << why;
  EXPECT_NE(why.find("red_post"), std::string::npos) << why;

  sim::World red_walls;
  red_walls.wall_colour = {0.8f, 0.1f, 0.1f};
  red_walls.solids.push_back(cylinderSolid("red_post", {0.9f, 0.1f, 0.1f}));
  EXPECT_NE(complaint(red_walls).find("walls"), std::string::npos);
}

// --- Image encodings -------------------------------------------------------------------------

/// A 3 x 2 image whose every byte differs, with `padding` bytes per row.
std::vector<uint8_t> pattern(std::size_t channels, std::size_t padding) {
  const std::size_t step = 3 * channels + padding;
  std::vector<uint8_t> data(2 * step, 0xEE);
  for (std::size_t v = 0; v < 2; ++v) {
    for (std::size_t i = 0; i < 3 * channels; ++i) data[v * step + i] = 10 * v + i + 1;
  }
  return data;
}

TEST(ToRgb8, Rgb8AndBgr8Exactly) {
  const auto data = pattern(3, 0);
  std::vector<uint8_t> rgb;
  std::string error;
  ASSERT_TRUE(toRgb8("rgb8", data.data(), data.size(), 3, 2, 9, &rgb, &error)) << error;
  EXPECT_EQ(rgb, data);
  ASSERT_TRUE(toRgb8("bgr8", data.data(), data.size(), 3, 2, 9, &rgb, &error)) << error;
  const std::vector<uint8_t> swapped{3, 2, 1, 6, 5, 4, 9, 8, 7, 13, 12, 11, 16, 15, 14, 19, 18, 17};
  EXPECT_EQ(rgb, swapped);
}

TEST(ToRgb8, AlphaIsDroppedAndPaddingSkipped) {
  const auto data = pattern(4, 5);  // step 17: 12 bytes of pixels, 5 of padding
  std::vector<uint8_t> rgb;
  std::string error;
  ASSERT_TRUE(toRgb8("rgba8", data.data(), data.size(), 3, 2, 17, &rgb, &error)) << error;
  EXPECT_EQ(
      rgb, (std::vector<uint8_t>{1, 2, 3, 5, 6, 7, 9, 10, 11, 11, 12, 13, 15, 16, 17, 19, 20, 21}));
  ASSERT_TRUE(toRgb8("bgra8", data.data(), data.size(), 3, 2, 17, &rgb, &error)) << error;
  EXPECT_EQ(
      rgb, (std::vector<uint8_t>{3, 2, 1, 7, 6, 5, 11, 10, 9, 13, 12, 11, 17, 16, 15, 21, 20, 19}));
  const auto padded = pattern(3, 3);
  ASSERT_TRUE(toRgb8("rgb8", padded.data(), padded.size(), 3, 2, 12, &rgb, &error)) << error;
  EXPECT_EQ(rgb, pattern(3, 0));
}

TEST(ToRgb8, ColourlessAndUnknownEncodingsAreRejectedByName) {
  const std::vector<uint8_t> data(64, 7);
  std::vector<uint8_t> rgb{1, 2, 3};
  for (const std::string enc : {"mono8", "mono16", "bayer_rggb8", "8UC1"}) {
    std::string error;
    EXPECT_FALSE(toRgb8(enc, data.data(), data.size(), 4, 2, 8, &rgb, &error));
    EXPECT_NE(error.find("'" + enc + "'"), std::string::npos) << error;
    EXPECT_NE(error.find("no colour"), std::string::npos) << error;
  }
  std::string error;
  EXPECT_FALSE(toRgb8("yuv422", data.data(), data.size(), 4, 2, 8, &rgb, &error));
  EXPECT_NE(error.find("'yuv422'"), std::string::npos) << error;
  EXPECT_NE(error.find("rgb8"), std::string::npos) << error;  // says what would do
  EXPECT_EQ(rgb, (std::vector<uint8_t>{1, 2, 3}));            // untouched on failure
}

TEST(ToRgb8, SizesThatDoNotAddUpAreRejected) {
  const auto data = pattern(3, 0);
  std::vector<uint8_t> rgb;
  std::string error;
  EXPECT_FALSE(toRgb8("rgb8", data.data(), data.size(), 3, 2, 8, &rgb, &error));
  EXPECT_NE(error.find("step"), std::string::npos) << error;
  EXPECT_FALSE(toRgb8("rgb8", data.data(), data.size() - 1, 3, 2, 9, &rgb, &error));
  EXPECT_NE(error.find("bytes"), std::string::npos) << error;
  EXPECT_FALSE(toRgb8("rgb8", data.data(), data.size(), 0, 2, 9, &rgb, &error));
  EXPECT_FALSE(toRgb8("rgb8", nullptr, 0, 3, 2, 9, &rgb, &error));
}

// --- Laser range along a bearing -------------------------------------------------------------

/// 181 beams, one per degree from -90 deg; 5 m everywhere except a post around beam 97 (+7 deg).
struct Scan {
  std::vector<float> ranges = std::vector<float>(181, 5.0f);
  double angle_min = -M_PI / 2;
  double increment = kDeg;
  double range_min = 0.1;
  double range_max = 30.0;
  Scan() {
    const float post[] = {2.02f, 1.99f, 1.97f, 1.98f, 2.03f};
    for (int i = 0; i < 5; ++i) ranges[95 + i] = post[i];
  }
  double angleOf(int i) const { return angle_min + i * increment; }
  std::optional<double> at(double bearing, double half_window,
                           RangeReduction r = RangeReduction::kMin) const {
    return rangeAlongBearing(ranges, angle_min, increment, range_min, range_max, bearing,
                             half_window, r);
  }
};

TEST(RangeAlongBearing, MinAndMedianOfTheWindow) {
  const Scan s;
  const double b = s.angleOf(97);
  EXPECT_FLOAT_EQ(*s.at(b, 2 * kDeg), 1.97f);
  EXPECT_FLOAT_EQ(*s.at(b, 2 * kDeg, RangeReduction::kMedian), 1.99f);
  EXPECT_FLOAT_EQ(*s.at(b, 0.4 * kDeg), 1.97f);  // the nearest beam only
  // Even count: the mean of the middle two (beams 96..97 within half a degree of 96.5).
  EXPECT_NEAR(*s.at(s.angleOf(96) + 0.5 * kDeg, 0.6 * kDeg, RangeReduction::kMedian),
              0.5 * (1.99 + 1.97), 1e-6);
  // Between two beams with a window narrower than half a beam: nothing to read.
  EXPECT_FALSE(s.at(s.angleOf(96) + 0.5 * kDeg, 0.2 * kDeg).has_value());
}

TEST(RangeAlongBearing, WindowEdgesAreInclusive) {
  Scan s;
  s.ranges[94] = 0.5f;   // 3 beams left of the centre
  s.ranges[100] = 0.6f;  // 3 beams right
  const double b = s.angleOf(97);
  EXPECT_FLOAT_EQ(*s.at(b, 2 * kDeg), 1.97f);        // 94 and 100 just outside
  EXPECT_FLOAT_EQ(*s.at(b, 3 * kDeg), 0.5f);         // exactly on the edge: in
  EXPECT_FLOAT_EQ(*s.at(b + 1e-6, 3 * kDeg), 0.6f);  // 94 just out, 100 still in
}

TEST(RangeAlongBearing, InvalidBeamsAreSkipped) {
  Scan s;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  s.ranges[96] = nan;
  s.ranges[97] = -inf;   // REP 117: closer than range_min
  s.ranges[98] = 0.05f;  // below range_min
  EXPECT_FLOAT_EQ(*s.at(s.angleOf(97), 2 * kDeg), 2.02f);
  EXPECT_FLOAT_EQ(*s.at(s.angleOf(97), 2 * kDeg, RangeReduction::kMedian), 2.025f);
  s.ranges[95] = inf;    // no return
  s.ranges[99] = 30.0f;  // a max reading (range_max when not inf)
  EXPECT_FALSE(s.at(s.angleOf(97), 2 * kDeg).has_value());
}

TEST(RangeAlongBearing, BearingOutsideTheScan) {
  const Scan s;
  EXPECT_FALSE(s.at(2.0, 5 * kDeg).has_value());  // 114.6 deg: behind a 180 deg scan
  EXPECT_FALSE(s.at(-M_PI, 5 * kDeg).has_value());
  // Just past the last beam but within the window: that beam.
  EXPECT_FLOAT_EQ(*s.at(M_PI / 2 + 0.5 * kDeg, 1 * kDeg), 5.0f);
}

TEST(RangeAlongBearing, NegativeIncrementAndFullCircleWrap) {
  // The same scan listed the other way round (a laser mounted upside down).
  Scan s;
  Scan flipped;
  std::reverse(flipped.ranges.begin(), flipped.ranges.end());
  flipped.angle_min = M_PI / 2;
  flipped.increment = -kDeg;
  EXPECT_FLOAT_EQ(*flipped.at(s.angleOf(97), 2 * kDeg), 1.97f);

  // 360 beams from -180 deg: the window around 180 deg takes beams from both ends.
  std::vector<float> circle(360, 5.0f);
  circle[0] = 1.0f;    // -180 deg
  circle[359] = 2.0f;  // +179 deg
  circle[1] = 3.0f;    // -179 deg
  EXPECT_FLOAT_EQ(*rangeAlongBearing(circle, -M_PI, kDeg, 0.1, 30.0, M_PI - 0.5 * kDeg, 0.6 * kDeg),
                  1.0f);
  EXPECT_FLOAT_EQ(
      *rangeAlongBearing(circle, -M_PI, kDeg, 0.1, 30.0, M_PI, 1.2 * kDeg, RangeReduction::kMedian),
      2.0f);
}

TEST(RangeAlongBearing, RejectsBadArguments) {
  const Scan s;
  EXPECT_THROW(rangeAlongBearing(s.ranges, 0.0, 0.0, 0.1, 30, 0.0, 0.1), std::invalid_argument);
  EXPECT_THROW(rangeAlongBearing(s.ranges, 0.0, kDeg, 0.1, 30, 0.0, -0.1), std::invalid_argument);
  EXPECT_THROW(rangeAlongBearing(s.ranges, 0.0, kDeg, 0.1, 30, std::nan(""), 0.1),
               std::invalid_argument);
  EXPECT_FALSE(rangeAlongBearing({}, 0.0, kDeg, 0.1, 30, 0.0, 0.1).has_value());
}

}  // namespace
