"""MuJoCo as the world's multibody engine: the robot's URDF compiled by MuJoCo (MjSpec), stepped with
its state read from and the forces written to ``MjData``'s arrays by numba kernels.

The model: the URDF the PyBullet engine loads, with every link its own body (``fusestatic`` off: the
fixed joints keep their links, whose poses the contacts need), a free joint on the base, no geometry
(``discardvisual``; every contact is the world's), no damping, gravity -z, semi-implicit Euler at the
world's substep. Joint limits are the URDF's, as MuJoCo's soft limit constraint (active only beyond
a limit; the servo plan keeps every target within it).

The servo law is PyBullet's joint motor (:mod:`.base`), solved here per substep as what it is in
PyBullet, a velocity constraint with a force bound on every servoed joint, taken together: with the
free acceleration a0 (gravity, Coriolis, the substep's wrenches) and A = S M^-1 S^T on the servoed
joints, the impulses p solve A p = v_target - (v + dt a0) within |p_i| <= F_i dt (a box QP, solved
exactly by an active set; PyBullet iterates Gauss-Seidel toward the same solution). The joint
torques p / dt go into ``qfrc_applied`` and MuJoCo integrates.

A whole tick runs in one numba call (:func:`_tick`, ``Engine.run_tick``): it calls MuJoCo's C functions
(``mj_step1``, ``mj_fwdAcceleration``, ``mj_solveM``, ``mj_step2`` of the library the bindings load,
through ctypes) and the world's substep kernels in the order the world's own substep loop calls them
through this engine's methods, so both give the same numbers bit for bit (tests/test_engines.py); the
Python per substep is gone.

``MUJOCO_GL`` is set to ``disable`` unless the caller chose a backend: nothing of OpenGL is loaded
(headless machines, no display).
"""

from __future__ import annotations

import ctypes
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numba import njit

from bore_sim.dynamics.substep import (
    ROW_WIDTH,
    W_BIT_SPEED,
    substep_forces,
    substep_gauge_cut,
    substep_kinematics,
)
from bore_sim.engines.base import CarriedState, Engine, JointTuple, Quat, Vec3

os.environ.setdefault("MUJOCO_GL", "disable")
import mujoco  # noqa: E402  (after MUJOCO_GL: no GL context module on headless paths)

# MuJoCo's C functions a tick calls, for the fused tick (:func:`_tick`): the library the bindings use.
_LIBRARY = ctypes.CDLL(next(Path(mujoco.__file__).parent.glob("libmujoco.so*")).as_posix())
_MODEL_DATA = ctypes.CFUNCTYPE(None, ctypes.c_int64, ctypes.c_int64)
_SOLVE = ctypes.CFUNCTYPE(None, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_int)
_STEP1 = _MODEL_DATA(("mj_step1", _LIBRARY))
_STEP2 = _MODEL_DATA(("mj_step2", _LIBRARY))
_FWD_ACCELERATION = _MODEL_DATA(("mj_fwdAcceleration", _LIBRARY))
_SOLVE_M = _SOLVE(("mj_solveM", _LIBRARY))

# MuJoCo's URDF options: keep every link a body, drop the visuals (no geometry at all).
_URDF_COMPILER = '<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="false"/></mujoco>'


def mujoco_spec(urdf_text: str) -> mujoco.MjSpec:
    """The MjSpec of the robot's URDF: free-floating base, no geometry, every link a body."""
    start = urdf_text.index("<robot")
    close = urdf_text.index(">", start) + 1
    spec = mujoco.MjSpec.from_string(urdf_text[:close] + _URDF_COMPILER + urdf_text[close:])
    root = spec.worldbody.first_body()
    root.add_freejoint()
    return spec


