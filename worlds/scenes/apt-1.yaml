# Apartment 1 (13 areas, 51 objects): a kitchen wall (fridge, counter with a dish rack and a utensil organizer, sink, drawer, cabinet), a dining table, a couch, a bookshelf, a closet, a coat rack and a shoe mat.
name: apt-1
description: "Apartment 1 (13 areas, 51 objects): a kitchen wall (fridge, counter with a dish rack and a utensil organizer, sink, drawer, cabinet), a dining table, a couch, a bookshelf, a closet, a coat rack and a shoe mat."
room:
  size: [8.0, 6.0]
  wall_height: 2.5
areas:
  - model: fridge
    pose: [-3.6, 2.67, 0]
  - model: counter
    pose: [-2.2, 2.69, 0]
  - model: rack1
    pose: [0.4, 0.0, 0]
    on: counter
  - model: utensil-organizer
    pose: [-0.45, 0.0, 0]
    on: counter
  - model: sink-kitchen
    pose: [-0.75, 2.69, 0]
  - model: drawer-kitchen
    pose: [0.1, 2.71, 0]
  - model: cabinet-kitchen
    pose: [0.85, 2.77, 0]
  - model: bookshelf-tall
    pose: [2.0, 2.84, 0]
  - model: closet
    pose: [3.4, 2.69, 0]
  - model: table-dining
    pose: [-2.6, -0.5, 0]
  - model: hook-coat
    pose: [3.75, 0.5, -90]
  - model: couch-3seat
    pose: [1.5, -2.55, 180]
  - model: floor-mat
    pose: [3.3, -1.0, 0]
objects:
  - model: dishware-01
  - model: dishware-02
  - model: dishware-03
  - model: dishware-04
  - model: dishware-05
  - model: dishware-06
  - model: dishware-07
  - model: dishware-08
  - model: dishware-09
  - model: dishware-10
  - model: mug-01
  - model: mug-02
  - model: mug-03
  - model: mug-04
  - model: martini_glass-01
  - model: martini_glass-02
  - model: utensil-01
  - model: utensil-02
  - model: utensil-03
  - model: utensil-04
  - model: utensil-05
  - model: utensil-06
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
  - model: small_bottle-03
  - model: clothes-01
  - model: clothes-02
  - model: clothes-03
  - model: clothes-04
  - model: clothes-05
  - model: clothes-06
  - model: hat_glove-01
  - model: hat_glove-02
  - model: hat_glove-03
  - model: shoe-01
  - model: shoe-02
  - model: shoe-03
  - model: shoe-04
  - model: book-01
  - model: book-02
  - model: book-03
  - model: toy-01
  - model: toy-02
scatter:
  on: floor
  rect: [[-1.5, -1.9], [2.6, 1.8]]
robot:
  pose: [-3.0, -2.2, 0]
