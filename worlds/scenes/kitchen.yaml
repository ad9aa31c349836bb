# A kitchen: counter with a dish rack, stemware holder and utensil organizer, a sink, a cabinet, a fridge and a dining table with the dirty dishes on it.
name: kitchen
description: "A kitchen: counter with a dish rack, stemware holder and utensil organizer, a sink, a cabinet, a fridge and a dining table with the dirty dishes on it."
room:
  size: [6.0, 5.0]
  wall_height: 2.5
areas:
  - model: fridge
    pose: [-2.6, 2.17, 0]
  - model: counter
    pose: [-1.2, 2.19, 0]
  - model: rack2
    pose: [0.55, 0.0, 0]
    on: counter
  - model: stemware-holder
    pose: [0.0, 0.05, 0]
    on: counter
  - model: utensil-organizer
    pose: [-0.55, 0.0, 0]
    on: counter
  - model: sink-kitchen
    pose: [0.3, 2.19, 0]
  - model: cabinet-kitchen
    pose: [1.3, 2.27, 0]
  - model: table-dining
    pose: [0.0, -0.5, 0]
objects:
  - model: dishware-01
  - model: dishware-02
  - model: dishware-03
  - model: dishware-05
  - model: dishware-06
  - model: dishware-08
  - model: mug-01
  - model: mug-02
  - model: mug-03
  - model: martini_glass-01
  - model: martini_glass-02
  - model: utensil-01
  - model: utensil-02
  - model: utensil-03
  - model: utensil-04
  - model: utensil-05
  - model: utensil-06
scatter:
  on: table-dining
  rect: [[-0.76, -0.42], [0.76, 0.42]]
robot:
  pose: [-2.0, -1.5, 0]