def compile_model(urdf_text: str, dt: float, gravity: float) -> mujoco.MjModel:
    """The MjModel the engine steps (see the module doc)."""
    spec = mujoco_spec(urdf_text)
    spec.option.timestep = dt
    spec.option.gravity = (0.0, 0.0, -gravity)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    # No contacts (no geometry either), and a diverging state is the world's to report, not reset.
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
        mujoco.mjtDisableBit.mjDSBL_AUTORESET
    )
    return spec.compile()


@njit(cache=True)
def _link_rows(
    xpos: np.ndarray,
    xquat: np.ndarray,
    cvel: np.ndarray,
    subtree_com: np.ndarray,
    bodies: np.ndarray,
    root: int,
    out: np.ndarray,
) -> None:
    """Link rows (see :mod:`.base`) of ``bodies`` from MuJoCo's kinematics: ``cvel`` is each body's
    spatial velocity [w; v] at the root subtree's CoM, so the CoM's velocity is v + w x (x - c)."""
    cx, cy, cz = subtree_com[root, 0], subtree_com[root, 1], subtree_com[root, 2]
    for r in range(bodies.shape[0]):
        b = bodies[r]
        px, py, pz = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        dx, dy, dz = px - cx, py - cy, pz - cz
        out[r, 0], out[r, 1], out[r, 2] = px, py, pz
        out[r, 3], out[r, 4], out[r, 5], out[r, 6] = xquat[b, 1], xquat[b, 2], xquat[b, 3], xquat[b, 0]
        out[r, 7] = cvel[b, 3] + (wy * dz - wz * dy)
        out[r, 8] = cvel[b, 4] + (wz * dx - wx * dz)
        out[r, 9] = cvel[b, 5] + (wx * dy - wy * dx)
        out[r, 10], out[r, 11], out[r, 12] = wx, wy, wz


@njit(cache=True)
def _add_point_forces(
    xfrc: np.ndarray,
    xipos: np.ndarray,
    face: int,
    torque: int,
    count: int,
    forces: np.ndarray,
    points: np.ndarray,
    links: np.ndarray,
    drill: int,
) -> None:
    """The substep kernel's forces (world frame, at world points) as wrenches at the bodies' CoMs."""
    for m in range(count + 2):
        if m == 0:
            if face == 0:
                continue
            b = drill
        elif m == 1:
            if torque != 0:
                xfrc[drill, 3] += forces[1, 0]
                xfrc[drill, 4] += forces[1, 1]
                xfrc[drill, 5] += forces[1, 2]
            continue
        else:
            b = links[m]
        fx, fy, fz = forces[m, 0], forces[m, 1], forces[m, 2]
        rx, ry, rz = points[m, 0] - xipos[b, 0], points[m, 1] - xipos[b, 1], points[m, 2] - xipos[b, 2]
        xfrc[b, 0] += fx
        xfrc[b, 1] += fy
        xfrc[b, 2] += fz
        xfrc[b, 3] += ry * fz - rz * fy
        xfrc[b, 4] += rz * fx - rx * fz
        xfrc[b, 5] += rx * fy - ry * fx


@njit(cache=True)
def _solve_free(a: np.ndarray, b: np.ndarray, state: np.ndarray, p: np.ndarray, bound: np.ndarray,
                free: np.ndarray, chol: np.ndarray, rhs: np.ndarray) -> None:  # fmt: skip
    """p on the bounds where ``state`` says so, and the rest from A_ff p_f = b_f - A_fc p_c
    (Cholesky: A = S M^-1 S^T is symmetric positive definite); no allocation."""
    n = b.shape[0]
    m = 0
    for i in range(n):
        if state[i] != 0:
            p[i] = state[i] * bound[i]
        else:
            free[m] = i
            m += 1
    for ii in range(m):
        i = free[ii]
        r = b[i]
        for j in range(n):
            if state[j] != 0:
                r -= a[i, j] * p[j]
        rhs[ii] = r
        for jj in range(ii + 1):
            s = a[i, free[jj]]
            for k in range(jj):
                s -= chol[ii, k] * chol[jj, k]
            chol[ii, jj] = math.sqrt(s) if ii == jj else s / chol[jj, jj]
    for ii in range(m):  # forward, then backward substitution
        r = rhs[ii]
        for k in range(ii):
            r -= chol[ii, k] * rhs[k]
        rhs[ii] = r / chol[ii, ii]
    for ii in range(m - 1, -1, -1):
        r = rhs[ii]
        for k in range(ii + 1, m):
            r -= chol[k, ii] * rhs[k]
        rhs[ii] = r / chol[ii, ii]
    for ii in range(m):
        p[free[ii]] = rhs[ii]


