// The simulator's off-screen camera: OSMesa context per renderer, the scene baked once into a
// display list of world-frame, pre-shaded polygons, and a projection matrix built from the
// pinhole intrinsics so that GL's rasterisation lands points exactly where K puts them.
#include "whereami/sim/camera_renderer.hpp"

#include <GL/osmesa.h>
// <GL/osmesa.h> pulls in <GL/gl.h>; included explicitly for clarity.
#include <GL/gl.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace whereami::sim {

namespace {

constexpr int kCylinderSegments = 32;

/// Direction towards the (fixed, world-frame) light used to shade the solids' faces.
const Eigen::Vector3d& lightDirection() {
  static const Eigen::Vector3d l = Eigen::Vector3d(0.35, 0.6, 0.9).normalized();
  return l;
}

/// Brightness factor of a surface with world-frame unit normal n. Unclamped and never below
/// 0.55, so every face orientation gets its own shade and no face turns black.
double shade(const Eigen::Vector3d& n) { return 0.75 + 0.25 * n.dot(lightDirection()); }

void emitColour(const Colour& c, double factor) {
  glColor3f(static_cast<float>(c.r * factor), static_cast<float>(c.g * factor),
            static_cast<float>(c.b * factor));
}

void emitVertex(const Eigen::Vector3d& p) { glVertex3d(p.x(), p.y(), p.z()); }

/// A box's six faces as quads, counter-clockwise seen from outside, in world coordinates.
void emitBox(const Solid& s) {
  const Eigen::Vector3d h = 0.5 * s.size.cwiseAbs();
  const Eigen::Matrix3d r = s.pose.linear();
  for (int a = 0; a < 3; ++a) {
    for (int sign = -1; sign <= 1; sign += 2) {
      // Face axes u, v with u × v = outward normal (e_b × e_c = e_a for cyclic a, b, c).
      int b = (a + 1) % 3, c = (a + 2) % 3;
      if (sign < 0) std::swap(b, c);
      const Eigen::Vector3d n_local = sign * Eigen::Vector3d::Unit(a);
      const Eigen::Vector3d centre = n_local * h[a];
      const Eigen::Vector3d u = Eigen::Vector3d::Unit(b) * h[b];
      const Eigen::Vector3d v = Eigen::Vector3d::Unit(c) * h[c];
      emitColour(s.colour, shade(r * n_local));
      emitVertex(s.pose * (centre - u - v));
      emitVertex(s.pose * (centre + u - v));
      emitVertex(s.pose * (centre + u + v));
      emitVertex(s.pose * (centre - u + v));
    }
  }
}

/// A z-axis cylinder: a smooth-shaded side of kCylinderSegments quads and two flat caps.
void emitCylinder(const Solid& s) {
  const double rx = 0.5 * std::abs(s.size.x()), ry = 0.5 * std::abs(s.size.y());
  const double hz = 0.5 * std::abs(s.size.z());
  const Eigen::Matrix3d r = s.pose.linear();
  auto rim = [&](int i, double z) {
    const double t = 2.0 * M_PI * i / kCylinderSegments;
    return Eigen::Vector3d(rx * std::cos(t), ry * std::sin(t), z);
  };
  auto sideNormal = [&](int i) {
    const double t = 2.0 * M_PI * i / kCylinderSegments;
    // Normal of the (possibly elliptic) rim: gradient of (x / rx)² + (y / ry)².
    return (r * Eigen::Vector3d(std::cos(t) / rx, std::sin(t) / ry, 0.0)).normalized();
  };
  glBegin(GL_QUAD_STRIP);
  for (int i = 0; i <= kCylinderSegments; ++i) {
    emitColour(s.colour, shade(sideNormal(i)));
    emitVertex(s.pose * rim(i, hz));
    emitVertex(s.pose * rim(i, -hz));
  }
  glEnd();
  // Top cap counter-clockwise seen from +z, bottom cap counter-clockwise seen from -z.
  glBegin(GL_POLYGON);
  emitColour(s.colour, shade(r.col(2)));
  for (int i = 0; i < kCylinderSegments; ++i) emitVertex(s.pose * rim(i, hz));
  glEnd();
  glBegin(GL_POLYGON);
  emitColour(s.colour, shade(-r.col(2)));
  for (int i = kCylinderSegments - 1; i >= 0; --i) emitVertex(s.pose * rim(i, -hz));
  glEnd();
}

void validate(const CameraIntrinsics& k) {
  if (k.width <= 0 || k.height <= 0) {
    throw std::invalid_argument("CameraRenderer: image size must be positive, got " +
                                std::to_string(k.width) + "x" + std::to_string(k.height));
  }
  if (!(k.fx > 0.0) || !(k.fy > 0.0)) {
    throw std::invalid_argument("CameraRenderer: focal lengths fx, fy must be positive");
  }
  if (!(k.near_clip > 0.0) || !(k.far_clip > k.near_clip)) {
    throw std::invalid_argument("CameraRenderer: need 0 < near_clip < far_clip, got near " +
                                std::to_string(k.near_clip) + ", far " +
                                std::to_string(k.far_clip));
  }
}

}  // namespace

