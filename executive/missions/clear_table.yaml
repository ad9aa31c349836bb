# Clear the dining table into the dish rack.
kind: clear_table
scene: kitchen-1
objects: [dishware, mug, martini_glass, utensil]
source: table
target: dish_rack
seed: 0
