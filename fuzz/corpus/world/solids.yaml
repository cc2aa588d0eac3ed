map: tiny.yaml
wall_height: 1.0
wall_colour: [0.8, 0.8, 0.8]
spawn: [1.0, 0.5, 0.0]
solids:
  - {name: post, cylinder: [0.12, 1.0], at: [0.5, 0.5], colour: [0.9, 0.1, 0.1], landmark: true}
  - {name: bench, box: [0.8, 0.4, 0.25], at: [1.0, 1.0, 0.3]}
