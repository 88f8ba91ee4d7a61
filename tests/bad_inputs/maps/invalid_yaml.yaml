image: [room.pgm
resolution: 0.05
