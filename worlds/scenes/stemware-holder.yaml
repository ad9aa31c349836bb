# A stemware holder on a counter with four martini glasses and two handled cups.
name: stemware-holder
description: "A stemware holder on a counter with four martini glasses and two handled cups."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: counter
    pose: [0.0, 1.44, 0]
  - model: stemware-holder
    pose: [0.3, 0.0, 0]
    on: counter
objects:
  - model: martini_glass-01
  - model: martini_glass-02
  - model: martini_glass-03
  - model: martini_glass-04
  - model: mug-01
  - model: mug-02
scatter:
  on: counter
  rect: [[-0.85, -0.26], [0.0, 0.26]]
robot:
  pose: [-1.2, -1.0, 90]