CameraIntrinsics CameraIntrinsics::fromFov(int width, int height, double horizontal_fov_rad) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = 0.5 * width / std::tan(0.5 * horizontal_fov_rad);
  k.fy = k.fx;
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

struct CameraRenderer::Impl {
  OSMesaContext context = nullptr;
  std::vector<uint8_t> buffer;  // RGBA, bottom row first (OSMesa's default Y_UP)
  GLuint scene_list = 0;        // 0 until setScene
  Colour floor = Scene{}.floor;
  Colour sky = Scene{}.sky;

  ~Impl() {
    if (context == nullptr) return;
    if (OSMesaGetCurrentContext() == context) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(context);  // frees the display list with it
  }

  void makeCurrent(const CameraIntrinsics& k) {
    if (!OSMesaMakeCurrent(context, buffer.data(), GL_UNSIGNED_BYTE, k.width, k.height)) {
      throw std::runtime_error("CameraRenderer: OSMesaMakeCurrent failed (" +
                               std::to_string(k.width) + "x" + std::to_string(k.height) + ")");
    }
  }
};

CameraRenderer::CameraRenderer(const CameraIntrinsics& intrinsics)
    : intrinsics_(intrinsics), impl_(std::make_unique<Impl>()) {
  validate(intrinsics_);
  impl_->context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (impl_->context == nullptr) {
    throw std::runtime_error(
        "CameraRenderer: OSMesaCreateContextExt(OSMESA_RGBA, depth 24) failed; is Mesa's "
        "libOSMesa (package libosmesa6) installed and working?");
  }
  impl_->buffer.assign(static_cast<size_t>(intrinsics_.width) * intrinsics_.height * 4, 0);
  impl_->makeCurrent(intrinsics_);

  glViewport(0, 0, intrinsics_.width, intrinsics_.height);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glEnable(GL_CULL_FACE);  // solids are closed and wound counter-clockwise from outside
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glDisable(GL_LIGHTING);  // shading is baked into the vertex colours
  glDisable(GL_DITHER);
  glDisable(GL_BLEND);
  glShadeModel(GL_SMOOTH);

  // Projection. Eye coordinates are GL's (x right, y up, z backward), so a camera point
  // (X, Y, Z) has eye coordinates (X, -Y, -Z) and clip w = Z. Window x of pixel column u's
  // centre is u + 0.5; window y (counted from the bottom) of image row v's centre is
  // H - v - 0.5. Requiring x_ndc = 2 x_w / W - 1 and y_ndc = 2 y_w / H - 1 for
  // u = fx X / Z + cx, v = fy Y / Z + cy gives the first two rows below; the depth rows are
  // the usual perspective ones for [near, far].
  const CameraIntrinsics& k = intrinsics_;
  const double w = k.width, h = k.height, n = k.near_clip, f = k.far_clip;
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * k.fx / w;
  p(0, 2) = 1.0 - 2.0 * (k.cx + 0.5) / w;
  p(1, 1) = 2.0 * k.fy / h;
  p(1, 2) = 2.0 * (k.cy + 0.5) / h - 1.0;
  p(2, 2) = -(f + n) / (f - n);
  p(2, 3) = -2.0 * f * n / (f - n);
  p(3, 2) = -1.0;
  glMatrixMode(GL_PROJECTION);
  glLoadMatrixd(p.data());  // Eigen's default storage is column-major, as GL wants
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
}

