# An L-shaped clinic wing drawn by hand: thin plaster walls, a long corridor with small rooms on
# both sides, each reached through a narrow door, and a waiting area at the corner.
name: clinic
resolution: 0.05
size: [20.4, 14.4]
outline: [[0.2, 0.2], [20.2, 0.2], [20.2, 6.2], [8.2, 6.2], [8.2, 14.2], [0.2, 14.2]]
outline_thickness: 0.2
walls:                                   # corridor y 2.6 ... 4.2 along x; x 3.4 ... 5.0 up y
  - {points: [[5.0, 2.6], [6.0, 2.6]], thickness: 0.08}
  - {points: [[6.9, 2.6], [9.0, 2.6]], thickness: 0.08}
  - {points: [[9.9, 2.6], [13.0, 2.6]], thickness: 0.08}
  - {points: [[13.9, 2.6], [17.0, 2.6]], thickness: 0.08}
  - {points: [[17.9, 2.6], [20.2, 2.6]], thickness: 0.08}
  - {points: [[9.0, 0.2], [9.0, 2.6]], thickness: 0.08}
  - {points: [[13.0, 0.2], [13.0, 2.6]], thickness: 0.08}
  - {points: [[17.0, 0.2], [17.0, 2.6]], thickness: 0.08}
  - {points: [[8.2, 4.2], [10.0, 4.2]], thickness: 0.08}
  - {points: [[10.9, 4.2], [14.0, 4.2]], thickness: 0.08}
  - {points: [[14.9, 4.2], [20.2, 4.2]], thickness: 0.08}
  - {points: [[14.0, 4.2], [14.0, 6.2]], thickness: 0.08}
  - {points: [[3.4, 6.0], [3.4, 7.0]], thickness: 0.08}
  - {points: [[3.4, 7.9], [3.4, 10.0]], thickness: 0.08}
  - {points: [[3.4, 10.9], [3.4, 14.2]], thickness: 0.08}
  - {points: [[0.2, 10.0], [3.4, 10.0]], thickness: 0.08}
  - {points: [[5.0, 6.2], [5.0, 8.5]], thickness: 0.08}
  - {points: [[5.0, 9.4], [5.0, 14.2]], thickness: 0.08}
  - {points: [[5.0, 11.0], [7.2, 11.0]], thickness: 0.08}
boxes:
  - [1.6, 1.4, 1.8, 0.6, 0.0]      # reception desk
  - [11.0, 1.0, 1.8, 0.7, 0.0]     # treatment couch
  - [15.0, 1.2, 0.9, 0.9, 20.0]    # cabinet
  - [17.2, 5.2, 1.6, 0.6, 0.0]     # bench
  - [6.6, 13.0, 1.8, 0.7, 90.0]    # bed
  - [1.6, 12.6, 1.2, 0.6, -30.0]   # desk
circles:
  - [2.6, 4.8, 0.3]                # waiting-area plant
  - [1.0, 7.5, 0.25]
