#include "whereami/ekf/ekf_params.hpp"

#include <cmath>
#include <stdexcept>

namespace whereami::ekf {

void validate(const EkfNodeParams& p) {
  validate(p.localiser);
  if (p.localiser.filter.motion.type != mcl::OdomModelType::kDiffCorrected) {
    throw std::invalid_argument("the EKF linearises the diff-corrected odometry model only");
  }
  if (p.global_frame_id.empty() || p.odom_frame_id.empty() || p.base_frame_id.empty()) {
    throw std::invalid_argument("global_frame_id, odom_frame_id and base_frame_id must be set");
  }
  if (!(p.transform_tolerance >= 0.0) || !std::isfinite(p.transform_tolerance)) {
    throw std::invalid_argument("transform_tolerance must be finite and >= 0");
  }
  for (double v : {p.initial_pose_x, p.initial_pose_y, p.initial_pose_a, p.laser_min_range,
                   p.laser_max_range}) {
    if (!std::isfinite(v)) {
      throw std::invalid_argument("initial_pose_* and laser_*_range must be finite");
    }
  }
  if (p.laser_min_range > 0.0 && p.laser_max_range > 0.0 &&
      !(p.laser_min_range < p.laser_max_range)) {
    throw std::invalid_argument("laser_min_range must be below laser_max_range");
  }
  if (!(p.initial_cov_xx > 0.0 && p.initial_cov_yy > 0.0 && p.initial_cov_aa > 0.0)) {
    throw std::invalid_argument("initial_cov_xx, initial_cov_yy and initial_cov_aa must be > 0");
  }
}

std::vector<ParamRef> paramTable(EkfNodeParams* p) {
  EkfLocaliserParams& l = p->localiser;
  return {
      {"global_frame_id", &p->global_frame_id},
      {"odom_frame_id", &p->odom_frame_id},
      {"base_frame_id", &p->base_frame_id},
      {"publish_tf", &p->publish_tf},
      {"transform_tolerance", &p->transform_tolerance},
      {"use_map_topic", &p->use_map_topic},
      {"first_map_only", &p->first_map_only},
      {"world", &p->world},
      {"laser_min_range", &p->laser_min_range},
      {"laser_max_range", &p->laser_max_range},
      {"initial_pose_x", &p->initial_pose_x},
      {"initial_pose_y", &p->initial_pose_y},
      {"initial_pose_a", &p->initial_pose_a},
      {"initial_pose_world", &p->initial_pose_world},
      {"initial_cov_xx", &p->initial_cov_xx},
      {"initial_cov_yy", &p->initial_cov_yy},
      {"initial_cov_aa", &p->initial_cov_aa},
      {"use_laser", &l.use_laser},
      {"use_landmarks", &l.use_landmarks},
      {"laser_update_interval", &l.laser_update_interval},
      {"landmark_range_stddev", &l.landmark_range_stddev},
      {"landmark_range_tolerance", &l.landmark_range_tolerance},
      {"odom_alpha1", &l.filter.motion.alpha1},
      {"odom_alpha2", &l.filter.motion.alpha2},
      {"odom_alpha3", &l.filter.motion.alpha3},
      {"odom_alpha4", &l.filter.motion.alpha4},
      {"position_noise_density", &l.filter.position_noise_density},
      {"yaw_noise_density", &l.filter.yaw_noise_density},
      {"pose_gate_probability", &l.filter.pose_gate_probability},
      {"landmark_gate_probability", &l.filter.landmark_gate_probability},
      {"min_landmark_distance", &l.filter.min_landmark_distance},
      {"scan_coarse_score_sigma", &l.match_map.coarse_score_sigma},
      {"scan_pyramid_levels", &l.match_map.pyramid_levels},
      {"scan_max_points", &l.matcher.max_points},
      {"scan_min_points", &l.matcher.min_points},
      {"scan_coarse_max_points", &l.matcher.coarse_max_points},
      {"scan_coarse_search", &l.matcher.coarse_search},
      {"scan_search_window_xy", &l.matcher.search_window_xy},
      {"scan_search_window_yaw", &l.matcher.search_window_yaw},
      {"scan_coarse_angular_step", &l.matcher.coarse_angular_step},
      {"scan_coarse_min_score", &l.matcher.coarse_min_score},
      {"scan_huber_delta", &l.matcher.huber_delta},
      {"scan_outlier_distance", &l.matcher.outlier_distance},
      {"scan_inlier_distance", &l.matcher.inlier_distance},
      {"scan_min_inlier_fraction", &l.matcher.min_inlier_fraction},
      {"scan_max_iterations", &l.matcher.max_iterations},
      {"scan_convergence_xy", &l.matcher.convergence_xy},
      {"scan_convergence_yaw", &l.matcher.convergence_yaw},
      {"scan_max_offset_xy", &l.matcher.max_offset_xy},
      {"scan_max_offset_yaw", &l.matcher.max_offset_yaw},
      {"scan_covariance_scale", &l.matcher.covariance_scale},
      {"scan_min_residual_stddev", &l.matcher.min_residual_stddev},
      {"scan_min_stddev_xy", &l.matcher.min_stddev_xy},
      {"scan_min_stddev_yaw", &l.matcher.min_stddev_yaw},
      {"scan_max_constrained_stddev", &l.matcher.max_constrained_stddev},
      {"scan_unconstrained_stddev", &l.matcher.unconstrained_stddev},
      {"scan_max_unconstrained_directions", &l.matcher.max_unconstrained_directions},
      {"landmark_hue_tolerance_deg", &l.detector.hue_tolerance_deg},
      {"landmark_saturation_min", &l.detector.saturation_min},
      {"landmark_value_min", &l.detector.value_min},
      {"landmark_opening_kernel_px", &l.detector.opening_kernel_px},
      {"landmark_min_area_px", &l.detector.min_area_px},
      {"landmark_min_aspect", &l.detector.min_aspect},
      {"landmark_min_fill", &l.detector.min_fill},
      {"landmark_ambiguous_area_ratio", &l.detector.ambiguous_area_ratio},
      {"landmark_border_margin_px", &l.detector.border_margin_px},
      {"landmark_edge_stddev_px", &l.detector.edge_stddev_px},
      {"landmark_bearing_stddev_min", &l.detector.bearing_stddev_min},
      {"health_max_consecutive_rejections", &l.health.max_consecutive_rejections},
      {"health_window_duration", &l.health.window_duration},
      {"health_min_window_measurements", &l.health.min_window_measurements},
      {"health_max_rejected_fraction", &l.health.max_rejected_fraction},
      {"health_window_probability", &l.health.window_probability},
      {"health_window_nis_tolerance", &l.health.window_nis_tolerance},
      {"health_max_time_without_acceptance", &l.health.max_time_without_acceptance},
      {"health_recovery_accepted", &l.health.recovery_accepted},
  };
}

}  // namespace whereami::ekf
