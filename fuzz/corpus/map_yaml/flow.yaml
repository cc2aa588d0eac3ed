{image: tiny.pgm, resolution: 0.05, origin: [1, 2, 3], negate: 0, occupied_thresh: 0.9, free_thresh: 0.1}
