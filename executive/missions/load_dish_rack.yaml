# The paper's task: load a dish rack with plates. The paper's rack took 16 plates; this scene
# has six (a plate and five other dishes) and rack1 on a coffee table: on the dish-rack scene's
# 0.9 m counter the arm reaches none of its slots top-down (infer_strategy: "no candidate
# placement for any object", measured at b42cbc7).
kind: load_dish_rack
scene: dish-rack-low
objects: [dishware]
count: 6
target: dish_rack
time_budget_s: 1800
seed: 0
