# A fridge with its door open and ten food items and bottles.
name: fridge
description: "A fridge with its door open and ten food items and bottles."
room:
  size: [4.0, 3.5]
  wall_height: 2.5
areas:
  - model: fridge
    pose: [0.0, 1.41, 0]
objects:
  - model: food-01
  - model: food-02
  - model: food-03
  - model: food-04
  - model: food-05
  - model: food-06
  - model: big_bottle-01
  - model: big_bottle-02
  - model: small_bottle-01
  - model: small_bottle-02
scatter:
  on: floor
  rect: [[-1.6, -1.3], [1.6, 0.0]]
robot:
  pose: [1.4, 0.6, 180]
