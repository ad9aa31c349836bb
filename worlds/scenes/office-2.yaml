# Office 2 (4 areas, 29 objects): an office table, a low cabinet, a two-seat couch and a rug on the floor.
name: office-2
description: "Office 2 (4 areas, 29 objects): an office table, a low cabinet, a two-seat couch and a rug on the floor."
room:
  size: [5.0, 4.5]
  wall_height: 2.5
areas:
  - model: table-office
    pose: [-1.0, 1.8, 0]
  - model: cabinet-low
    pose: [1.3, 2.04, 0]
  - model: couch-2seat
    pose: [-1.4, -1.8, 180]
  - model: floor-rug
    pose: [1.5, -1.4, 0]
objects:
  - model: book-01
  - model: book-02
  - model: book-03
  - model: book-04
  - model: book-05
  - model: stationery-01
  - model: stationery-02
  - model: stationery-03
  - model: stationery-04
  - model: computer_accessory-01
  - model: computer_accessory-02
  - model: computer_accessory-03
  - model: computer_accessory-04
  - model: computer_accessory-05
  - model: mug-01
  - model: mug-02
  - model: mug-03
  - model: box-01
  - model: box-02
  - model: box-03
  - model: toy-01
  - model: toy-02
  - model: toy-03
  - model: shoe-01
  - model: shoe-02
  - model: small_bottle-01
  - model: small_bottle-02
  - model: misc_household-01
  - model: misc_household-02
scatter:
  on: floor
  rect: [[-1.3, -1.0], [0.6, 1.2]]
robot:
  pose: [1.8, 0.3, 180]
