"""Perception layer: clouds and poses in, clouds and poses out (no pybullet here).

Modules, one job each: :mod:`results` (typed results, failure reasons), :mod:`clouds`
(numpy/open3d plumbing), :mod:`segmentation` (areas and objects in a view),
:mod:`capture` (fuse in-hand views), :mod:`registration` (model completion),
:mod:`localisation` (map and frame-to-frame scan registration), :mod:`verification` (area
re-observation), :mod:`symmetry` and :mod:`evaluation` (scoring), :mod:`synthetic`
(raycast views for tests and simulator-free evaluation).
"""

from skills.perception.results import AreaObservation, Localisation, ObjectObservation, Reason

__all__ = ["AreaObservation", "Localisation", "ObjectObservation", "Reason"]
