image: tiny.pgm
resolution: 0.5
origin: [-10.5, 3.25, 1.2]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
