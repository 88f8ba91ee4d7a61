image: room.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 2
occupied_thresh: 0.65
free_thresh: 0.196
