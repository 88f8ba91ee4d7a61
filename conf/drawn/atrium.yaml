# A round atrium drawn by hand: a curved inner wall with openings, planters and benches around
# a large open floor, corner offices with angled walls.
name: atrium
resolution: 0.05
size: [16.4, 16.4]
outline: [[0.2, 0.2], [16.2, 0.2], [16.2, 16.2], [0.2, 16.2]]
outline_thickness: 0.25
arcs:                                    # x, y, radius, from, to (deg), thickness
  - [8.2, 8.2, 5.0, 20.0, 70.0, 0.15]
  - [8.2, 8.2, 5.0, 110.0, 160.0, 0.15]
  - [8.2, 8.2, 5.0, 200.0, 250.0, 0.15]
  - [8.2, 8.2, 5.0, 290.0, 340.0, 0.15]
walls:
  - {points: [[0.2, 3.2], [1.4, 3.2]], thickness: 0.12}           # corner offices, a door
  - {points: [[2.4, 3.2], [3.2, 2.4], [3.2, 0.2]], thickness: 0.12}  # (1 m) in each
  - {points: [[16.2, 13.2], [15.0, 13.2]], thickness: 0.12}
  - {points: [[14.0, 13.2], [13.2, 14.0], [13.2, 16.2]], thickness: 0.12}
circles:
  - [8.2, 8.2, 0.8]                      # fountain
  - [5.4, 10.6, 0.3]
  - [11.0, 5.8, 0.3]
  - [2.0, 14.0, 0.4]
  - [14.4, 2.0, 0.4]
boxes:
  - [8.2, 5.6, 1.6, 0.5, 0.0]            # benches round the fountain
  - [8.2, 10.8, 1.6, 0.5, 0.0]
  - [5.6, 8.2, 0.5, 1.6, 0.0]
  - [1.4, 8.2, 0.6, 2.0, 0.0]            # wall cabinet
  - [12.8, 11.6, 1.0, 0.6, -35.0]        # kiosk
