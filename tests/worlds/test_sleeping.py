"""Resting objects sleep (worlds.bullet.sleeping): the same physics for what moves or is touched."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import rot_x
from placer_core.shapes import Shape, box
from worlds.bullet.bodies import create_body
from worlds.bullet.client import BulletClient
from worlds.bullet.sleeping import enable_sleeping, wake

pytestmark = pytest.mark.sim


def _world(c: BulletClient) -> None:
    floor = np.eye(4)
    floor[2, 3] = -0.05
    create_body(c, Shape((box((4.0, 4.0, 0.1)),)), 0.0, floor)


def _at(x: float, z: float, R: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, 0.0, z)
    if R is not None:
        T[:3, :3] = R
    return T


def _pushed(sleeping: bool) -> tuple[float, ...]:
    """Where a resting box ends when a heavy box is driven into it after 3 s of rest."""
    with BulletClient() as c:
        _world(c)
        a, _ = create_body(c, Shape((box((0.1, 0.1, 0.1)),)), 0.5, _at(0.0, 0.05))
        if sleeping:
            enable_sleeping(c, [a])
        for _ in range(3 * 240):   # at rest long enough to fall asleep
            c.stepSimulation()
        pusher, _ = create_body(c, Shape((box((0.1, 0.1, 0.1)),)), 5.0, _at(-0.3, 0.05))
        for _ in range(240):
            c.resetBaseVelocity(pusher, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0))
            c.stepSimulation()
        return tuple(round(v, 4) for v in c.getBasePositionAndOrientation(a)[0])


def test_a_sleeping_object_is_pushed_as_an_awake_one() -> None:
    awake, asleep = _pushed(False), _pushed(True)
    assert awake[0] > 0.2   # it was pushed
    assert asleep == pytest.approx(awake, abs=1e-3)


def test_an_object_tipping_over_does_not_freeze() -> None:
    # a 40 cm stick tilted past its 7.1 deg tipping angle starts slowly: it must still fall
    for sleeping in (False, True):
        with BulletClient() as c:
            _world(c)
            a = np.radians(7.6)
            s, _ = create_body(c, Shape((box((0.05, 0.05, 0.4)),)), 0.3,
                               _at(0.0, 0.2 * np.cos(a) + 0.025 * np.sin(a) + 5e-4, rot_x(a)))
            if sleeping:
                enable_sleeping(c, [s])
            for _ in range(6 * 240):
                c.stepSimulation()
            assert c.getBasePositionAndOrientation(s)[0][2] < 0.03, sleeping   # lying down


def test_a_teleported_sleeper_falls_only_once_woken() -> None:
    with BulletClient() as c:
        _world(c)
        a, _ = create_body(c, Shape((box((0.1, 0.1, 0.1)),)), 0.5, _at(0.0, 0.05))
        enable_sleeping(c, [a])
        for _ in range(3 * 240):
            c.stepSimulation()
        pos, q = c.getBasePositionAndOrientation(a)
        c.resetBasePositionAndOrientation(a, (pos[0], pos[1], pos[2] + 0.3), q)
        for _ in range(240):
            c.stepSimulation()
        assert c.getBasePositionAndOrientation(a)[0][2] > 0.3   # the pitfall wake() exists for
        wake(c, [a])
        for _ in range(240):
            c.stepSimulation()
        assert c.getBasePositionAndOrientation(a)[0][2] == pytest.approx(0.05, abs=0.005)
