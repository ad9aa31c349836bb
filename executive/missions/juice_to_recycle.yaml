# Put the juice bottles in the recycle bin, leaving the rest of office-1 as it is; rehearse a
# planner timeout on the first plan. The paper's task moved a juice box: the model library
# has no juice box, and office-1's two small bottles stand in for it.
kind: juice_to_recycle
scene: office-1
objects: [small_bottle]
target: recycle_bin
seed: 0
faults:
  - {skill: plan, kind: planner_timeout, attempt: 1}
