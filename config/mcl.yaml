# MCL node parameters (private, ~), ROS amcl's names and meanings; units in [].
# Every value here is the built-in default (cfg/MCL.cfg holds the same; test/lint checks it).
# All but the last block can be changed at run time: rosrun rqt_reconfigure rqt_reconfigure.
# Why these values: docs/mcl.md ("Measured defaults").

# --- filter ---
min_particles: 500            # fewest particles KLD sampling may keep
max_particles: 5000           # most particles KLD sampling may keep (and for an initial pose)
global_particles: 20000       # particles spread over the free cells by global_localization (0: max_particles)
kld_err: 0.01                 # KLD sampling: bound on the KL divergence to the true posterior
kld_z: 0.99                   # KLD sampling: probability 1-delta of that bound, in (0, 1) (>= 1: the quantile z itself)
kld_bin_x: 0.5                # [m] histogram bin size of KLD sampling and clustering
kld_bin_y: 0.5                # [m]
kld_bin_yaw: 0.1745329        # [rad] (10 degrees)
update_min_d: 0.1             # [m] travel before a filter update
update_min_a: 0.2             # [rad] rotation before a filter update
resample_interval: 1          # filter updates per resampling
selective_resampling: false   # resample only when the effective sample size is below N/2
recovery_alpha_slow: 0.01     # long-term average rate of the scan agreement (0: no recovery)
recovery_alpha_fast: 0.1      # short-term average rate; random particles are injected while fast < slow
recovery_candidates: 30       # each random particle drawn from this many uniform candidates weighed by the scan (1: plain uniform)
recovery_reset_threshold: 0.15  # ... but only while 1 - w_fast / w_slow is at least this (plain uniform below)
converged_min_weight: 0.75    # converged: the best cluster holds at least this weight ...
converged_max_xy_stddev: 0.2  # [m] ... its position std dev (largest axis) is at most this ...
converged_max_yaw_stddev: 0.15  # [rad] ... and its yaw std dev at most this

# --- transform ---
tf_broadcast: true            # publish map->odom (false when another localiser owns it)
transform_tolerance: 0.1      # [s] map->odom is stamped this far after the scan it comes from
save_pose_rate: 0.5           # [Hz] rate of storing the estimate in ~initial_pose_* / ~initial_cov_* (<= 0: never)
odom_frame_id: odom
base_frame_id: base_footprint
global_frame_id: map

# --- laser model ---
laser_model_type: likelihood_field_prob  # beam | likelihood_field | likelihood_field_prob
laser_min_range: -1.0         # [m] readings below are ignored (-1: the scan's range_min)
laser_max_range: -1.0         # [m] readings at or beyond are max readings (-1: the scan's range_max)
laser_max_beams: 60           # beams used per scan (evenly spread, amcl's step)
laser_z_hit: 0.95             # weight of the Gaussian hit term
laser_z_short: 0.1            # weight of the short-reading term (beam model)
laser_z_max: 0.05             # weight of the max-reading term (beam model)
laser_z_rand: 0.05            # weight of the uniform random term
laser_sigma_hit: 0.2          # [m] std dev of the hit term
laser_lambda_short: 0.1       # [1/m] exponential rate of short readings (beam model)
laser_likelihood_max_dist: 2.0  # [m] cap of the distance field (likelihood-field models)
laser_independent_beams: 10.0 # likelihood_field_prob: the scan weighs as this many independent beams (<= 0: all, amcl)
do_beamskip: true             # likelihood_field_prob: leave out beams most particles cannot explain (when converged)
beam_skip_distance: 0.25      # [m] a beam ending this close to an obstacle agrees with the particle (amcl: 0.5; 0.25 = laser_sigma_hit + a cell skips a post 0.3 m off a wall, docs/mcl.md)
beam_skip_threshold: 0.3      # share of the particles' weight a beam must agree with to be kept
beam_skip_error_threshold: 0.9  # if this fraction of beams would be skipped, keep them all

# --- odometry model ---
odom_model_type: diff-corrected  # diff | omni | diff-corrected | omni-corrected
odom_alpha1: 0.005            # rotation noise from rotation [rad^2/rad^2]
odom_alpha2: 0.005            # rotation noise from translation [rad^2/m^2]
odom_alpha3: 0.005            # translation noise from translation [m^2/m^2]
odom_alpha4: 0.005            # translation noise from rotation [m^2/rad^2]
odom_alpha5: 0.005            # strafe noise from translation, omni models [m^2/m^2]

# --- read once at start (not reconfigurable) ---
initial_pose_x: 0.0           # [m] initial pose (map frame); overwritten at save_pose_rate
initial_pose_y: 0.0           # [m]
initial_pose_a: 0.0           # [rad]
initial_cov_xx: 0.25          # [m^2] initial covariance (amcl's defaults)
initial_cov_yy: 0.25          # [m^2]
initial_cov_aa: 0.06853892    # [rad^2] ((pi/12)^2)
use_map_topic: true           # subscribe to map (true) or call the static_map service once (false, amcl's default)
first_map_only: false         # ignore maps after the first
seed: 1                       # random seed: the same seed and inputs give the same particles
threads: 1                    # threads scoring the particles (1-64); results are the same bits for any count
