# A dish rack (rack1) on a kitchen counter and six plates to load (the single-area dish-rack scene).
name: dish-rack
description: "A dish rack (rack1) on a kitchen counter and six plates to load (the single-area dish-rack scene)."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: counter
    pose: [0.0, 1.44, 0]
  - model: rack1
    pose: [0.5, 0.0, 0]
    on: counter
objects:
  - model: plate
  - model: dishware-01
  - model: dishware-02
  - model: dishware-03
  - model: dishware-04
  - model: dishware-09
scatter:
  on: floor
  rect: [[-1.4, -1.2], [1.4, 0.6]]
robot:
  pose: [-1.2, -1.2, 90]