CameraRenderer::~CameraRenderer() = default;
CameraRenderer::CameraRenderer(CameraRenderer&&) noexcept = default;
CameraRenderer& CameraRenderer::operator=(CameraRenderer&&) noexcept = default;

void CameraRenderer::setScene(const Scene& scene) {
  if (!impl_) throw std::logic_error("CameraRenderer::setScene on a moved-from renderer");
  impl_->makeCurrent(intrinsics_);
  impl_->floor = scene.floor;
  impl_->sky = scene.sky;
  if (impl_->scene_list == 0) {
    impl_->scene_list = glGenLists(1);
    if (impl_->scene_list == 0) throw std::runtime_error("CameraRenderer: glGenLists failed");
  }
  glNewList(impl_->scene_list, GL_COMPILE);
  glBegin(GL_QUADS);
  for (const Solid& s : scene.solids) {
    if (s.shape == SolidShape::kBox) emitBox(s);
  }
  glEnd();
  for (const Solid& s : scene.solids) {
    if (s.shape == SolidShape::kCylinder) emitCylinder(s);
  }
  glEndList();
}

void CameraRenderer::render(const Eigen::Isometry3d& optical_in_world, std::vector<uint8_t>* rgb) {
  if (!impl_) throw std::logic_error("CameraRenderer::render on a moved-from renderer");
  if (rgb == nullptr) throw std::invalid_argument("CameraRenderer::render: rgb is null");
  Impl& im = *impl_;
  const CameraIntrinsics& k = intrinsics_;
  im.makeCurrent(k);

  glClearColor(im.sky.r, im.sky.g, im.sky.b, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  // View: world -> optical -> GL eye (flip y and z).
  Eigen::Matrix4d view = optical_in_world.inverse(Eigen::Isometry).matrix();
  view.row(1) *= -1.0;
  view.row(2) *= -1.0;
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixd(view.data());

  // Floor: a square ±far_clip around the camera on z = 0, counter-clockwise from above.
  const Eigen::Vector3d c = optical_in_world.translation();
  const double r = k.far_clip;
  glColor3f(im.floor.r, im.floor.g, im.floor.b);
  glBegin(GL_QUADS);
  glVertex3d(c.x() - r, c.y() - r, 0.0);
  glVertex3d(c.x() + r, c.y() - r, 0.0);
  glVertex3d(c.x() + r, c.y() + r, 0.0);
  glVertex3d(c.x() - r, c.y() + r, 0.0);
  glEnd();

  if (im.scene_list != 0) glCallList(im.scene_list);
  glFinish();  // OSMesa's buffer holds the image once rendering has finished

  // RGBA bottom row first -> RGB top row first.
  const size_t w = static_cast<size_t>(k.width), h = static_cast<size_t>(k.height);
  rgb->resize(w * h * 3);
  uint8_t* out = rgb->data();
  for (size_t row = 0; row < h; ++row) {
    const uint8_t* in = im.buffer.data() + (h - 1 - row) * w * 4;
    for (size_t col = 0; col < w; ++col, in += 4, out += 3) {
      out[0] = in[0];
      out[1] = in[1];
      out[2] = in[2];
    }
  }
}

}  // namespace whereami::sim
