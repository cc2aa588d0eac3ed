#include "whereami/mcl/motion_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace whereami::mcl {

using geometry::normalizeAngle;
using geometry::Pose2;

bool parseOdomModelType(const std::string& name, OdomModelType* type) {
  if (name == "diff")
    *type = OdomModelType::kDiff;
  else if (name == "omni")
    *type = OdomModelType::kOmni;
  else if (name == "diff-corrected")
    *type = OdomModelType::kDiffCorrected;
  else if (name == "omni-corrected")
    *type = OdomModelType::kOmniCorrected;
  else
    return false;
  return true;
}

std::string toString(OdomModelType type) {
  switch (type) {
    case OdomModelType::kDiff:
      return "diff";
    case OdomModelType::kOmni:
      return "omni";
    case OdomModelType::kDiffCorrected:
      return "diff-corrected";
    case OdomModelType::kOmniCorrected:
      return "omni-corrected";
  }
  return "?";
}

void validate(const MotionModelParams& p) {
  const double alphas[] = {p.alpha1, p.alpha2, p.alpha3, p.alpha4, p.alpha5};
  for (int i = 0; i < 5; ++i) {
    if (!(alphas[i] >= 0.0) || !std::isfinite(alphas[i])) {
      throw std::invalid_argument("odom_alpha" + std::to_string(i + 1) +
                                  " must be a finite number >= 0");
    }
  }
}

OdometryIncrement decompose(const Pose2& from, const Pose2& to) {
  OdometryIncrement inc;
  const double dx = to.x - from.x, dy = to.y - from.y;
  inc.trans = std::hypot(dx, dy);
  // Below a centimetre the direction of travel is noise: treat the motion as a turn.
  inc.rot1 = inc.trans < 0.01 ? 0.0 : normalizeAngle(std::atan2(dy, dx) - from.yaw);
  inc.rot2 = normalizeAngle(to.yaw - from.yaw - inc.rot1);
  return inc;
}

namespace {

// A rotation's size for the noise terms: driving backwards (rot1 near pi) is no noisier
// than driving forwards.
double rotationForNoise(double a) {
  return std::min(std::fabs(normalizeAngle(a)), std::fabs(normalizeAngle(a - M_PI)));
}

void sampleDiff(const MotionModelParams& p, bool corrected, const Pose2& from, const Pose2& to,
                ParticleSet* set, Rng& rng) {
  const OdometryIncrement inc = decompose(from, to);
  const double r1 = rotationForNoise(inc.rot1), r2 = rotationForNoise(inc.rot2);
  const double t = inc.trans;
  double sd_rot1 = p.alpha1 * r1 * r1 + p.alpha2 * t * t;
  double sd_trans = p.alpha3 * t * t + p.alpha4 * (r1 * r1 + r2 * r2);
  double sd_rot2 = p.alpha1 * r2 * r2 + p.alpha2 * t * t;
  if (corrected) {  // the expressions are variances
    sd_rot1 = std::sqrt(sd_rot1);
    sd_trans = std::sqrt(sd_trans);
    sd_rot2 = std::sqrt(sd_rot2);
  }
  const std::size_t n = set->size();
  for (std::size_t i = 0; i < n; ++i) {
    const double rot1 = inc.rot1 - gaussian(rng, sd_rot1);
    const double trans = inc.trans - gaussian(rng, sd_trans);
    const double rot2 = inc.rot2 - gaussian(rng, sd_rot2);
    const double heading = set->yaw[i] + rot1;
    set->x[i] += trans * std::cos(heading);
    set->y[i] += trans * std::sin(heading);
    set->yaw[i] = normalizeAngle(heading + rot2);
  }
}

void sampleOmni(const MotionModelParams& p, bool corrected, const Pose2& from, const Pose2& to,
                ParticleSet* set, Rng& rng) {
  const double dx = to.x - from.x, dy = to.y - from.y;
  const double t = std::hypot(dx, dy);
  const double rot = normalizeAngle(to.yaw - from.yaw);
  double sd_trans, sd_rot, sd_strafe;
  if (corrected) {
    // Variances, with the alphas meaning what they mean for the diff models (amcl's
    // corrected omni model; the legacy one swaps alpha1 and alpha4).
    sd_trans = std::sqrt(p.alpha3 * t * t + p.alpha4 * rot * rot);
    sd_rot = std::sqrt(p.alpha1 * rot * rot + p.alpha2 * t * t);
    sd_strafe = std::sqrt(p.alpha4 * rot * rot + p.alpha5 * t * t);
  } else {
    sd_trans = p.alpha3 * t * t + p.alpha1 * rot * rot;
    sd_rot = p.alpha4 * rot * rot + p.alpha2 * t * t;
    sd_strafe = p.alpha1 * rot * rot + p.alpha5 * t * t;
  }
  // Direction of travel relative to the robot's heading at the start.
  const double bearing = t > 0.0 ? normalizeAngle(std::atan2(dy, dx) - from.yaw) : 0.0;
  const std::size_t n = set->size();
  for (std::size_t i = 0; i < n; ++i) {
    const double b = set->yaw[i] + bearing;
    const double c = std::cos(b), s = std::sin(b);
    const double trans = t + gaussian(rng, sd_trans);
    const double strafe = gaussian(rng, sd_strafe);
    set->x[i] += trans * c - strafe * s;
    set->y[i] += trans * s + strafe * c;
    set->yaw[i] = normalizeAngle(set->yaw[i] + rot + gaussian(rng, sd_rot));
  }
}

}  // namespace

void sampleMotion(const MotionModelParams& params, const Pose2& from, const Pose2& to,
                  ParticleSet* particles, Rng& rng) {
  switch (params.type) {
    case OdomModelType::kDiff:
      sampleDiff(params, false, from, to, particles, rng);
      break;
    case OdomModelType::kDiffCorrected:
      sampleDiff(params, true, from, to, particles, rng);
      break;
    case OdomModelType::kOmni:
      sampleOmni(params, false, from, to, particles, rng);
      break;
    case OdomModelType::kOmniCorrected:
      sampleOmni(params, true, from, to, particles, rng);
      break;
  }
}

}  // namespace whereami::mcl
