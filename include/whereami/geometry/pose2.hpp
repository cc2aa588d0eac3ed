// A planar pose (x, y, yaw) and the few operations on SE(2) the core needs.
// Conventions: REP 103 (metres, radians, counter-clockwise positive yaw);
// a pose named `a_in_b` maps coordinates of frame a into frame b.
#pragma once

#include <cmath>

namespace whereami::geometry {

/// Wrap an angle to (-pi, pi].
inline double normalizeAngle(double a) {
  const double s = a + M_PI;
  // Already in range (nearly always): fmod(s, 2 pi) is s itself, so skipping it gives the
  // same bits, at a fraction of fmod's cost.
  if (s > 0.0 && s < 2.0 * M_PI) return s - M_PI;
  a = std::fmod(s, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

/// sin a and cos a in one call (glibc's sincos: the same bits as sin and cos, at the cost of
/// about one of them). The compiler fuses the two calls itself only where it can prove nothing
/// between them matters.
inline void sinCos(double a, double* s, double* c) {
#if defined(__GLIBC__)
  ::sincos(a, s, c);
#else
  *s = std::sin(a);
  *c = std::cos(a);
#endif
}

struct Pose2 {
  double x = 0.0;    ///< m
  double y = 0.0;    ///< m
  double yaw = 0.0;  ///< rad

  /// This pose composed with `other` (this ⊕ other): `other` expressed in this pose's frame.
  Pose2 compose(const Pose2& other) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * other.x - s * other.y, y + s * other.x + c * other.y,
            normalizeAngle(yaw + other.yaw)};
  }

  Pose2 inverse() const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {-c * x - s * y, s * x - c * y, normalizeAngle(-yaw)};
  }

  /// Transform a point given in this pose's frame into the parent frame.
  void transformPoint(double px, double py, double* out_x, double* out_y) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    *out_x = x + c * px - s * py;
    *out_y = y + s * px + c * py;
  }
};

}  // namespace whereami::geometry
