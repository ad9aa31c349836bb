# The fast variant of tidy-small for the default test run: the same room, a mug and a book on the floor near the robot.
name: tidy-mini
description: "tidy-small's room (a table and a low bookshelf) with two objects on the floor near the robot: a mug and a book (the default end-to-end test; `make tidy` runs tidy-small)."
room:
  size: [4.0, 4.0]
  wall_height: 2.5
areas:
  - model: table-small
    pose: [-0.7, 1.1, 0]
  - model: bookshelf-low
    pose: [0.9, 1.78, 0]
objects:
  - model: mug-01
  - model: book-01
scatter:
  on: floor
  rect: [[-0.6, -0.4], [0.8, 0.3]]
robot:
  pose: [0.0, -1.3, 90]
