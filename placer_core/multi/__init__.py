"""Placing many objects in a scene: the strategy instance from clouds, learned scores, the ILP.

- :mod:`placer_core.multi.problem`: the inputs (objects and areas as clouds + geometry) and config.
- :mod:`placer_core.multi.learn`: theta_s (stability) and theta_p (semantic preference) SVMs.
- :mod:`placer_core.multi.build`: candidate sampling, scoring, pruning, fcl conflicts and the
  :class:`~placer_core.strategy.StrategyInstance`; :func:`plan` solves and decodes world poses.
- :mod:`placer_core.multi.check`: the chosen placements tested by an injected rigid-body check,
  re-solved without the failures (:func:`refine_by_check`).
"""

from placer_core.multi.build import (
    MultiPlan,
    PlanGeometry,
    build_instance,
    decode,
    describe_area,
    plan,
    solve_instance,
)
from placer_core.multi.check import JointCheck, PlacementCheck, refine_by_check
from placer_core.multi.learn import PreferenceModel, StabilityModel, paper_weight
from placer_core.multi.problem import AreaInput, MultiConfig, MultiProblem, ObjectInput, config_index

__all__ = [
    "AreaInput",
    "ObjectInput",
    "MultiProblem",
    "MultiConfig",
    "config_index",
    "StabilityModel",
    "PreferenceModel",
    "paper_weight",
    "PlanGeometry",
    "MultiPlan",
    "build_instance",
    "describe_area",
    "decode",
    "plan",
    "solve_instance",
    "PlacementCheck",
    "JointCheck",
    "refine_by_check",
]
