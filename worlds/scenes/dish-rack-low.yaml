# The dish-rack task scene of the robot's reach: rack1 on a coffee table (0.45 m) and six dishes on the floor.
name: dish-rack-low
description: "rack1 on a coffee table and six dishes on the floor (the load_dish_rack mission's scene: on the 0.9 m counter of the dish-rack scene, the arm reaches none of the rack's slots top-down, the reach table stopping at 0.9 m)."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: table-coffee
    pose: [0.0, 1.2, 0]
  - model: rack1
    pose: [0.0, 0.0, 0]
    on: table-coffee
objects:
  - model: plate
  - model: dishware-01
  - model: dishware-02
  - model: dishware-03
  - model: dishware-04
  - model: dishware-09
scatter:
  on: floor
  rect: [[-1.4, -1.2], [1.4, 0.4]]
robot:
  pose: [-1.2, -1.2, 90]
