"""Let objects at rest sleep: the physics step stops paying for what does not move.

Measured in office-1 (29 objects resting on the floor and the furniture, 136 contact points,
the robot idle, 2 cores with another run beside): a physics step took 6.9 ms with every body
awake and 0.85 ms once the resting ones slept, 2 s after they came to rest. A tidy run steps
the world at 240 Hz for every simulated second, so most of its wall time was the solver going
over objects that were lying still.

Bullet wakes a sleeping body when an awake one touches it (the robot's links are never put
to sleep, so the hand, the fingers and the base push and grasp as before: measured with a
pushed box, the same 27.3 cm with and without sleeping), and a body comes to rest for two
seconds below ``SLEEP_THRESHOLD`` before it sleeps, so an object that is tipping or sliding
keeps moving. A teleport (``resetBasePositionAndOrientation``) does *not* wake a body: call
:func:`wake` after one, or it hangs where it was put (measured: 30 cm up in the air).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable

import numpy as np
import pybullet as p

from worlds.bullet.client import BulletClient

#: a resting body's velocity (m/s, rad/s) below which it may sleep after two seconds
SLEEP_THRESHOLD = 0.01


def enable_sleeping(client: BulletClient, bodies: Iterable[int], threshold: float = SLEEP_THRESHOLD) -> None:
    """Let ``bodies`` sleep once at rest."""
    for b in bodies:
        client.changeDynamics(int(b), -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, sleepThreshold=threshold)


def wake(client: BulletClient, bodies: Iterable[int]) -> None:
    """Wake ``bodies`` (after a teleport)."""
    for b in bodies:
        client.changeDynamics(int(b), -1, activationState=p.ACTIVATION_STATE_WAKE_UP)


class RestKeeper:
    """Put to sleep the objects that lie still but never fall asleep by themselves.

    Bullet puts a resting body to sleep only with its whole simulation island (every body
    whose bounding box overlaps another's, chained), and only once each of them has moved
    slower than the threshold for two seconds. One body that jitters in place keeps its island
    awake for good. Measured in apt-1 seed 0: shoe-04 lying on the floor rocked at up to
    0.37 rad/s while moving 7 micrometres in 3 s, and kept the 8 objects around it (linked
    through two garments' boxes) awake; a physics step took 1.4 ms instead of 0.66 ms, for
    hundreds of simulated seconds of a tidy.

    Every ``every_steps`` steps (:meth:`step` is called after each physics step) an awake
    body that has moved less than ``max_move_m`` and turned less than ``max_turn_deg`` since
    the last check, and touches neither the robot nor is held by it, is put to sleep. A
    sleeping body still wakes when anything touches it, as before. What moves, however
    slowly (a stick starting to tip: degrees in its first second), is left alone.

    Args:
        client: the physics client.
        bodies: the bodies to watch (the room's objects).
        robot_body: the robot; what touches it stays awake.
        held: ``() -> body id or None``, the body in the hand.
        every_steps: physics steps between checks.
        max_move_m: displacement since the last check below which a body lies still, m.
        max_turn_deg: rotation since the last check below which it lies still, degrees.
    """

    def __init__(self, client: BulletClient, bodies: Iterable[int], robot_body: int | None = None,
                 held: Callable[[], int | None] | None = None, every_steps: int = 240,
                 max_move_m: float = 5e-4, max_turn_deg: float = 0.3) -> None:
        if every_steps < 1 or max_move_m <= 0 or max_turn_deg <= 0:
            raise ValueError("RestKeeper: every_steps >= 1 and positive thresholds expected, got "
                             f"{every_steps}, {max_move_m}, {max_turn_deg}")
        self.client = client
        self.bodies = [int(b) for b in bodies]
        self.robot_body = robot_body
        self.held = held
        self.every_steps = int(every_steps)
        self.max_move_m = float(max_move_m)
        self.max_turn = float(np.radians(max_turn_deg))
        #: False: :meth:`step` does nothing (the judge's seconds run as Bullet alone has them)
        self.enabled = True
        #: body -> how many times it was put to sleep
        self.slept: Counter[int] = Counter()
        self._k = 0
        self._last: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def step(self) -> None:
        """Count one physics step; check the bodies every ``every_steps``."""
        if not self.enabled:
            return
        self._k += 1
        if self._k % self.every_steps:
            return
        c = self.client
        held = self.held() if self.held is not None else None
        for b in self.bodies:
            pos, quat = c.getBasePositionAndOrientation(b)
            now = (np.asarray(pos, dtype=np.float64), np.asarray(quat, dtype=np.float64))
            before = self._last.get(b)
            self._last[b] = now
            if before is None or b == held:
                continue
            lin, ang = c.getBaseVelocity(b)
            if not any(lin) and not any(ang):
                continue   # asleep: Bullet zeroes a sleeping body's velocities
            moved = float(np.linalg.norm(now[0] - before[0]))
            turned = 2.0 * float(np.arccos(min(1.0, abs(float(np.dot(now[1], before[1]))))))
            if moved >= self.max_move_m or turned >= self.max_turn:
                continue
            if self.robot_body is not None and c.getContactPoints(bodyA=self.robot_body, bodyB=b):
                continue
            c.changeDynamics(b, -1, activationState=p.ACTIVATION_STATE_SLEEP)
            self.slept[b] += 1


__all__ = ["SLEEP_THRESHOLD", "RestKeeper", "enable_sleeping", "wake"]
