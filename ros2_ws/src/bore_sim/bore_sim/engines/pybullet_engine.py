"""PyBullet (DIRECT, no GUI) as the world's multibody engine: the default, every result before the
second engine. Its joint motors are solver constraints (the servo law of :mod:`.base`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pybullet as pb

from bore_sim.dynamics.substep import ROW_WIDTH
from bore_sim.engines.base import CarriedState, Engine, JointTuple, Quat, Vec3


class PyBulletEngine(Engine):
    """The robot as one PyBullet multibody (floating base, inertias from the URDF, no damping)."""

    name = "pybullet"

    def __init__(self, dt: float, gravity: float) -> None:
        super().__init__(dt, gravity)
        self.client = pb.connect(pb.DIRECT)
        self.body: int | None = None

    def reset(self) -> None:
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0.0, 0.0, -self.gravity, physicsClientId=c)
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=c)
        self.body = None

    def load(
        self,
        urdf: Path,
        joint_names: Sequence[str],
        links: Sequence[str],
        initial: Mapping[str, float] | None = None,
        carried: CarriedState | None = None,
    ) -> None:
        c = self.client
        if self.body is not None:
            pb.removeBody(self.body, physicsClientId=c)
        self.body = b = pb.loadURDF(
            str(urdf),
            basePosition=(0.0, 0.0, 0.0) if carried is None else carried.base_position,
            baseOrientation=(0.0, 0.0, 0.0, 1.0) if carried is None else carried.base_orientation,
            useFixedBase=False,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        names = {}
        for i in range(pb.getNumJoints(b, physicsClientId=c)):
            info = pb.getJointInfo(b, i, physicsClientId=c)
            names[info[12].decode()] = i
            names[info[1].decode()] = i
        self._names = names
        self._names["bam_link"] = -1
        self._fetch_indices = [names[n] for n in links]
        self._joint_index = [names[n] for n in joint_names]
        for i in [-1, *range(pb.getNumJoints(b, physicsClientId=c))]:
            pb.changeDynamics(
                b,
                i,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                maxJointVelocity=1e3,
                physicsClientId=c,
            )
        pb.changeDynamics(b, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
        for name, j in zip(joint_names, self._joint_index, strict=True):
            position, velocity = (initial[name], 0.0) if carried is None else carried.joints[name]
            pb.resetJointState(b, j, position, velocity, physicsClientId=c)
        if carried is not None:
            pb.resetBaseVelocity(
                b, carried.base_linear_velocity, carried.base_angular_velocity, physicsClientId=c
            )

    def link_ids(self, names: Sequence[str]) -> list[int]:
        return [self._names[n] for n in names]

    def configure_servos(
        self, joints: Sequence[str], kp: Sequence[float], kd: Sequence[float], max_force: Sequence[float]
    ) -> None:
        self._servo_index = [self._names[n] for n in joints]
        self._servo_kp, self._servo_kd, self._servo_force = list(kp), list(kd), list(max_force)

    def send_servos(self, targets: Sequence[float], velocities: Sequence[float]) -> None:
        pb.setJointMotorControlArray(
            self.body,
            self._servo_index,
            pb.POSITION_CONTROL,
            targetPositions=targets,
            targetVelocities=velocities,
            forces=self._servo_force,
            positionGains=self._servo_kp,
            velocityGains=self._servo_kd,
            physicsClientId=self.client,
        )

    def set_drill(self, joint: str, velocity: float, max_torque: float) -> None:
        self._drill_index = self._names[joint]
        pb.setJointMotorControl2(
            self.body,
            self._drill_index,
            pb.VELOCITY_CONTROL,
            targetVelocity=velocity,
            force=max_torque,
            physicsClientId=self.client,
        )

    def read_links(self) -> tuple[np.ndarray, float]:
        c = self.client
        b = self.body
        base_pos, base_orn = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        base_v, base_w = pb.getBaseVelocity(b, physicsClientId=c)
        states = pb.getLinkStates(b, self._fetch_indices, 1, 1, physicsClientId=c)
        drive_torque = pb.getJointState(b, self._drill_index, physicsClientId=c)[3]
        # One flat list, then one array: much cheaper than numpy parsing nested sequences.
        flat = list(base_pos + base_orn + base_v + base_w)
        for s in states:
            flat += s[0]
            flat += s[1]
            flat += s[6]
            flat += s[7]
        return np.array(flat).reshape(-1, ROW_WIDTH), drive_torque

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
        c = self.client
        b = self.body
        apply = pb.applyExternalForce
        frame = pb.WORLD_FRAME
        f = forces[: count + 2].tolist()
        p = points[: count + 2].tolist()
        if face:
            apply(b, drill_link, f[0], p[0], frame, physicsClientId=c)
            if torque:
                pb.applyExternalTorque(b, drill_link, f[1], frame, physicsClientId=c)
        if count:
            ids = links[2 : count + 2].tolist()
            for i in range(count):
                apply(b, ids[i], f[i + 2], p[i + 2], frame, physicsClientId=c)

    def apply_load(self, link: int, force: Sequence[float]) -> None:
        c = self.client
        b = self.body
        if link == -1:
            at = pb.getBasePositionAndOrientation(b, physicsClientId=c)[0]
        else:
            at = pb.getLinkState(b, link, physicsClientId=c)[0]
        pb.applyExternalForce(b, link, force, at, pb.WORLD_FRAME, physicsClientId=c)

    def step(self) -> None:
        pb.stepSimulation(physicsClientId=self.client)

    def joint_states(self) -> list[JointTuple]:
        return pb.getJointStates(self.body, self._joint_index, physicsClientId=self.client)

    def base_state(self) -> tuple[Vec3, Quat, Vec3, Vec3]:
        c, b = self.client, self.body
        position, orientation = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        linear, angular = pb.getBaseVelocity(b, physicsClientId=c)
        return position, orientation, linear, angular

    def link_poses(self, links: Sequence[int]) -> list[tuple[Vec3, Quat]]:
        c, b = self.client, self.body
        moving = [i for i in links if i != -1]
        states = iter(pb.getLinkStates(b, moving, physicsClientId=c) if moving else ())
        out = []
        for i in links:
            if i == -1:
                out.append(pb.getBasePositionAndOrientation(b, physicsClientId=c))
            else:
                s = next(states)
                out.append((s[0], s[1]))
        return out

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None
