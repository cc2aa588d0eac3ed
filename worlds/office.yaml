# The office world: maps/office (walls extruded 1 m tall) and nothing else, the robot in the
# east-west corridor. Used by the MCL rostests in a building-sized map. Format:
# docs/world_format.md.
map: ../maps/office.yaml
wall_height: 1.0
wall_colour: [0.86, 0.84, 0.78]
spawn: [3.0, 10.75, 0.0]        # x, y, yaw: the west end of the main corridor
solids: []
