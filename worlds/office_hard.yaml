# The office made harder than the map says, as real buildings are (docs/world_format.md):
# people walking loops through the corridors and a room, furniture that is not on the map,
# laser beams lost on glass and black surfaces or returned short by dust and passers-by, and
# bursts of wheel slip that no odometry covariance accounts for. The map the localisers get is
# the plain office's (maps/office.yaml). Used by the hard-world rostests (test/ros/hard.test).
map: ../maps/office.yaml
wall_height: 1.0
wall_colour: [0.86, 0.84, 0.78]
spawn: [3.0, 10.75, 0.0]        # x, y, yaw: the west end of the main corridor
laser:
  dropout_probability: 0.02     # NaN: the scanner's own errors
  no_return_probability: 0.03   # +inf: glass, black surfaces
  spurious_probability: 0.01    # short returns: dust, a hand, a reflection
odometry:
  slip_burst_rate: 0.05         # 1/s of driving: a burst every 20 s on average
  slip_burst_duration: 0.5      # s
  slip_burst_gain: 0.15         # one wheel reads 15 % more than it turned
solids:
  # People (0.25 m radius, 1.7 m tall) walking loops at 0.6-1.3 m/s: two in the main corridor,
  # in lanes 0.75 m either side of its centre line, one in the south corridor, one in the
  # open-plan room. They wait when the robot is in their way.
  - {name: person_corridor_south, cylinder: [0.25, 1.7], path: [[4.0, 10.0], [27.0, 10.0]], speed: 1.0, colour: [0.20, 0.30, 0.60]}
  - {name: person_corridor_north, cylinder: [0.25, 1.7], path: [[26.0, 11.5], [5.0, 11.5]], speed: 1.3, colour: [0.60, 0.25, 0.20]}
  - {name: person_south_wing,     cylinder: [0.25, 1.7], path: [[14.6, 1.0], [14.6, 9.0]], speed: 0.8, colour: [0.25, 0.55, 0.30]}
  - {name: person_open_plan,      cylinder: [0.25, 1.7], path: [[12.5, 13.2], [19.4, 13.2], [19.4, 20.6], [16.3, 20.9], [12.5, 20.9]], speed: 0.6, colour: [0.55, 0.45, 0.20]}
  # Furniture moved in since the map was made.
  - {name: trolley,      box: [0.9, 0.5, 0.9], at: [30.8, 10.1, 0.0], colour: [0.50, 0.50, 0.55]}
  - {name: cabinet,      box: [1.2, 0.4, 1.2], at: [9.0, 13.6, 0.0], colour: [0.45, 0.35, 0.25]}
  - {name: crates,       box: [0.8, 0.8, 0.6], at: [15.4, 0.5, 0.0], colour: [0.70, 0.55, 0.30]}
  - {name: plant,        cylinder: [0.3, 1.2], at: [26.5, 14.0], colour: [0.20, 0.50, 0.20]}
