# Office 3 (5 areas, 29 objects): two tables, two couches and the floor (a rug).
name: office-3
description: "Office 3 (5 areas, 29 objects): two tables, two couches and the floor (a rug)."
room:
  size: [6.0, 5.0]
  wall_height: 2.5
areas:
  - model: table-office
    pose: [-1.5, 2.0, 0]
  - model: table-coffee
    pose: [1.6, -0.3, 0]
  - model: couch-3seat
    pose: [1.6, -2.05, 180]
  - model: armchair
    pose: [2.55, 1.6, -90]
  - model: floor-rug
    pose: [-2.0, -1.7, 0]
objects:
  - model: book-01
  - model: book-02
  - model: book-03
  - model: book-04
  - model: book-05
  - model: book-06
  - model: stationery-01
  - model: stationery-02
  - model: stationery-03
  - model: computer_accessory-01
  - model: computer_accessory-02
  - model: computer_accessory-03
  - model: computer_accessory-04
  - model: computer_accessory-05
  - model: mug-01
  - model: mug-02
  - model: mug-03
  - model: toy-01
  - model: toy-02
  - model: toy-03
  - model: shoe-01
  - model: shoe-02
  - model: box-01
  - model: box-02
  - model: box-03
  - model: food-01
  - model: food-02
  - model: small_bottle-01
  - model: small_bottle-02
scatter:
  on: floor
  rect: [[-1.8, -0.9], [0.6, 1.3]]
robot:
  pose: [-2.4, 0.4, 0]
