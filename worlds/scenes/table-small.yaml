# A small table and seventeen books, dishes and boxes to put on it (stacking needed).
name: table-small
description: "A small table and seventeen books, dishes and boxes to put on it (stacking needed)."
room:
  size: [4.0, 4.0]
  wall_height: 2.5
areas:
  - model: table-small
    pose: [0.0, 1.2, 0]
objects:
  - model: book-01
  - model: book-02
  - model: book-03
  - model: book-04
  - model: book-05
  - model: book-06
  - model: dishware-01
  - model: dishware-02
  - model: dishware-03
  - model: dishware-04
  - model: dishware-05
  - model: dishware-06
  - model: box-01
  - model: box-02
  - model: box-03
  - model: box-04
  - model: box-05
scatter:
  on: floor
  rect: [[-1.7, -1.7], [1.7, 0.6]]
robot:
  pose: [1.5, 1.3, 180]
