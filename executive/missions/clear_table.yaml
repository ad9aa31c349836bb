# Clear the dining table into the dish rack (the kitchen scene: its dishes, mugs, glasses and
# utensils lie on the dining table; the rack stands on the counter, a table of its own).
kind: clear_table
scene: kitchen
objects: [dishware, mug, martini_glass, utensil]
source: table-dining
target: dish_rack
seed: 0
