# Office 1 of the paper's end-to-end test (7 areas, 29 objects): a desk with a pen holder, a small table, a tall bookshelf, a desk drawer, a whiteboard and a recycle bin.
name: office-1
description: "Office 1 of the paper's end-to-end test (7 areas, 29 objects): a desk with a pen holder, a small table, a tall bookshelf, a desk drawer, a whiteboard and a recycle bin."
room:
  size: [6.0, 5.0]
  wall_height: 2.5
areas:
  - model: table-office
    id: desk
    pose: [-1.2, 2.1, 0]
  - model: pen-holder
    pose: [0.5, 0.15, 0]
    on: desk
  - model: drawer-desk
    pose: [0.3, 2.21, 0]
  - model: bookshelf-tall
    pose: [1.4, 2.34, 0]
  - model: whiteboard-tray
    pose: [2.2, 0.2, -90]
  - model: table-small
    pose: [-2.5, -1.5, 0]
  - model: recycle-bin
    pose: [2.6, -2.2, 0]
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
  - model: stationery-04
  - model: stationery-05
  - model: stationery-06
  - model: stationery-07
  - model: computer_accessory-01
  - model: computer_accessory-02
  - model: computer_accessory-03
  - model: computer_accessory-04
  - model: computer_accessory-05
  - model: computer_accessory-06
  - model: mug-01
  - model: mug-02
  - model: mug-03
  - model: small_bottle-01
  - model: small_bottle-02
  - model: big_bottle-01
  - model: box-01
  - model: box-02
  - model: misc_household-01
  - model: misc_household-02
scatter:
  on: floor
  rect: [[-1.6, -1.2], [1.4, 1.3]]
robot:
  pose: [-2.3, 0.6, 0]
