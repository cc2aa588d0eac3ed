// Odometry motion models: sample each particle's motion from the odometry increment
// (Probabilistic Robotics, table 5.6, sample_motion_model_odometry), with ROS amcl's model
// names and parameter meanings.
//
//   diff-corrected  table 5.6 as written: each noise term has *variance*
//                   alpha1 rot1^2 + alpha2 trans^2 (rotation), alpha3 trans^2 + alpha4 (rot1^2 +
//                   rot2^2) (translation), alpha1 rot2^2 + alpha2 trans^2 (second rotation).
//   diff            amcl's legacy model: the same expressions used as the *standard deviation*
//                   (amcl's bug, kept for drop-in compatibility; its alphas are much larger).
//   omni-corrected  holonomic: translation along the travel bearing with variance alpha3 t^2 +
//                   alpha4 r^2, a strafe with alpha4 r^2 + alpha5 t^2, a rotation with alpha1 r^2 +
//                   alpha2 t^2 (r the rotation, t the translation; the alphas mean what they mean
//                   for diff, as in amcl's corrected omni model).
//   omni            amcl's legacy omni: alpha1 and alpha4 swapped, and the variances used as
//                   standard deviations.
// Rotations entering a noise term use the smaller of |a| and |a - pi| so driving backwards is
// no noisier than forwards; below 1 cm of translation the first rotation is taken as zero.
#pragma once

#include <string>

#include "whereami/geometry/pose2.hpp"
#include "whereami/mcl/particle_set.hpp"
#include "whereami/mcl/random.hpp"

namespace whereami::mcl {

enum class OdomModelType { kDiff, kOmni, kDiffCorrected, kOmniCorrected };

/// Parse amcl's names ("diff", "omni", "diff-corrected", "omni-corrected"); false if unknown.
bool parseOdomModelType(const std::string& name, OdomModelType* type);
std::string toString(OdomModelType type);

struct MotionModelParams {
  OdomModelType type = OdomModelType::kDiffCorrected;
  /// Rotation noise from rotation, also known as odom_alpha1 [rad^2/rad^2].
  double alpha1 = 0.005;
  /// Rotation noise from translation, also known as odom_alpha2 [rad^2/m^2].
  double alpha2 = 0.005;
  /// Translation noise from translation, also known as odom_alpha3 [m^2/m^2].
  double alpha3 = 0.005;
  /// Translation noise from rotation, also known as odom_alpha4 [m^2/rad^2].
  double alpha4 = 0.005;
  /// Strafe noise from translation (omni models only), also known as odom_alpha5 [m^2/m^2].
  double alpha5 = 0.005;
};

/// Throws std::invalid_argument naming the offending parameter (negative or non-finite alpha).
void validate(const MotionModelParams& params);

/// The diff-drive decomposition of the increment from `from` to `to` (both odom frame).
struct OdometryIncrement {
  double rot1 = 0.0;   ///< rad, turn towards the direction of travel
  double trans = 0.0;  ///< m
  double rot2 = 0.0;   ///< rad, the remaining turn
};
OdometryIncrement decompose(const geometry::Pose2& from, const geometry::Pose2& to);

/// Move every particle by a sample of the motion from odometry pose `from` to `to`.
void sampleMotion(const MotionModelParams& params, const geometry::Pose2& from,
                  const geometry::Pose2& to, ParticleSet* particles, Rng& rng);

}  // namespace whereami::mcl
