# The office: 32 m x 22 m, an east-west corridor with rooms to the north, a north-south
# corridor leading south to four more rooms. Rooms differ in size, door placement and
# furniture, so no two places look alike to a laser (the map is not periodic).
# The map frame's origin is the building's south-west inner corner.
title: office (32 m x 22 m, corridors, doors, furnished rooms)
resolution: 0.05
extent: [-0.5, -0.5, 32.5, 22.5]
fill: unknown
wall: 0.15
paint:
  - free: [0.0, 0.0, 32.0, 22.0]
  - walls: [[0.0, 0.0], [32.0, 0.0], [32.0, 22.0], [0.0, 22.0], [0.0, 0.0]]

  # ---- corridors: east-west at y 9.5..12.0, north-south at x 14..16 (south wing) ----
  - wall: [0.0, 12.0, 32.0, 12.0]
  - wall: [0.0, 9.5, 14.0, 9.5]
  - wall: [16.0, 9.5, 32.0, 9.5]
  - wall: [14.0, 0.0, 14.0, 9.5]
  - wall: [16.0, 0.0, 16.0, 9.5]

  # ---- north rooms: partitions at x = 7, 12, 20, 25 ----
  - wall: [7.0, 12.0, 7.0, 22.0]
  - wall: [12.0, 12.0, 12.0, 22.0]
  - wall: [20.0, 12.0, 20.0, 22.0]
  - wall: [25.0, 12.0, 25.0, 22.0]
  - door: [1.2, 12.0, 2.3, 12.0]        # A: conference room, door near its west end
  - door: [9.6, 12.0, 10.6, 12.0]       # B: two-desk office
  - door: [12.8, 12.0, 14.4, 12.0]      # C: open plan, double door
  - door: [18.1, 12.0, 19.1, 12.0]      # C: second door
  - door: [23.0, 12.0, 24.0, 12.0]      # D: kitchen
  - door: [28.7, 12.0, 29.7, 12.0]      # E: storage
  - door: [7.0, 19.2, 7.0, 20.2]        # A <-> B connecting door

  # A: conference room (0..7 x 12..22): long table, chairs, screen on the west wall
  - box: [2.0, 15.8, 5.2, 17.4]
  - circle: [2.5, 15.2, 0.22]
  - circle: [3.6, 15.2, 0.22]
  - circle: [4.7, 15.2, 0.22]
  - circle: [2.5, 18.0, 0.22]
  - circle: [4.1, 18.0, 0.22]
  - box: [0.0, 15.0, 0.25, 18.5]

  # B: office (7..12 x 12..22): two desks at different walls, a bookcase
  - box: [10.6, 19.5, 12.0, 21.2]
  - box: [7.0, 14.0, 8.6, 14.8]
  - box: [8.9, 21.5, 11.2, 22.0]

  # C: open plan (12..20 x 12..22): three desk islands of different shapes, a plant
  - box: [13.3, 14.2, 15.9, 15.6]
  - box: [16.8, 16.4, 18.2, 19.4]
  - walls: [[13.2, 18.5], [15.5, 18.5], [15.5, 20.4]]
    thick: 0.7
  - circle: [19.3, 21.3, 0.35]

  # D: kitchen (20..25 x 12..22): counter along the north wall, round table, fridge
  - box: [20.0, 21.3, 24.0, 22.0]
  - circle: [22.4, 16.8, 0.6]
  - box: [24.2, 17.5, 25.0, 18.4]

  # E: storage (25..32 x 12..22): rows of shelving of unequal length
  - box: [26.0, 20.0, 31.0, 20.5]
  - box: [26.0, 17.6, 30.0, 18.1]
  - box: [27.5, 15.2, 32.0, 15.7]
  - box: [26.0, 13.0, 27.0, 14.0]

  # ---- corridor furniture: a bench and a water cooler, off centre ----
  - box: [5.0, 11.6, 6.6, 12.0]
  - box: [26.5, 9.5, 26.9, 9.9]

  # ---- south rooms: partitions at x = 6 (west) and 24 (east) ----
  - wall: [6.0, 0.0, 6.0, 9.5]
  - wall: [24.0, 0.0, 24.0, 9.5]
  - door: [14.0, 9.5, 16.0, 9.5]        # corridor junction (fully open)
  - door: [4.6, 9.5, 5.6, 9.5]          # F: lab, from the main corridor
  - door: [14.0, 5.3, 14.0, 6.3]        # G: lecture room, from the north-south corridor
  - door: [16.0, 2.0, 16.0, 3.0]        # H: office, from the north-south corridor
  - door: [27.2, 9.5, 28.4, 9.5]        # I: lobby, from the main corridor
  - door: [6.0, 1.0, 6.0, 2.0]          # F <-> G

  # F: lab (0..6 x 0..9.5): benches along two walls, an island bench
  - box: [0.0, 0.0, 0.8, 6.0]
  - box: [1.0, 8.7, 3.6, 9.5]
  - box: [2.6, 3.0, 4.2, 5.6]

  # G: lecture room (6..14 x 0..9.5): rows of seats, a lectern
  - box: [7.5, 1.5, 12.5, 2.0]
  - box: [7.5, 3.2, 12.5, 3.7]
  - box: [8.5, 4.9, 12.5, 5.4]
  - box: [7.0, 7.8, 7.8, 8.4]

  # H: office (16..24 x 0..9.5): L-shaped desk, cabinet, round meeting table
  - walls: [[19.0, 8.5], [22.8, 8.5], [22.8, 6.2]]
    thick: 0.8
  - box: [23.4, 0.0, 24.0, 1.8]
  - circle: [18.6, 3.8, 0.7]

  # I: lobby (24..32 x 0..9.5): two pillars, a curved reception desk, sofas
  - circle: [26.5, 4.0, 0.3]
  - circle: [29.5, 6.5, 0.3]
  - walls: [[28.0, 2.6], [29.0, 3.2], [30.2, 3.2], [31.0, 2.6]]
    thick: 0.5
  - box: [24.0, 7.8, 25.0, 9.5]
  - box: [31.2, 4.2, 32.0, 6.0]
