# EKF node parameters (private, ~); units in []. Every value here is the built-in default
# (a unit test checks the names and values against the node's parameter table, and a lint
# test that every line is commented). Read once at start; docs/ekf.md explains each group.

# --- frames and outputs ---
global_frame_id: map          # frame of the map and of the estimate
odom_frame_id: odom           # frame of the wheel odometry
base_frame_id: base_footprint # the robot's base frame
publish_tf: true              # publish map->odom (false when another localiser owns it, e.g. beside the MCL)
transform_tolerance: 0.1      # [s] map->odom is stamped this far after the odometry it comes from
use_map_topic: true           # subscribe to map (false: call the static_map service)
first_map_only: false         # ignore maps after the first
world: ""                     # world file listing the camera landmarks (solids with landmark: true); "": none

# --- initial pose (map frame), used when the first map arrives; initialpose overrides ---
initial_pose_x: 0.0           # [m]
initial_pose_y: 0.0           # [m]
initial_pose_a: 0.0           # [rad]
initial_pose_world: ""        # world file whose spawn pose is the initial pose instead of the three above; "": none
initial_cov_xx: 0.25          # [m^2] (amcl's default)
initial_cov_yy: 0.25          # [m^2]
initial_cov_aa: 0.06853892    # [rad^2] ((pi/12)^2)

# --- measurements used ---
use_laser: true               # correct with the laser scan registered against the map
use_landmarks: true           # correct with the camera's landmarks (range from the laser, else bearing only)
laser_update_interval: 0.0    # [s] least time between two scan registrations (0: every scan)
laser_min_range: -1.0         # [m] beams nearer are dropped (<= 0: the scan's range_min)
laser_max_range: -1.0         # [m] beams at or beyond are dropped (<= 0: the scan's range_max)

# --- prediction: odometry noise (the MCL's diff-corrected model, variances) ---
odom_alpha1: 0.005            # rotation noise from rotation [rad^2/rad^2]
odom_alpha2: 0.005            # rotation noise from translation [rad^2/m^2]
odom_alpha3: 0.005            # translation noise from translation [m^2/m^2]
odom_alpha4: 0.005            # translation noise from rotation [m^2/rad^2]
position_noise_density: 0.0001  # [m^2/s] position noise added per second, so the covariance cannot collapse
yaw_noise_density: 0.0001     # [rad^2/s] yaw noise added per second

# --- gating ---
pose_gate_probability: 0.999  # share of consistent scan registrations the Mahalanobis gate keeps (chi-square, 3 dof; 1: no gate)
landmark_gate_probability: 0.999  # the same for landmarks (2 dof range-bearing, 1 dof bearing only)
min_landmark_distance: 0.1    # [m] landmarks predicted nearer the camera are not used

# --- scan-to-map registration (docs/ekf.md, "Registration") ---
scan_coarse_score_sigma: 0.05 # [m] width of the coarse search's score kernel around obstacle surfaces
scan_pyramid_levels: 6        # levels of the coarse search's branch-and-bound pyramid
scan_max_points: 180          # points used per scan, evenly subsampled
scan_min_points: 20           # fewer valid points and the registration fails
scan_coarse_max_points: 90    # points the coarse search scores
scan_coarse_search: true      # search a window around the prediction first (false: Levenberg-Marquardt from the prediction)
scan_search_window_xy: 0.5    # [m] half-width of the coarse search in x and y
scan_search_window_yaw: 0.35  # [rad] half-width of the coarse search in yaw
scan_coarse_angular_step: 0.0 # [rad] coarse yaw step (0: one cell of arc at the points' 75th-percentile range)
scan_coarse_min_score: 0.3    # share of the best possible coarse score below which there is no fit
scan_huber_delta: 0.03        # [m] residuals up to this weigh fully (Huber loss)
scan_outlier_distance: 0.15   # [m] residuals beyond are left out (truncated loss)
scan_inlier_distance: 0.05    # [m] a point this near a surface, seen from its free side, is an inlier
scan_min_inlier_fraction: 0.7 # share of the points that must be inliers (bounds the clutter tolerated)
scan_max_iterations: 30       # Levenberg-Marquardt steps
scan_convergence_xy: 0.0001   # [m] converged when a step is smaller than this ...
scan_convergence_yaw: 0.00001 # [rad] ... and than this in yaw
scan_max_offset_xy: 0.75      # [m] a result farther from the prediction fails
scan_max_offset_yaw: 0.5      # [rad] ... or turned more than this
scan_covariance_scale: 2.0    # inflation of the Gauss-Newton covariance (neighbouring beams are not independent)
scan_min_residual_stddev: 0.005  # [m] floor of the residual standard deviation
scan_min_stddev_xy: 0.001     # [m] added in quadrature to x and y
scan_min_stddev_yaw: 0.001    # [rad] added in quadrature to yaw
scan_max_constrained_stddev: 0.25  # [m] a direction less certain than this is unconstrained (the prediction is kept along it)
scan_unconstrained_stddev: 10.0    # [m] standard deviation reported along an unconstrained direction
scan_max_unconstrained_directions: 1  # unconstrained directions tolerated (1: a featureless corridor is accepted)

# --- camera landmarks (docs/ekf.md, "Landmarks") ---
landmark_range_stddev: 0.05   # [m] standard deviation of a landmark's range from the laser
landmark_range_tolerance: 1.6 # laser range used only within this factor of the distance the post's width implies
landmark_hue_tolerance_deg: 10.0  # [deg] half-width of each landmark's hue window
landmark_saturation_min: 0.6  # pixels less saturated (0..1) are never a landmark
landmark_value_min: 0.2       # pixels darker (0..1) are never a landmark
landmark_opening_kernel_px: 3 # [px] morphological opening against specks (1: off; odd)
landmark_min_area_px: 20      # [px] smaller blobs are ignored
landmark_min_aspect: 1.0      # height / width below which a blob is not a standing post
landmark_min_fill: 0.6        # blob area / bounding-box area below which a blob is not a post
landmark_ambiguous_area_ratio: 0.3  # a second blob this large (share of the largest) makes the landmark ambiguous
landmark_border_margin_px: 1  # [px] blobs reaching this near the left/right border are rejected (cut off)
landmark_edge_stddev_px: 0.5  # [px] standard deviation of each silhouette edge's column
landmark_bearing_stddev_min: 0.0035  # [rad] floor of the bearing's standard deviation

# --- tracking / lost (docs/ekf.md, "Status") ---
health_max_consecutive_rejections: 20  # gated or failed measurements in a row that mean lost
health_window_duration: 2.0   # [s] window of the NIS and rejection tests
health_min_window_measurements: 10  # fewest measurements in the window for it to judge
health_max_rejected_fraction: 0.5  # lost when more of the window's measurements were rejected
health_window_probability: 0.99999  # lost when the window's summed NIS is above this chi-square quantile ...
health_window_nis_tolerance: 2.0  # ... times this (covers a measurement covariance somewhat too tight)
health_max_time_without_acceptance: 10.0  # [s] lost after this long without an accepted measurement (0: off)
health_recovery_accepted: 10  # accepted measurements in a row that end a lost spell
