# An open-plan loft drawn by hand: thick brick outer walls, a grid of round pillars, furniture at
# odd angles, one diagonal partition and a kitchen island (neural_rmp/sim/maps/drawn.py).
name: loft
resolution: 0.05
size: [16.4, 12.4]
outline: [[0.2, 0.2], [16.2, 0.2], [16.2, 12.2], [0.2, 12.2]]
outline_thickness: 0.35
walls:
  - {points: [[10.0, 0.2], [12.6, 3.6]], thickness: 0.12}       # diagonal partition
  - {points: [[4.0, 12.2], [4.0, 9.6]], thickness: 0.2}          # a stub wall
circles:                                                          # pillars, 4 m apart
  - [4.0, 4.0, 0.22]
  - [8.0, 4.0, 0.22]
  - [12.0, 8.0, 0.22]
  - [8.0, 8.0, 0.22]
  - [4.0, 7.0, 0.22]
  - [14.6, 10.8, 0.35]                                            # a plant
boxes:                                                            # x, y, width, depth, angle
  - [2.2, 2.0, 2.0, 0.9, 25.0]     # sofa
  - [6.0, 10.4, 1.6, 0.8, -15.0]   # table
  - [10.5, 6.0, 2.4, 1.0, 0.0]     # kitchen island
  - [13.6, 5.8, 1.2, 0.6, 40.0]    # armchair
  - [6.2, 1.6, 0.5, 0.5, 10.0]     # side table
  - [14.8, 1.2, 1.4, 0.6, 90.0]    # shelf behind the partition
