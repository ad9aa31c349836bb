# Put the juice box in the recycle bin; rehearse a planner timeout on the first plan.
kind: juice_to_recycle
scene: kitchen-1
objects: [juice-box]
target: recycle_bin
seed: 0
faults:
  - {skill: plan, kind: planner_timeout, attempt: 1}
