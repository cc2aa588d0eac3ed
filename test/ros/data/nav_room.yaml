# The navigation trials' map (test/ros/nav_trials.test): an 8 x 6 m walled room and, in its
# north-east corner, a closed room (free inside, no door) that no robot can reach.
image: nav_room.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
