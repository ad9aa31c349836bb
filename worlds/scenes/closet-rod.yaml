# A closet with a hanging rod and six clothes on hangers lying on the floor.
name: closet-rod
description: "A closet with a hanging rod and six clothes on hangers lying on the floor."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: closet
    pose: [0.0, 1.44, 0]
objects:
  - model: clothes-01
  - model: clothes-02
  - model: clothes-03
  - model: clothes-04
  - model: clothes-05
  - model: clothes-06
scatter:
  on: floor
  rect: [[-1.6, -1.4], [1.6, 0.8]]
robot:
  pose: [-1.5, -1.3, 90]
