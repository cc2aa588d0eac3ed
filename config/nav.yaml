# move_base (whereami's navigation node) parameters (private, ~). Every value here is the
# built-in default (a unit test checks both ways: every parameter of the node is here, with
# its default, and nothing else is). The paper's Table 3 values are marked (Table 3).
# Units in []. docs/nav.md explains each part.

# --- supervisor (move_base's names) -----------------------------------------------------------
controller_frequency: 10.0       # [Hz] control cycle (Table 3)
planner_frequency: 1.0           # [Hz] replanning while driving (0: only when the plan fails)
planner_patience: 5.0            # [s] without a valid plan before the recoveries start
controller_patience: 5.0         # [s] without a valid velocity command before the recoveries start
oscillation_timeout: 10.0        # [s] the robot must move oscillation_distance within this (ON; <= 0 off)
oscillation_distance: 0.2        # [m]
recovery_behavior_enabled: true  # run the recoveries (clear, rotate, back up, clear all, rotate) before aborting
clearing_rotation_allowed: true  # the recoveries may turn the robot on the spot
conservative_reset_dist: 3.0     # [m] the first clearing keeps laser marks nearer than this
backup_distance: 0.25            # [m] the back-up recovery, and the back-off after a bump
backup_speed: 0.1                # [m/s] reversing speed of the back-up
recovery_rotation_speed: 1.0     # [rad/s] the rotate recovery's turn rate
progress_reset_distance: 1.0     # [m] the remaining route must shrink by this to re-arm the recoveries
max_bumps: 5                     # contacts per goal before the goal is aborted
bump_debounce: 1.0               # [s] contacts closer together than this are one bump (a robot braking against what it hit)
localisation_timeout: 5.0        # [s] without a robot pose (tf) or laser before the goal is aborted (stopped at once)
localisation_jump_distance: 0.5  # [m] a localiser correction moving the robot's pose more than this clears the sensor marks (<= 0: off)
localisation_jump_angle: 0.5     # [rad] ... or turning it more than this
xy_goal_tolerance: 0.05          # [m] arrival: position within this (both controllers)
yaw_goal_tolerance: 0.05         # [rad] arrival: heading within this
latch_xy_goal_tolerance: true    # once the position is reached, only turn on the spot

# --- which planner and controller (launch args planner:=, controller:=) ------------------------
planner: astar                   # astar | ompl
controller: dwa                  # dwa | rpp

# --- the robot -------------------------------------------------------------------------------
footprint: ""                    # "[[x, y], ...]" [m] in base_footprint; "": from robot_description (the URDF)
robot_radius: 0.0                # [m] > 0: a round robot of this radius instead
footprint_padding: 0.01          # [m] added around the footprint (costmap_2d's)
max_vel_x: 0.6                   # [m/s] forward speed limit (both controllers)
min_vel_x: 0.0                   # [m/s] slowest forward speed (negative: may reverse)
max_vel_theta: 1.5               # [rad/s] turn rate limit
min_in_place_vel_theta: 0.3      # [rad/s] slowest useful turn on the spot
acc_lim_x: 1.0                   # [m/s^2] linear acceleration limit
acc_lim_theta: 3.0               # [rad/s^2] angular acceleration limit

# --- sensors ---------------------------------------------------------------------------------
scan_topic: scan                 # sensor_msgs/LaserScan marking and clearing the obstacle layers
expected_scan_rate: 2.0          # [Hz] slower than this and the robot stops: the laser is silent (0: off)
contacts_topic: contacts         # whereami/Contacts, the bumper ("": none)

# --- global planner: A* (global_planner's names) ----------------------------------------------
GlobalPlanner:
  neutral_cost: 50.0             # cost of a step through a free cell
  cost_factor: 3.0               # weight of the cell's costmap cost
  lethal_cost: 253               # cells of this cost or more are not entered
  default_tolerance: 0.2         # [m] a goal in an obstacle may move this far to a free cell
  allow_unknown: false           # plan through unknown space
  smooth: true                   # shortcut the grid path (never costlier, footprint kept clear)
  narrow_penalty: 1000.0         # extra cost of a cell where the robot's sides would touch an obstacle

# --- local controller: DWA (dwa_local_planner's names) -----------------------------------------
DWAPlannerROS:
  sim_time: 1.5                  # [s] rollout horizon
  sim_granularity: 0.025         # [m] between footprint checks along a rollout
  angular_sim_granularity: 0.1   # [rad] the same for turning
  vx_samples: 8                  # linear velocity samples
  vth_samples: 21                # angular velocity samples
  path_distance_bias: 32.0       # weight of staying on the plan
  goal_distance_bias: 24.0       # weight of getting to the local goal
  occdist_scale: 0.02            # weight of the highest cost under the footprint
  forward_point_distance: 0.325  # [m] the point ahead scored for alignment with the plan
  twirling_scale: 0.0            # weight of turning
  rotate_to_heading_angle: 0.8   # [rad] turn on the spot first when the plan leaves further off
  lookahead: 0.6                 # [m] along the plan, the point that heading is taken to

