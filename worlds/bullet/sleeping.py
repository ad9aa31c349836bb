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

from collections.abc import Iterable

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


__all__ = ["SLEEP_THRESHOLD", "enable_sleeping", "wake"]
