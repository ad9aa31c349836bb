"""Base navigation pieces (no pybullet): footprint map, SE(2) planning, path following, reach.

- :mod:`footprint`: a 2D occupancy grid of the room from its static geometry, with a
  clearance (distance) field, and the collision test of the base's rectangular footprint.
- :mod:`planner`: SE(2) planning with OMPL (holonomic base: ``ob.SE2StateSpace`` +
  RRTConnect), simplified and densely re-checked.
- :mod:`follower`: a holonomic pure-pursuit path follower producing body-frame velocities.
- :mod:`reach`: base poses around a target point from which the arm reaches it (IK) and
  whose footprint is free.
"""

from skills.navigation.follower import FollowerConfig, PathFollower
from skills.navigation.footprint import FootprintConfig, FootprintMap
from skills.navigation.planner import PlannerConfig, PlanResult, plan_se2
from skills.navigation.reach import ReachConfig, select_base_pose

__all__ = ["FollowerConfig", "FootprintConfig", "FootprintMap", "PathFollower", "PlanResult", "PlannerConfig",
           "ReachConfig", "plan_se2", "select_base_pose"]
