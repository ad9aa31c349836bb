"""An explicit pybullet physics client (no module-global client anywhere)."""

from __future__ import annotations

import types
from typing import Any

import pybullet as p


class BulletClient:
    """Owns one pybullet physics server connection, DIRECT (headless) by default.

    Every pybullet function is reachable as a method with ``physicsClientId`` bound, the way
    ``pybullet_utils.bullet_client`` does it, so no code relies on the implicit client 0.
    """

    def __init__(self, mode: int = p.DIRECT, gravity: float = -9.81, timestep: float = 1.0 / 240.0) -> None:
        self.id: int = p.connect(mode)
        if self.id < 0:
            raise RuntimeError("pybullet: could not connect a physics client")
        self.timestep = timestep
        p.setGravity(0, 0, gravity, physicsClientId=self.id)
        p.setTimeStep(timestep, physicsClientId=self.id)

    def __getattr__(self, name: str) -> Any:
        attr = getattr(p, name)
        if isinstance(attr, types.BuiltinFunctionType):
            def bound(*args: Any, **kwargs: Any) -> Any:
                kwargs.setdefault("physicsClientId", self.id)
                return attr(*args, **kwargs)
            return bound
        return attr

    def close(self) -> None:
        """Disconnect; safe to call twice."""
        if self.id >= 0:
            try:
                p.disconnect(physicsClientId=self.id)
            except p.error:
                pass
            self.id = -1

    def __enter__(self) -> BulletClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class WorldSaver:
    """Context manager that restores every body's base pose, velocity and joint state.

    Used around probes (IK, collision queries) that move bodies in the live simulation.
    Not for replay: pybullet is only bit-repeatable from a rebuilt world.
    """

    def __init__(self, client: BulletClient) -> None:
        self.client = client
        self._state = -1

    def __enter__(self) -> WorldSaver:
        self._state = self.client.saveState()
        return self

    def __exit__(self, *exc: object) -> None:
        self.client.restoreState(stateId=self._state)
        self.client.removeState(self._state)