@njit(cache=True)
def _servo_impulses(
    minv: np.ndarray,
    dofs: np.ndarray,
    qpos_adr: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qacc0: np.ndarray,
    target: np.ndarray,
    target_velocity: np.ndarray,
    gains: np.ndarray,
    bound: np.ndarray,
    dt: float,
    work: np.ndarray,
    state: np.ndarray,
    qfrc_applied: np.ndarray,
    effort: np.ndarray,
) -> None:
    """The servos' impulses of this substep (the module doc's box QP, solved by an active set), as
    joint forces into ``qfrc_applied`` (zero elsewhere) and ``effort`` (per dof).

    ``minv`` rows: M^-1 e_j of each servoed dof j; ``gains`` rows kp, kd and 1 where the target
    position enters (0: the drill's velocity servo); ``bound``: F dt; ``work`` (2 n + 4, n) and
    ``state`` (2 n) scratch."""
    n = dofs.shape[0]
    a = work[:n]
    chol = work[n : 2 * n]
    b, p, rhs = work[2 * n], work[2 * n + 1], work[2 * n + 2]
    free = state[n:]
    for i in range(n):
        d = dofs[i]
        for j in range(n):
            a[i, j] = minv[j, d]
        v = qvel[d]
        kp, kd = gains[0, i], gains[1, i]
        goal = kd * target_velocity[i] + (1.0 - kd) * v
        if gains[2, i] != 0.0:
            goal += kp * (target[i] - qpos[qpos_adr[i]]) / dt
        b[i] = goal - (v + dt * qacc0[d])
        state[i] = 0  # active set: 0 free, +1 at the upper bound, -1 at the lower
    for _ in range(4 * n + 4):
        _solve_free(a, b, state, p, bound, free, chol, rhs)
        changed = False
        for i in range(n):  # free impulses beyond their bound: to the bound
            if state[i] == 0 and abs(p[i]) > bound[i]:
                state[i] = 1 if p[i] > 0.0 else -1
                changed = True
        if changed:
            continue
        worst, at = 0.0, -1  # a bound that holds an impulse the wrong way: release the worst
        for i in range(n):
            if state[i] != 0:
                g = -b[i]
                for j in range(n):
                    g += a[i, j] * p[j]
                wrong = g * state[i]  # at the upper bound the gradient must be <= 0
                if wrong > worst:
                    worst, at = wrong, i
        if at < 0:
            break
        state[at] = 0
    qfrc_applied[:] = 0.0
    for i in range(n):
        qfrc_applied[dofs[i]] = p[i] / dt
        effort[dofs[i]] = p[i] / dt


