# The paper's task: load a dish rack with plates. The paper's rack took 16 plates; the
# dish-rack scene has six (a plate and five other dishes) and rack1 on a counter.
kind: load_dish_rack
scene: dish-rack
objects: [dishware]
count: 6
target: dish_rack
time_budget_s: 1800
seed: 0
