# A tall bookshelf and eight books.
name: bookshelf
description: "A tall bookshelf and eight books."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: bookshelf-tall
    pose: [0.0, 1.59, 0]
objects:
  - model: book-01
  - model: book-02
  - model: book-03
  - model: book-04
  - model: book-05
  - model: book-06
  - model: book-07
  - model: book-08
scatter:
  on: floor
  rect: [[-1.4, -1.2], [1.4, 0.8]]
robot:
  pose: [-1.4, -1.35, 90]
