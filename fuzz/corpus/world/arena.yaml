# The arena world: maps/arena (walls extruded 1 m tall) plus solids that are NOT on the map,
# so a localiser meets them as unmapped obstacles. Format: docs/world_format.md.
map: tiny.yaml
wall_height: 1.0
wall_colour: [0.86, 0.84, 0.78]
spawn: [0.0, 0.0, 0.0]          # x, y, yaw in the map frame (the paper's robots start at the origin)
solids:
  # Coloured posts for the camera (the EKF's landmarks), one in each corner and two inside.
  - {name: landmark_red,     cylinder: [0.12, 1.0], at: [-5.6,  4.1], colour: [0.90, 0.10, 0.10], landmark: true}
  - {name: landmark_green,   cylinder: [0.12, 1.0], at: [ 5.6,  4.1], colour: [0.10, 0.75, 0.15], landmark: true}
  - {name: landmark_blue,    cylinder: [0.12, 1.0], at: [ 5.6, -4.1], colour: [0.10, 0.25, 0.90], landmark: true}
  - {name: landmark_yellow,  cylinder: [0.12, 1.0], at: [-5.6, -4.1], colour: [0.95, 0.85, 0.10], landmark: true}
  - {name: landmark_magenta, cylinder: [0.12, 1.0], at: [-2.5,  4.1], colour: [0.85, 0.15, 0.80], landmark: true}
  - {name: landmark_cyan,    cylinder: [0.12, 1.0], at: [ 2.0, -4.1], colour: [0.10, 0.80, 0.85], landmark: true}
  # A low obstacle, 0.25 m tall: the benchmark robot's laser (0.17 m) sees it, the
  # alternative's (0.32 m) scans over it - an "invisible barrier" for that robot.
  - {name: low_bench, box: [0.8, 0.4, 0.25], at: [-1.6, 1.3, 0.0], colour: [0.55, 0.35, 0.20]}
  # An unmapped crate in the east bay.
  - {name: crate, box: [0.6, 0.4, 0.5], at: [4.9, 0.2, 0.3], colour: [0.70, 0.55, 0.30]}
