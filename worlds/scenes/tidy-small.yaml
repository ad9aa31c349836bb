# The default scene of `make tidy`: a small room with a table and a low bookshelf, three objects on the floor.
name: tidy-small
description: "A small room with a table and a low bookshelf; a mug, a book and a small bottle on the floor (the default of `polar tidy`)."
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
  - model: small_bottle-01
scatter:
  on: floor
  rect: [[-0.9, -0.5], [0.9, 0.3]]
robot:
  pose: [0.0, -1.3, 90]
