# The paper's task: load a dish rack with 16 plates.
kind: load_dish_rack
scene: kitchen-1
objects: [plate]
count: 16
target: dish_rack
time_budget_s: 1800
seed: 0
