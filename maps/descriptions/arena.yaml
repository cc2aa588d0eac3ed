# The arena: an analogue of the paper's simple environment (its Figure 5) - a walled
# 12 m x 9 m area with internal barriers that split it into bays, a crate and a pillar.
# The map frame's origin is the arena's centre; the paper's robots spawn near there.
title: arena (paper Figure 5 analogue)
resolution: 0.05
extent: [-6.5, -5.0, 6.5, 5.0]
fill: unknown
wall: 0.15
paint:
  - free: [-6.0, -4.5, 6.0, 4.5]
  # outer walls
  - walls: [[-6.0, -4.5], [6.0, -4.5], [6.0, 4.5], [-6.0, 4.5], [-6.0, -4.5]]
  # internal barriers
  - wall: [-3.0, -4.5, -3.0, 0.0]      # from the south wall, west bay
  - wall: [-3.0, 2.2, -1.5, 2.2]       # short barrier north-west
  - wall: [0.5, 4.5, 0.5, 1.0]         # from the north wall, centre
  - wall: [0.5, -1.5, 3.5, -1.5]       # free-standing east-west barrier
  - wall: [3.5, -1.5, 3.5, -3.0]       # ... turning south (an L)
  - wall: [3.5, 2.0, 6.0, 2.0]         # from the east wall
  # furniture
  - box: [-5.2, 2.6, -4.2, 3.6]        # crate in the north-west corner
  - circle: [2.6, 2.9, 0.3]            # pillar
  - box: [4.6, -3.8, 5.3, -3.1]        # small crate in the south-east bay
  - box: [-1.4, -3.6, -0.8, -2.4]      # cabinet in the south bay
