# A small warehouse drawn by hand: rows of shelving with aisles a little wider than the car's
# turning needs, a cross aisle, pallets left at angles in the open loading area.
name: warehouse
resolution: 0.05
size: [20.4, 12.4]
outline: [[0.2, 0.2], [20.2, 0.2], [20.2, 12.2], [0.2, 12.2]]
outline_thickness: 0.3
boxes:                                   # shelving: x, y, width, depth, angle
  - [4.0, 2.0, 6.0, 0.8, 0.0]
  - [4.0, 4.4, 6.0, 0.8, 0.0]
  - [4.0, 6.8, 6.0, 0.8, 0.0]
  - [4.0, 9.2, 6.0, 0.8, 0.0]
  - [11.6, 2.0, 6.0, 0.8, 0.0]
  - [11.6, 4.4, 6.0, 0.8, 0.0]
  - [11.6, 6.8, 6.0, 0.8, 0.0]
  - [11.6, 9.2, 6.0, 0.8, 0.0]
  - [17.4, 3.0, 1.2, 1.0, 20.0]          # pallets in the loading area
  - [18.6, 6.0, 1.2, 1.0, -12.0]
  - [17.2, 9.4, 1.2, 1.0, 35.0]
  - [19.4, 11.2, 1.0, 0.8, 0.0]
circles:
  - [7.8, 11.4, 0.25]                    # a bin
