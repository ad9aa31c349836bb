# Tidy the whole apartment; books must end up on the bookshelf.
kind: tidy_room
name: tidy apt-1
scene: apt-1
objects: all
constraints:
  book: bookshelf
time_budget_s: 1800
seed: 0
