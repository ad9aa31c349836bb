# Fill the bookshelf with the eight books lying on the floor (the bookshelf scene).
kind: fill_bookshelf
scene: bookshelf
objects: [book]
target: bookshelf
seed: 0