# --- costmaps (costmap_2d's names) --------------------------------------------------------------
global_costmap:
  global_frame: map              # the costmap's frame
  robot_base_frame: base_footprint
  update_frequency: 20.0         # [Hz] (Table 3)
  publish_frequency: 20.0        # [Hz] (Table 3; after the first grid, changes only, on costmap_updates)
  transform_tolerance: 0.2       # [s] older tf is stale: the robot stops (Table 3)
  rolling_window: false          # the map's size, fixed
  width: 0.0                     # [m] (rolling windows only)
  height: 0.0                    # [m] (rolling windows only)
  resolution: 0.05               # [m] (rolling windows only; otherwise the map's)
  static_map: true               # a static layer from the map
  track_unknown_space: true      # unknown map cells stay unknown (not free)
  obstacle_layer: true           # the laser marks and clears
  bumper_layer: true             # what the robot touched
  inflation_radius: 0.3          # [m] (Table 3)
  cost_scaling_factor: 10.0      # [1/m] exponential decay of the inflated cost
  obstacle_range: 8.0            # [m] beams ending nearer mark an obstacle (Table 3)
  raytrace_range: 10.0           # [m] cells a beam passed through up to this are cleared (Table 3)
  bumper:
    keep_time: 60.0              # [s] a touched obstacle stays lethal
    mark_width: 0.6              # [m] width of the strip marked along the touched edge
    mark_depth: 0.15             # [m] how far beyond the edge it reaches

local_costmap:
  global_frame: odom
  robot_base_frame: base_footprint
  update_frequency: 20.0         # [Hz] (Table 3)
  publish_frequency: 20.0        # [Hz] (Table 3)
  transform_tolerance: 0.2       # [s] (Table 3)
  rolling_window: true           # centred on the robot
  width: 5.0                     # [m]
  height: 5.0                    # [m]
  resolution: 0.05               # [m]
  static_map: false              # laser and bumper only: what is really there around the robot, wherever the localiser puts it
  track_unknown_space: false     # beyond the map reads free here
  obstacle_layer: true
  bumper_layer: true
  inflation_radius: 0.3          # [m] (Table 3)
  cost_scaling_factor: 10.0      # [1/m]
  obstacle_range: 8.0            # [m] (Table 3)
  raytrace_range: 10.0           # [m] (Table 3)
  bumper:
    keep_time: 60.0              # [s]
    mark_width: 0.6              # [m]
    mark_depth: 0.15             # [m]

# --- global planner: OMPL (planner: ompl; default_tolerance and allow_unknown: GlobalPlanner's) -
OMPL:
  planner: rrtstar               # rrtstar | informed_rrtstar | prmstar
  state_space: se2               # se2 (turns on the spot) | dubins | reeds_shepp
  turning_radius: 0.5            # [m] dubins and reeds_shepp only
  time_budget: 0.5               # [s] wall time of one plan
  simplify: true                 # OMPL's path simplification within the budget
  interpolation: 0.0             # [m] spacing of the returned poses (<= 0: the costmap's resolution)
  seed: 1                        # OMPL's process-wide seed (0: the clock)

# --- local controller: regulated pure pursuit (controller: rpp; Nav2's names; limits: the top level's)
RegulatedPurePursuit:
  desired_linear_vel: 0.4        # [m/s] cruising speed (capped at max_vel_x)
  lookahead_dist: 0.6            # [m] carrot distance when not velocity-scaled
  use_velocity_scaled_lookahead_dist: true  # lookahead = |v| lookahead_time, clamped
  lookahead_time: 1.5            # [s]
  min_lookahead_dist: 0.3        # [m]
  max_lookahead_dist: 0.9        # [m]
  use_rotate_to_heading: true    # turn on the spot when the carrot is far off
  rotate_to_heading_min_angle: 0.785  # [rad]
  use_regulated_linear_velocity_scaling: true  # slow down on tight curvature
  regulated_linear_scaling_min_radius: 0.9     # [m]
  use_cost_regulated_linear_velocity_scaling: true  # slow down near obstacles
  cost_scaling_dist: 0.3         # [m]
  cost_scaling_gain: 1.0         # speed scale gain d / cost_scaling_dist
  regulated_linear_scaling_min_speed: 0.05     # [m/s]
  approach_velocity_scaling_dist: 0.6          # [m] of plan left where the approach slows
  min_approach_linear_velocity: 0.05           # [m/s]
  use_collision_detection: true  # forward-simulate the command on the local costmap
  max_allowed_time_to_collision_up_to_carrot: 1.0  # [s]
