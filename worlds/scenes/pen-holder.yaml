# A desk with two pen holders and stick objects to put in them.
name: pen-holder
description: "A desk with two pen holders and stick objects to put in them."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: desk
    pose: [0.0, 1.39, 0]
  - model: pen-holder
    pose: [0.35, 0.1, 0]
    on: desk
  - model: pen-holder-wide
    pose: [0.5, -0.1, 0]
    on: desk
objects:
  - model: spoon
  - model: tuning_fork
  - model: candy_cane
  - model: stationery-01
  - model: stationery-02
  - model: stationery-03
scatter:
  on: desk
  rect: [[-0.58, -0.28], [0.2, 0.28]]
robot:
  pose: [-1.3, -1.0, 90]
