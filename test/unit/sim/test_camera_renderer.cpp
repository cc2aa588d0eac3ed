// The off-screen camera: sky and floor, colours surviving the shading, pinhole-exact edge
// positions (off-centre principal point, fx != fy), viewing direction, cylinders and their
// caps, output layout and determinism, occlusion, and several renderers in one process.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "whereami/sim/camera_renderer.hpp"

using whereami::sim::CameraIntrinsics;
using whereami::sim::CameraRenderer;
using whereami::sim::Colour;
using whereami::sim::Scene;
using whereami::sim::Solid;
using whereami::sim::SolidShape;

namespace {

using Rgb = std::array<int, 3>;

constexpr Colour kRed{1.0f, 0.0f, 0.0f};
constexpr Colour kGreen{0.0f, 1.0f, 0.0f};
constexpr Colour kBlue{0.0f, 0.0f, 1.0f};

/// Optical frame of a camera at `position` whose body (x forward, z up) has yaw, then pitch
/// (positive = looking down).
Eigen::Isometry3d opticalPose(const Eigen::Vector3d& position, double yaw, double pitch = 0.0) {
  Eigen::Matrix3d optical_in_body;  // columns: optical x, y, z in the body frame
  optical_in_body << 0, 0, 1,       //
      -1, 0, 0,                     //
      0, -1, 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = position;
  pose.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix() *
                  optical_in_body;
  return pose;
}

Solid box(const Eigen::Vector3d& centre, const Eigen::Vector3d& size, Colour colour) {
  Solid s;
  s.shape = SolidShape::kBox;
  s.size = size;
  s.pose = Eigen::Translation3d(centre);
  s.colour = colour;
  return s;
}

Solid cylinder(const Eigen::Vector3d& centre, double radius, double height, Colour colour) {
  Solid s = box(centre, Eigen::Vector3d(2 * radius, 2 * radius, height), colour);
  s.shape = SolidShape::kCylinder;
  return s;
}

Rgb pixel(const std::vector<uint8_t>& img, const CameraIntrinsics& k, int u, int v) {
  const size_t i = (static_cast<size_t>(v) * k.width + u) * 3;
  return {img[i], img[i + 1], img[i + 2]};
}

Rgb expected(const Colour& c) {
  return {static_cast<int>(std::lround(255 * c.r)), static_cast<int>(std::lround(255 * c.g)),
          static_cast<int>(std::lround(255 * c.b))};
}

bool near(const Rgb& a, const Rgb& b, int tol = 2) {
  for (int i = 0; i < 3; ++i) {
    if (std::abs(a[i] - b[i]) > tol) return false;
  }
  return true;
}

bool isRed(const Rgb& p) { return p[0] > 150 && p[1] < 80 && p[2] < 80; }
bool isGreen(const Rgb& p) { return p[1] > 150 && p[0] < 80 && p[2] < 80; }
bool isBlue(const Rgb& p) { return p[2] > 150 && p[0] < 80 && p[1] < 80; }

int centreU(const CameraIntrinsics& k) { return static_cast<int>(std::lround(k.cx)); }
int centreV(const CameraIntrinsics& k) { return static_cast<int>(std::lround(k.cy)); }

std::vector<uint8_t> renderOnce(const Scene& scene, const Eigen::Isometry3d& pose,
                                const CameraIntrinsics& k = CameraIntrinsics()) {
  CameraRenderer renderer(k);
  renderer.setScene(scene);
  std::vector<uint8_t> img;
  renderer.render(pose, &img);
  return img;
}

const Eigen::Isometry3d kLookAlongX = opticalPose(Eigen::Vector3d(0, 0, 0.5), 0.0);

TEST(CameraRenderer, EmptySceneShowsSkyAboveAndFloorBelow) {
  Scene scene;
  scene.sky = {0.2f, 0.4f, 0.9f};
  scene.floor = {0.5f, 0.5f, 0.45f};
  const CameraIntrinsics k;
  const auto img = renderOnce(scene, kLookAlongX, k);
  ASSERT_EQ(img.size(), static_cast<size_t>(k.width * k.height * 3));
  for (int u = 0; u < k.width; ++u) {
    ASSERT_TRUE(near(pixel(img, k, u, 0), expected(scene.sky))) << "top row, column " << u;
    ASSERT_TRUE(near(pixel(img, k, u, k.height - 1), expected(scene.floor)))
        << "bottom row, column " << u;
  }
  // The horizon sits just below the principal row (the floor ends at the far clip, 50 m away).
  EXPECT_TRUE(near(pixel(img, k, 10, centreV(k) - 1), expected(scene.sky)));
  EXPECT_TRUE(near(pixel(img, k, 10, centreV(k) + 10), expected(scene.floor)));
}

TEST(CameraRenderer, RedBoxStraightAheadIsRedInTheMiddleOnly) {
  Scene scene;
  scene.solids.push_back(box({3, 0, 0.5}, {1, 1, 1}, kRed));
  const CameraIntrinsics k;
  const auto img = renderOnce(scene, kLookAlongX, k);
  const Rgb c = pixel(img, k, centreU(k), centreV(k));
  EXPECT_TRUE(isRed(c)) << c[0] << " " << c[1] << " " << c[2];
  EXPECT_FALSE(isRed(pixel(img, k, 5, centreV(k))));
  EXPECT_FALSE(isRed(pixel(img, k, k.width - 6, centreV(k))));
}

/// First and last red columns in row v, -1 if none.
std::pair<int, int> redSpanInRow(const std::vector<uint8_t>& img, const CameraIntrinsics& k,
                                 int v) {
  int first = -1, last = -1;
  for (int u = 0; u < k.width; ++u) {
    if (isRed(pixel(img, k, u, v))) {
      if (first < 0) first = u;
      last = u;
    }
  }
  return {first, last};
}

TEST(CameraRenderer, EdgesLandWhereThePinholeModelPutsThem) {
  CameraIntrinsics k;
  k.fx = 300.0;
  k.fy = 280.0;
  k.cx = 150.55;  // off-centre principal point, both axes
  k.cy = 131.5;
  // A tall box left of the optical axis: x in [4.8, 5.4], y in [0.7, 1.3], z in [0, 1.6].
  Scene scene;
  scene.solids.push_back(box({5.1, 1.0, 0.8}, {0.6, 0.6, 1.6}, kRed));
  const Eigen::Isometry3d pose = kLookAlongX;
  const auto img = renderOnce(scene, pose, k);

  auto project = [&](const Eigen::Vector3d& world) {
    const Eigen::Vector3d p = pose.inverse() * world;
    return Eigen::Vector2d(k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy);
  };
  // Silhouette: left = front-left vertical edge, right = back-right vertical edge, top (above
  // the camera) = front-top edge, bottom = front-bottom edge. Expected (chosen so that each
  // lies 0.3 px from a pixel centre, which makes the exact checks below catch half-pixel
  // errors in either direction): u 69.30 and 111.66, v 67.33 and 160.67.
  const double u_left = project({4.8, 1.3, 0.8}).x();
  const double u_right = project({5.4, 0.7, 0.8}).x();
  const double v_top = project({4.8, 1.0, 1.6}).y();
  const double v_bottom = project({4.8, 1.0, 0.0}).y();
  ASSERT_LT(u_right, k.cx - 30);  // well off-centre, left of the optical axis

  // Vertical edges, in a row through the box's middle height.
  const int v_mid = static_cast<int>(std::lround(project({4.8, 1.0, 0.8}).y()));
  const auto [first, last] = redSpanInRow(img, k, v_mid);
  ASSERT_GE(first, 0) << "no red in row " << v_mid;
  // The red/non-red transitions lie half a pixel outside the outermost red pixel centres.
  EXPECT_NEAR(first - 0.5, u_left, 1.0);
  EXPECT_NEAR(last + 0.5, u_right, 1.0);
  // Pixel-exact: a pixel is red iff its centre is inside the projected box.
  EXPECT_EQ(first, static_cast<int>(std::ceil(u_left)));
  EXPECT_EQ(last, static_cast<int>(std::floor(u_right)));

  // Horizontal edges, in a column through the front face.
  const int u_mid = static_cast<int>(std::lround(project({4.8, 1.0, 0.8}).x()));
  int top = -1, bottom = -1;
  for (int v = 0; v < k.height; ++v) {
    if (isRed(pixel(img, k, u_mid, v))) {
      if (top < 0) top = v;
      bottom = v;
    }
  }
  ASSERT_GE(top, 0) << "no red in column " << u_mid;
  EXPECT_NEAR(top - 0.5, v_top, 1.0);
  EXPECT_NEAR(bottom + 0.5, v_bottom, 1.0);
  EXPECT_EQ(top, static_cast<int>(std::ceil(v_top)));
  EXPECT_EQ(bottom, static_cast<int>(std::floor(v_bottom)));
}

TEST(CameraRenderer, RotatedCameraSeesWhatItFaces) {
  Scene scene;
  scene.solids.push_back(box({3, 0, 0.5}, {1, 1, 1}, kRed));   // along +x
  scene.solids.push_back(box({0, 3, 0.5}, {1, 1, 1}, kBlue));  // along +y
  const CameraIntrinsics k;
  CameraRenderer renderer(k);
  renderer.setScene(scene);
  std::vector<uint8_t> img;

  renderer.render(opticalPose({0, 0, 0.5}, M_PI / 2), &img);
  EXPECT_TRUE(isBlue(pixel(img, k, centreU(k), centreV(k))));
  int red = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) red += isRed(pixel(img, k, u, v)) ? 1 : 0;
  }
  EXPECT_EQ(red, 0);

  renderer.render(opticalPose({0, 0, 0.5}, 0.0), &img);  // and back: the red box again
  EXPECT_TRUE(isRed(pixel(img, k, centreU(k), centreV(k))));
}

