"""The multibody engine behind :class:`~bore_sim.world.BoreWorld`: what the world asks of it.

The world keeps every law of the plant (contacts, soil face, cutting, disturbance, the swept bore) in
its engine-free kernels; an engine does only the multibody dynamics of the robot's URDF: load it
(free-floating base, no collisions), hold its joint servos, report link poses and velocities, take
world-frame wrenches for one substep and step. Both engines take the same servo law, PyBullet's
joint motor: per substep the joint's velocity after the step is driven to
``kp (target - q) / dt + kd target_velocity + (1 - kd) q_dot`` by an impulse within the joint's
force limit, and the drill to its target velocity within its torque limit; positions follow by
semi-implicit Euler.

Link rows (:meth:`Engine.read_links`): row 0 the base, then the links named at :meth:`Engine.load`,
each ``ROW_WIDTH`` values: CoM position, orientation quaternion (x, y, z, w), linear and angular
velocity, all in the world frame (the URDF's link frames are their CoM frames).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # x, y, z, w
#: One joint's state: position, velocity, reaction wrench (6, unused: zeros where not computed),
#: the motor's applied force or torque (PyBullet's getJointState layout).
JointTuple = tuple[float, float, tuple[float, ...], float]


@dataclass(frozen=True)
class CarriedState:
    """The state one loaded model hands to the next (base pose and world-frame velocity, each
    joint's position and velocity by name)."""

    base_position: Vec3
    base_orientation: Quat
    base_linear_velocity: Vec3
    base_angular_velocity: Vec3
    joints: Mapping[str, tuple[float, float]]


#: What :meth:`Engine.run_tick` gets from the world (``BoreWorld._substep_arrays``): the substep
#: kernels' arrays and constants (:mod:`bore_sim.dynamics.substep`), in this order.
SUBSTEP_ARRAYS = (
    "link", "geo", "ws", "n_pad", "n_body", "kin", "depth", "arc_y", "arc_x", "bore", "bore_count",
    "hint", "frame", "prm", "ps", "drill_row", "point_link", "out_force", "out_point", "out_link",
    "face_normal", "drill_link", "gauge", "gauge_first", "gauge_spans", "gauge_force_per_feed",
    "gauge_drillability",
)  # fmt: skip


class Engine(ABC):
    """One multibody engine instance (one robot, stepped at a fixed ``dt`` under gravity -z)."""

    #: The engine's name, as plant.yaml ``world.engine`` spells it.
    name: str = ""
    #: Whether :meth:`run_tick` runs a tick's substeps itself (else the world steps substep by substep).
    fused_tick: bool = False

    def __init__(self, dt: float, gravity: float) -> None:
        self.dt = float(dt)
        self.gravity = float(gravity)

    @abstractmethod
    def reset(self) -> None:
        """An empty world (bit-identical reruns from here)."""

    @abstractmethod
    def load(
        self,
        urdf: Path,
        joint_names: Sequence[str],
        links: Sequence[str],
        initial: Mapping[str, float] | None = None,
        carried: CarriedState | None = None,
    ) -> None:
        """Load the robot from ``urdf`` (replacing any loaded one): joints ``joint_names`` (the
        movable ones, the order of :meth:`joint_states`), ``links`` the rows 1.. of :meth:`read_links`;
        joints at ``initial`` positions at rest, or the ``carried`` state."""

    @abstractmethod
    def link_ids(self, names: Sequence[str]) -> list[int]:
        """The engine's ids of ``names`` (``bam_link``, the base, included) for the force rows."""

    @abstractmethod
    def configure_servos(
        self, joints: Sequence[str], kp: Sequence[float], kd: Sequence[float], max_force: Sequence[float]
    ) -> None:
        """The position servos of ``joints`` (gains and force limits; targets by :meth:`send_servos`)."""

    @abstractmethod
    def send_servos(self, targets: Sequence[float], velocities: Sequence[float]) -> None:
        """The servos' target positions and velocities, from the next step on."""

    @abstractmethod
    def set_drill(self, joint: str, velocity: float, max_torque: float) -> None:
        """A velocity servo on ``joint`` (the drill) with its torque limit."""

    @abstractmethod
    def read_links(self) -> tuple[np.ndarray, float]:
        """The link rows of the current state (forward kinematics recomputed) and the drill motor's
        torque of the last step."""

    @abstractmethod
    def apply_forces(
        self,
        face: int,
        torque: int,
        count: int,
        forces: np.ndarray,
        points: np.ndarray,
        links: np.ndarray,
        drill_link: int,
    ) -> None:
        """This substep's wrenches, world frame (the substep kernel's output): row 0 the face force at
        its point on ``drill_link`` (if ``face``), row 1 a torque on it (if ``torque``), rows 2.. the
        ``count`` wall forces at their points on ``links``."""

    @abstractmethod
    def apply_load(self, link: int, force: Sequence[float]) -> None:
        """A world-frame force at the CoM of ``link`` (an id of :meth:`link_ids`) for the next step."""

    @abstractmethod
    def step(self) -> None:
        """One physics step; the applied wrenches are cleared after it."""

    @abstractmethod
    def joint_states(self) -> list[JointTuple]:
        """The loaded joints' states, in :meth:`load`'s ``joint_names`` order."""

    @abstractmethod
    def base_state(self) -> tuple[Vec3, Quat, Vec3, Vec3]:
        """Base position, orientation, linear and angular velocity (world frame)."""

    @abstractmethod
    def link_poses(self, links: Sequence[int]) -> list[tuple[Vec3, Quat]]:
        """World poses of ``links`` (ids of :meth:`link_ids`) as the last step left them."""

    def run_tick(
        self, targets: np.ndarray, velocities: np.ndarray, arrays: tuple, loads: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """A whole tick, substep by substep as the world does it (servo targets and velocities of row
        k, the test ``loads`` rows (link id, force), the link rows read, the substep kernels on
        ``arrays`` (:data:`SUBSTEP_ARRAYS`), their wrenches, the step), with the same numbers; returns
        the last substep's link rows and drill torque. Only where :attr:`fused_tick`."""
        raise NotImplementedError(f"{self.name}: the world steps it substep by substep")

    @abstractmethod
    def close(self) -> None:
        """Release the engine."""
