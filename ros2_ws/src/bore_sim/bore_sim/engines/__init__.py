"""The world's multibody engines (:mod:`.base`: what the world asks of one): PyBullet, the default,
and MuJoCo. plant.yaml ``world.engine`` chooses; nothing else in the plant depends on the choice."""

from __future__ import annotations

from bore_sim.engines.base import Engine

ENGINES = ("pybullet", "mujoco")


def make_engine(name: str, dt: float, gravity: float) -> Engine:
    """A fresh engine ``name`` (one of :data:`ENGINES`) stepping at ``dt`` under gravity -z."""
    if name == "pybullet":
        from bore_sim.engines.pybullet_engine import PyBulletEngine

        return PyBulletEngine(dt, gravity)
    if name == "mujoco":
        from bore_sim.engines.mujoco_engine import MujocoEngine

        return MujocoEngine(dt, gravity)
    raise ValueError(f"world.engine = {name!r}: unknown, valid engines {', '.join(ENGINES)}")
