kind: load_fridge
scene: kitchen-1
objects: [food, big_bottle, small_bottle]
target: fridge
seed: 0
