# The three dish racks (rack1, rack2, rack3) side by side on a counter and six plates (the paper's raw-cloud dish-rack scene).
name: dish-racks
description: "The three dish racks (rack1, rack2, rack3) side by side on a counter and six plates (the paper's raw-cloud dish-rack scene)."
room:
  size: [4.5, 3.5]
  wall_height: 2.5
areas:
  - model: counter
    pose: [0.0, 1.44, 0]
  - model: rack1
    pose: [-0.6, 0.0, 0]
    on: counter
  - model: rack2
    pose: [-0.05, 0.0, 0]
    on: counter
  - model: rack3
    pose: [0.55, 0.0, 0]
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
  pose: [-1.6, -1.3, 90]
