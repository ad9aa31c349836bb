"""Motion planning for the arm: OMPL adapter, fcl collision checking, IK, time parameterisation.

Nothing here imports pybullet; planners see functions (``is_valid(q) -> bool``), not the sim.
"""

from skills.motion.collision import ArmCollisionChecker, CollisionReport
from skills.motion.hand_clearance import HandClearance
from skills.motion.ik import IKSolutions, solve_ik, straight_line_ik
from skills.motion.ompl_adapter import PLANNERS, PlanOutcome, dense_path, path_is_valid, plan_joint_path
from skills.motion.trajectory import Trajectory, TrajectoryFollower, time_parameterise

__all__ = [
    "PLANNERS", "ArmCollisionChecker", "CollisionReport", "HandClearance", "IKSolutions", "PlanOutcome", "Trajectory",
    "TrajectoryFollower", "dense_path", "path_is_valid", "plan_joint_path", "solve_ik", "straight_line_ik",
    "time_parameterise",
]