@njit(cache=True)
def _tick(
    step1, step2, fwd_acceleration, solve_m, model: int, data: int,
    xpos, xquat, cvel, subtree_com, xipos, xfrc, qpos, qvel, qacc_smooth, qfrc_applied,
    bodies, root, rows,
    targets, velocities, target, target_velocity, minv, unit, dofs, qpos_adr, gains, bound, work, state,
    effort, drill_dof,  dt,
    loads,
    link, geo, ws, n_pad, n_body, kin, depth, arc_y, arc_x, bore, bore_count, hint, frame, prm, ps,
    drill_row, point_link, out_force, out_point, out_link, face_normal, drill_link,
    gauge, gauge_first, gauge_spans, gauge_force_per_feed, gauge_drillability,
) -> float:  # fmt: skip
    """One tick's substeps as :meth:`MujocoEngine.step` and the world's substep do them, call for
    call (the same kernels, the same order of every sum): servo targets, the loads, the link rows, the
    substep kernels, the gauge's side cut of the swept bore (``bore`` is cut in place, as the world's
    loop cuts it), their wrenches, the servo solve, MuJoCo's step. Returns the drill's torque."""
    n = targets.shape[1]
    last = targets.shape[0] - 1
    for k in range(targets.shape[0]):
        for i in range(n):
            target[i] = targets[k, i]
            target_velocity[i] = velocities[k, i]
        for r in range(loads.shape[0]):
            b = int(loads[r, 0])
            xfrc[b, 0] += loads[r, 1]
            xfrc[b, 1] += loads[r, 2]
            xfrc[b, 2] += loads[r, 3]
        step1(model, data)
        _link_rows(xpos, xquat, cvel, subtree_com, bodies, root, rows)
        contacts = substep_kinematics(
            rows, link, geo, ws, n_pad, n_body, k == last, kin, depth, arc_y, arc_x, bore, bore_count,
            hint, frame,
        )  # fmt: skip
        face, torque, count = substep_forces(
            rows, kin, depth, arc_y, arc_x, contacts, link, geo, prm, ps, ws, n_pad, n_body, drill_row,
            effort[drill_dof], point_link, out_force, out_point, out_link, face_normal, frame,
        )  # fmt: skip
        if gauge and count:
            substep_gauge_cut(
                bore, bore_count, hint, frame, ps, gauge_first, gauge_spans, gauge_force_per_feed,
                gauge_drillability, ws[W_BIT_SPEED], dt,
            )  # fmt: skip
        if face or count:
            _add_point_forces(xfrc, xipos, face, torque, count, out_force, out_point, out_link, drill_link)
        qfrc_applied[:] = 0.0
        fwd_acceleration(model, data)
        solve_m(model, data, minv.ctypes.data, unit.ctypes.data, unit.shape[0])
        _servo_impulses(
            minv, dofs, qpos_adr, qpos, qvel, qacc_smooth, target, target_velocity, gains, bound, dt, work,
            state, qfrc_applied, effort,
        )  # fmt: skip
        step2(model, data)
        xfrc[:] = 0.0
    return effort[drill_dof]


