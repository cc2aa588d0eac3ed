# A 3 x 2 hand-made map for the map_server rostest (expected grid spelled out in the test).
image: tiny.pgm
resolution: 0.1
origin: [1.0, -2.0, 0.5]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
