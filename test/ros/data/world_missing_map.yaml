# A world file whose map does not exist (test_world.py): the world node must name the missing
# map file in one line and exit 1.
map: no_such_map.yaml
wall_height: 1.0
