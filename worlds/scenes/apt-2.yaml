# Apartment 2 (8 areas, 50 objects): a living room and bedroom with a dining table, a couch, a wide bookshelf, a china cabinet, a dresser with its drawer open, a garment rack, a recycle bin and a rug.
name: apt-2
description: "Apartment 2 (8 areas, 50 objects): a living room and bedroom with a dining table, a couch, a wide bookshelf, a china cabinet, a dresser with its drawer open, a garment rack, a recycle bin and a rug."
room:
  size: [7.0, 6.0]
  wall_height: 2.5
areas:
  - model: bookshelf-wide
    pose: [-2.6, 2.82, 0]
  - model: cabinet-china
    pose: [-1.4, 2.79, 0]
  - model: drawer-dresser
    pose: [0.0, 2.77, 0]
  - model: clothes-rack
    pose: [1.5, 2.74, 0]
  - model: recycle-bin
    pose: [3.2, 2.84, 0]
  - model: table-dining
    pose: [-2.4, -0.5, 0]
  - model: couch-2seat
    pose: [1.5, -2.57, 180]
  - model: floor-rug
    pose: [2.4, 0.5, 0]
objects:
  - model: book-04
  - model: book-05
  - model: book-06
  - model: book-07
  - model: book-08
  - model: box-01
  - model: box-02
  - model: box-03
  - model: box-04
  - model: clothes-01
  - model: clothes-02
  - model: clothes-03
  - model: clothes-04
  - model: clothes-05
  - model: clothes-06
  - model: hat_glove-01
  - model: hat_glove-02
  - model: hat_glove-03
  - model: hat_glove-04
  - model: shoe-01
  - model: shoe-02
  - model: shoe-03
  - model: shoe-04
  - model: shoe-05
  - model: shoe-06
  - model: toy-01
  - model: toy-02
  - model: toy-03
  - model: toy-04
  - model: toy-05
  - model: toy-06
  - model: dishware-01
  - model: dishware-02
  - model: dishware-03
  - model: dishware-04
  - model: dishware-05
  - model: dishware-06
  - model: martini_glass-03
  - model: martini_glass-04
  - model: martini_glass-05
  - model: mug-05
  - model: mug-06
  - model: misc_household-01
  - model: misc_household-02
  - model: misc_household-03
  - model: misc_household-04
  - model: big_bottle-03
  - model: big_bottle-04
  - model: food-01
  - model: food-02
scatter:
  on: floor
  rect: [[-1.3, -1.9], [1.4, 2.0]]
robot:
  pose: [-2.6, -2.3, 90]
