kind: fill_bookshelf
scene: living-1
objects: [book]
target: bookshelf
seed: 0