class MujocoEngine(Engine):
    """The robot as one MuJoCo model (see the module doc)."""

    name = "mujoco"
    fused_tick = True

    def __init__(self, dt: float, gravity: float) -> None:
        super().__init__(dt, gravity)
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self._models: dict[str, mujoco.MjModel] = {}

    def reset(self) -> None:
        self.model = None
        self.data = None

    def load(
        self,
        urdf: Path,
        joint_names: Sequence[str],
        links: Sequence[str],
        initial: Mapping[str, float] | None = None,
        carried: CarriedState | None = None,
    ) -> None:
        text = Path(urdf).read_text()
        if text not in self._models:  # a reset reloads the same URDF: compile it once
            self._models[text] = compile_model(text, self.dt, self.gravity)
        m = self.model = self._models[text]
        d = self.data = mujoco.MjData(m)
        self._body = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(1, m.nbody)}
        self._base = m.body_rootid[self._body["bam_link"]]
        self._base_qpos = m.jnt_qposadr[m.body_jntadr[self._base]]
        self._base_dof = m.jnt_dofadr[m.body_jntadr[self._base]]
        joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]
        self._joint_qpos = np.array([m.jnt_qposadr[j] for j in joint_ids], dtype=np.int64)
        self._joint_dof = np.array([m.jnt_dofadr[j] for j in joint_ids], dtype=np.int64)
        self._joint_names = list(joint_names)
        self._rows_bodies = np.array([self._base] + [self._body[n] for n in links], dtype=np.int64)
        self._rows = np.zeros((len(links) + 1, ROW_WIDTH))
        self._effort = np.zeros(m.nv)
        q = self._base_qpos
        if carried is None:
            d.qpos[q : q + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
            for name, adr in zip(joint_names, self._joint_qpos, strict=True):
                d.qpos[adr] = initial[name]
        else:
            x, y, z, w = carried.base_orientation
            d.qpos[q : q + 3] = carried.base_position
            d.qpos[q + 3 : q + 7] = (w, x, y, z)
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, np.array([w, x, y, z]))
            dof = self._base_dof
            d.qvel[dof : dof + 3] = carried.base_linear_velocity
            d.qvel[dof + 3 : dof + 6] = rot.reshape(3, 3).T @ np.asarray(carried.base_angular_velocity)
            for name, adr, dof_j in zip(joint_names, self._joint_qpos, self._joint_dof, strict=True):
                d.qpos[adr], d.qvel[dof_j] = carried.joints[name]
        # MjData's arrays as numpy views, taken once (each attribute access makes a new view).
        self._qpos, self._qvel, self._qacc_smooth = d.qpos, d.qvel, d.qacc_smooth
        self._qfrc_applied, self._xfrc = d.qfrc_applied, d.xfrc_applied
        self._xpos, self._xquat, self._xipos = d.xpos, d.xquat, d.xipos
        self._cvel, self._subtree_com = d.cvel, d.subtree_com
        self._fresh = False
        self._drill_dof = -1
        self._servo_count = -1

    def link_ids(self, names: Sequence[str]) -> list[int]:
        return [self._body[n] for n in names]

    def _body_joint(self, joint: str) -> tuple[int, int]:
        j = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        return int(self.model.jnt_qposadr[j]), int(self.model.jnt_dofadr[j])

    def configure_servos(
        self, joints: Sequence[str], kp: Sequence[float], kd: Sequence[float], max_force: Sequence[float]
    ) -> None:
        adr = [self._body_joint(n) for n in joints]
        self._servo_count = len(joints)
        self._servo_qpos = np.array([a[0] for a in adr] + [0], dtype=np.int64)
        self._servo_dofs = np.array([a[1] for a in adr] + [0], dtype=np.int64)
        self._gains = np.array([[*kp, 0.0], [*kd, 1.0], [1.0] * len(joints) + [0.0]])
        n = len(joints) + 1
        self._work = np.zeros((2 * n + 4, n))
        self._state = np.zeros(2 * n, dtype=np.int64)
        self._bound = np.array([*max_force, 0.0]) * self.dt
        self._target = np.zeros(len(joints) + 1)
        self._target_velocity = np.zeros(len(joints) + 1)
        self._unit = np.zeros((len(joints) + 1, self.model.nv))
        self._minv = np.zeros_like(self._unit)
        self._place_drill()

    def _place_drill(self) -> None:
        """The drill is the servos' last row (a velocity servo: no position term)."""
        if self._drill_dof < 0 or self._servo_count < 0:
            return
        n = self._servo_count
        self._servo_dofs[n] = self._drill_dof
        self._target_velocity[n] = self._drill_velocity
        self._bound[n] = self._drill_torque * self.dt
        self._unit[:] = 0.0
        self._unit[np.arange(n + 1), self._servo_dofs] = 1.0

    def send_servos(self, targets: Sequence[float], velocities: Sequence[float]) -> None:
        n = self._servo_count
        self._target[:n] = targets
        self._target_velocity[:n] = velocities

    def set_drill(self, joint: str, velocity: float, max_torque: float) -> None:
        self._drill_velocity, self._drill_torque = float(velocity), float(max_torque)
        if self._drill_dof >= 0 and self._servo_count >= 0:  # every tick: the targets only
            n = self._servo_count
            self._target_velocity[n] = self._drill_velocity
            self._bound[n] = self._drill_torque * self.dt
            return
        self._drill_qpos, self._drill_dof = self._body_joint(joint)
        self._place_drill()

    def _forward(self) -> None:
        """Kinematics, velocities and the mass matrix's factor of the current state (once per state)."""
        if not self._fresh:
            mujoco.mj_step1(self.model, self.data)
            self._fresh = True

    def read_links(self) -> tuple[np.ndarray, float]:
        if not self._fresh:
            mujoco.mj_step1(self.model, self.data)
            self._fresh = True
        _link_rows(
            self._xpos, self._xquat, self._cvel, self._subtree_com, self._rows_bodies, self._base, self._rows
        )
        return self._rows, float(self._effort[self._drill_dof])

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
        self._forward()
        _add_point_forces(self._xfrc, self._xipos, face, torque, count, forces, points, links, drill_link)

    def apply_load(self, link: int, force: Sequence[float]) -> None:
        self._xfrc[link, :3] += force

    def step(self) -> None:
        m, d = self.model, self.data
        self._forward()
        # The free acceleration with this substep's wrenches (no actuators: qfrc_actuator stays 0).
        self._qfrc_applied.fill(0.0)
        mujoco.mj_fwdAcceleration(m, d)
        mujoco.mj_solveM(m, d, self._minv, self._unit)
        _servo_impulses(
            self._minv,
            self._servo_dofs,
            self._servo_qpos,
            self._qpos,
            self._qvel,
            self._qacc_smooth,
            self._target,
            self._target_velocity,
            self._gains,
            self._bound,
            self.dt,
            self._work,
            self._state,
            self._qfrc_applied,
            self._effort,
        )
        mujoco.mj_step2(m, d)
        self._xfrc.fill(0.0)
        self._fresh = False

    def run_tick(
        self, targets: np.ndarray, velocities: np.ndarray, arrays: tuple, loads: np.ndarray
    ) -> tuple[np.ndarray, float]:
        m, d = self.model, self.data
        torque = _tick(
            _STEP1, _STEP2, _FWD_ACCELERATION, _SOLVE_M, m._address, d._address,
            self._xpos, self._xquat, self._cvel, self._subtree_com, self._xipos, self._xfrc, self._qpos,
            self._qvel, self._qacc_smooth, self._qfrc_applied,
            self._rows_bodies, self._base, self._rows,
            targets, velocities, self._target, self._target_velocity, self._minv, self._unit,
            self._servo_dofs, self._servo_qpos, self._gains, self._bound, self._work, self._state,
            self._effort, self._drill_dof, self.dt,
            loads,
            *arrays,
        )  # fmt: skip
        self._fresh = False
        return self._rows, torque

    def joint_states(self) -> list[JointTuple]:
        positions = self._qpos[self._joint_qpos].tolist()
        velocities = self._qvel[self._joint_dof].tolist()
        efforts = self._effort[self._joint_dof].tolist()
        reaction = (0.0,) * 6
        return [(q, v, reaction, e) for q, v, e in zip(positions, velocities, efforts, strict=True)]

    def base_state(self) -> tuple[Vec3, Quat, Vec3, Vec3]:
        d = self.data
        q, v = self._base_qpos, self._base_dof
        w, x, y, z = d.qpos[q + 3 : q + 7]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, d.qpos[q + 3 : q + 7])
        angular = rot.reshape(3, 3) @ d.qvel[v + 3 : v + 6]
        return (
            tuple(d.qpos[q : q + 3].tolist()),
            (float(x), float(y), float(z), float(w)),
            tuple(d.qvel[v : v + 3].tolist()),
            tuple(angular.tolist()),
        )

    def link_poses(self, links: Sequence[int]) -> list[tuple[Vec3, Quat]]:
        self._forward()
        positions = self._xpos[links].tolist()
        quaternions = self._xquat[links].tolist()
        return [(tuple(p), (q[1], q[2], q[3], q[0])) for p, q in zip(positions, quaternions, strict=True)]

    def close(self) -> None:
        self.model = None
        self.data = None
        self._models.clear()