TEST(CameraRenderer, CylinderRendersWithItsSideAndCap) {
  Scene scene;
  scene.solids.push_back(cylinder({3, 0, 0.6}, 0.4, 1.2, kBlue));
  const CameraIntrinsics k;
  CameraRenderer renderer(k);
  renderer.setScene(scene);
  std::vector<uint8_t> img;
  renderer.render(kLookAlongX, &img);
  const int cu = centreU(k), cv = centreV(k);
  EXPECT_TRUE(isBlue(pixel(img, k, cu, cv)));
  // Half-width of the silhouette: fx tan(asin(r / d)) = 37.3 px.
  EXPECT_TRUE(isBlue(pixel(img, k, cu - 33, cv)));
  EXPECT_TRUE(isBlue(pixel(img, k, cu + 33, cv)));
  EXPECT_FALSE(isBlue(pixel(img, k, cu - 42, cv)));
  EXPECT_FALSE(isBlue(pixel(img, k, cu + 42, cv)));

  // Looking straight down on it: the top cap (culled if wound the wrong way round).
  renderer.render(opticalPose({3, 0, 3}, 0.0, M_PI / 2), &img);
  EXPECT_TRUE(isBlue(pixel(img, k, cu, cv)));
  EXPECT_FALSE(isBlue(pixel(img, k, 5, 5)));
}

