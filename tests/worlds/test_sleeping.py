"""Resting objects sleep (worlds.bullet.sleeping): the same physics for what moves or is touched."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from placer_core.geometry import rot_x
from placer_core.shapes import Shape, box
from worlds.bullet.bodies import create_body
from worlds.bullet.client import BulletClient
from worlds.bullet.room import Room, build_room
from worlds.bullet.sleeping import RestKeeper, enable_sleeping, wake
from worlds.scene import load_scene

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


def _pushed(sleeping: bool, keeper: bool = False) -> tuple[float, ...]:
    """Where a resting box ends when a heavy box is driven into it after 3 s of rest."""
    with BulletClient() as c:
        _world(c)
        a, _ = create_body(c, Shape((box((0.1, 0.1, 0.1)),)), 0.5, _at(0.0, 0.05))
        if sleeping:
            enable_sleeping(c, [a])
        rest = RestKeeper(c, [a]) if keeper else None
        for _ in range(3 * 240):   # at rest long enough to fall asleep
            c.stepSimulation()
            if rest is not None:
                rest.step()
        pusher, _ = create_body(c, Shape((box((0.1, 0.1, 0.1)),)), 5.0, _at(-0.3, 0.05))
        for _ in range(240):
            c.resetBaseVelocity(pusher, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0))
            c.stepSimulation()
            if rest is not None:
                rest.step()
        return tuple(round(v, 4) for v in c.getBasePositionAndOrientation(a)[0])


def test_a_sleeping_object_is_pushed_as_an_awake_one() -> None:
    awake, asleep, kept = _pushed(False), _pushed(True), _pushed(True, keeper=True)
    assert awake[0] > 0.2   # it was pushed
    assert asleep == pytest.approx(awake, abs=1e-3)
    assert kept == pytest.approx(awake, abs=1e-3)


def test_an_object_tipping_over_does_not_freeze() -> None:
    # a 40 cm stick tilted past its 7.1 deg tipping angle starts slowly: it must still fall
    for sleeping, keeper in ((False, False), (True, False), (True, True)):
        with BulletClient() as c:
            _world(c)
            a = np.radians(7.6)
            s, _ = create_body(c, Shape((box((0.05, 0.05, 0.4)),)), 0.3,
                               _at(0.0, 0.2 * np.cos(a) + 0.025 * np.sin(a) + 5e-4, rot_x(a)))
            if sleeping:
                enable_sleeping(c, [s])
            rest = RestKeeper(c, [s]) if keeper else None
            for _ in range(6 * 240):
                c.stepSimulation()
                if rest is not None:
                    rest.step()
            assert c.getBasePositionAndOrientation(s)[0][2] < 0.03, (sleeping, keeper)   # lying down
            assert rest is None or sum(rest.slept.values()) <= 1   # once lying down, at most


#: apt-1 seed 0: shoe-04 lies on the floor rocking in place, and the 7 objects whose boxes
#: chain to it through two garments' share its simulation island
_JITTER_ISLAND = ("clothes-01", "clothes-04", "dishware-05", "food-06", "hat_glove-03", "shoe-04", "toy-02",
                  "utensil-06")


def _awake(c: BulletClient, room: Room) -> list[str]:
    return sorted(o for o, b in room.object_bodies.items() if any(any(v) for v in c.getBaseVelocity(b)))


def _run(c: BulletClient, keeper: RestKeeper, seconds: float) -> None:
    for _ in range(int(seconds * 240)):
        c.stepSimulation()
        keeper.step()


@pytest.fixture(scope="module")
def apt1() -> Iterator[tuple[BulletClient, Room]]:
    c = BulletClient()
    room = build_room(c, load_scene("apt-1"), 0, visual=False, sleeping=True)
    yield c, room
    c.close()


def test_an_object_jittering_in_place_is_put_to_sleep_with_its_island(apt1: tuple[BulletClient, Room]) -> None:
    c, room = apt1
    keeper = RestKeeper(c, room.object_bodies.values())
    keeper.enabled = False
    _run(c, keeper, 3.0)
    wake(c, room.object_bodies.values())
    _run(c, keeper, 4.0)
    assert _awake(c, room) == list(_JITTER_ISLAND)   # Bullet alone: awake after 4 s, the others asleep
    before = room.object_poses()
    keeper.enabled = True
    _run(c, keeper, 2.5)
    assert _awake(c, room) == []
    assert sorted(keeper.slept) == sorted(room.object_bodies[o] for o in _JITTER_ISLAND)
    moved = max(float(np.linalg.norm(room.object_pose(o)[:3, 3] - before[o][:3, 3])) for o in _JITTER_ISLAND)
    assert moved < 1e-3


def test_the_held_object_is_not_put_to_sleep(apt1: tuple[BulletClient, Room]) -> None:
    c, room = apt1
    shoe = room.object_bodies["shoe-04"]
    keeper = RestKeeper(c, room.object_bodies.values(), held=lambda: shoe)
    wake(c, room.object_bodies.values())
    _run(c, keeper, 4.0)
    assert _awake(c, room) == list(_JITTER_ISLAND)   # the shoe is left to Bullet, and keeps its island awake
    assert shoe not in keeper.slept
    assert keeper.slept   # the others were put to sleep, and the shoe woke its island again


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
