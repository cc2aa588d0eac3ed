# The navigation trials' world (test/ros/nav_trials.test): data/nav_room plus solids that
# are NOT on the map: a box across the straight route from the spawn to the east end, and a
# closed pen (inside 0.9 x 0.9 m) the robot is put in to be boxed in. Format:
# docs/world_format.md.
map: nav_room.yaml
spawn: [1.0, 1.5, 0.0]
solids:
  - {name: unmapped_box, box: [0.4, 1.6, 0.5], at: [4.0, 1.5, 0.0]}
  - {name: pen_north, box: [1.1, 0.1, 0.5], at: [2.0, 5.0, 0.0]}
  - {name: pen_south, box: [1.1, 0.1, 0.5], at: [2.0, 4.0, 0.0]}
  - {name: pen_west,  box: [0.1, 1.1, 0.5], at: [1.5, 4.5, 0.0]}
  - {name: pen_east,  box: [0.1, 1.1, 0.5], at: [2.5, 4.5, 0.0]}
