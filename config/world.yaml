# world node parameters (private, ~). Every value here is the built-in default except
# odom/slip_stddev (built in: 0, perfect odometry; shipped: 0.01); units in [].
# Loaded by launch/robot.launch.xml; override with rosparam or the launch args.

seed: 1                   # random seed of every noise stream; same seed + same commands = same run
real_time_factor: 1.0     # 1 = real time, k = k times faster, 0 = as fast as the machine allows
physics_rate: 500.0       # [Hz] physics steps per simulated second
clock_rate: 200.0         # [Hz] at least this many /clock messages per simulated second (also one
                          #      before every other message, so none is published ahead of its stamp's clock)
odom_rate: 50.0           # [Hz] odom, tf odom->base_footprint, joint_states, ground_truth
cmd_timeout: 0.5          # [s] the wheels stop when no cmd_vel came for this long (<= 0: never)
max_wheel_accel: 10.0     # [rad/s^2] wheel angular acceleration limit (the URDF's torque limit also bounds it)
odom_frame: odom
map_frame: map            # frame of ground_truth (the world file's map frame)
publish_truth_tf: false   # true: publish map->odom from ground truth (a perfect localiser; off by default)
render_unsubscribed: false  # true: cast the laser and render the camera even with no subscriber

# Laser (defaults: the paper's Hokuyo-like 180 degree scanner, reduced to 360 beams)
laser:
  beams: 360
  angle_min: -1.5707963   # [rad]
  angle_max: 1.5707963    # [rad]
  range_min: 0.10         # [m]
  range_max: 30.0         # [m]
  rate: 10.0              # [Hz]
  noise_stddev: 0.01      # [m] Gaussian range noise
  # dropout_probability, no_return_probability, spurious_probability: not set here, so a world
  # file's `laser:` block sets them (docs/world_format.md); built in: 0
  max_range_as_inf: true  # no return reads +inf (REP 117); false: range_max

# Wheel odometry errors (0 = perfect odometry)
odom:
  left_radius_error: 0.0    # relative error of the left wheel radius the odometry assumes
  right_radius_error: 0.0   # same, right wheel
  separation_error: 0.0     # relative error of the wheel separation the odometry assumes
  slip_stddev: 0.01         # [rad^0.5] random slip: variance slip_stddev^2 per radian of wheel rotation
  # slip_burst_rate, slip_burst_duration, slip_burst_gain: not set here, so a world file's
  # `odometry:` block sets them (docs/world_format.md); built in: no bursts

# Camera (OSMesa offscreen rendering; rendered only while someone subscribes, as is the laser,
# unless render_unsubscribed is true: the benchmark's "every sensor at its rate")
camera:
  enabled: true
  width: 320                # [px]
  height: 240               # [px]
  hfov: 1.047               # [rad] horizontal field of view
  rate: 10.0                # [Hz]
