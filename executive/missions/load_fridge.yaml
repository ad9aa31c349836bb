# Load the fridge with the food and the bottles lying on the floor (the fridge scene).
kind: load_fridge
scene: fridge
objects: [food, big_bottle, small_bottle]
target: fridge
seed: 0