TEST(CameraRenderer, OutputSizeAndDeterminism) {
  const CameraIntrinsics k = CameraIntrinsics::fromFov(64, 48, M_PI / 3);
  EXPECT_NEAR(k.fx, 32.0 / std::tan(M_PI / 6), 1e-9);
  EXPECT_DOUBLE_EQ(k.fy, k.fx);
  EXPECT_DOUBLE_EQ(k.cx, 31.5);
  EXPECT_DOUBLE_EQ(k.cy, 23.5);
  EXPECT_NEAR(CameraIntrinsics::fromFov(320, 240, M_PI / 3).fx, CameraIntrinsics().fx, 0.01);

  Scene scene;
  scene.solids.push_back(box({3, 0.4, 0.5}, {1, 1, 1}, kRed));
  scene.solids.push_back(cylinder({4, -1, 0.5}, 0.3, 1.0, kGreen));
  CameraRenderer renderer(k);
  renderer.setScene(scene);
  const Eigen::Isometry3d pose = opticalPose({0.1, -0.2, 0.4}, 0.1, 0.05);
  std::vector<uint8_t> a(7, 42), b;
  renderer.render(pose, &a);
  renderer.render(pose, &b);
  EXPECT_EQ(a.size(), 64u * 48u * 3u);
  EXPECT_EQ(a, b);
}

TEST(CameraRenderer, NearBoxOccludesFarBox) {
  Scene scene;
  // The near one comes first, so without the depth test the far one would paint over it.
  scene.solids.push_back(box({2, 0, 0.5}, {0.3, 0.3, 0.3}, kGreen));  // ±22 px
  scene.solids.push_back(box({4, 0, 0.5}, {1, 1, 1}, kRed));          // ±40 px
  const CameraIntrinsics k;
  const auto img = renderOnce(scene, kLookAlongX, k);
  EXPECT_TRUE(isGreen(pixel(img, k, centreU(k), centreV(k))));
  // The far red box is still visible around the near green one.
  EXPECT_TRUE(isRed(pixel(img, k, centreU(k) + 31, centreV(k))));
}

TEST(CameraRenderer, SeveralRenderersCoexist) {
  Scene red, green;
  red.solids.push_back(box({3, 0, 0.5}, {1, 1, 1}, kRed));
  green.solids.push_back(box({3, 0, 0.5}, {1, 1, 1}, kGreen));
  const CameraIntrinsics ka;
  const CameraIntrinsics kb = CameraIntrinsics::fromFov(64, 48, M_PI / 3);
  CameraRenderer a(ka), b(kb);
  a.setScene(red);
  b.setScene(green);
  std::vector<uint8_t> a1, b1, a2;
  a.render(kLookAlongX, &a1);
  b.render(kLookAlongX, &b1);
  a.render(kLookAlongX, &a2);
  EXPECT_TRUE(isRed(pixel(a1, ka, centreU(ka), centreV(ka))));
  EXPECT_TRUE(isGreen(pixel(b1, kb, centreU(kb), centreV(kb))));
  EXPECT_EQ(b1.size(), 64u * 48u * 3u);
  EXPECT_EQ(a1, a2);

  CameraRenderer moved(std::move(a));  // a renderer survives being moved
  moved.render(kLookAlongX, &a2);
  EXPECT_EQ(a1, a2);
}

TEST(CameraRenderer, RejectsBadIntrinsics) {
  CameraIntrinsics k;
  k.width = 0;
  EXPECT_THROW(CameraRenderer{k}, std::invalid_argument);
  k = CameraIntrinsics();
  k.near_clip = 0.0;
  EXPECT_THROW(CameraRenderer{k}, std::invalid_argument);
  k = CameraIntrinsics();
  k.fy = -1.0;
  EXPECT_THROW(CameraRenderer{k}, std::invalid_argument);
}

}  // namespace
