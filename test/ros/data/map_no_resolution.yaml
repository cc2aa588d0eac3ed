# A map_server YAML without 'resolution' (test_world.py): given as the world, the world node
# must name the file and the field in one line and exit 1.
image: tiny.pgm
origin: [1.0, -2.0, 0.5]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
