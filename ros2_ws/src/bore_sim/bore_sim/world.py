"""PyBullet world of the bore propagator: the robot in its tunnel, the soil face, the contacts.

Pure core of the simulator (PyBullet DIRECT, numpy; no rclpy). Frames: tunnel frame = world,
REP 103, x along the tunnel axis toward the face, z up, gravity -z, origin on the tunnel axis at
the BAM base's start position. Every number comes from robot.yaml / gains.yaml.

What is modelled, per physics substep (all forces explicit, ``applyExternalForce``):

* **Pads on the wall.** Each pad is two contact points at +-pad_length/4 along the axis (the
  centroids of its two halves), each a :class:`PadContact` of half the pad's length and half its
  bristle stiffness and damping, so the pair gives the full pad's force (the Pereira force is linear
  in L) while an anchor resists pitch and yaw moments. Penetration = radial distance of the point
  from the tunnel axis minus the bore radius; normal force ``PadContact.normal_force`` with the
  impact velocity remembered by :class:`ImpactMemory`; friction by one :class:`StickSlipFriction`
  (2-D: axial, circumferential arc on the wall) per point.
* **Bodies on the wall.** Both ends of every module body (160 mm) are checked; a body beyond the
  bore is pushed back by the same Pereira law (a cylinder in a cylindrical bore, the very case the
  model was made for) with the body half-length as contact length, normal only; every tick with
  such a contact counts in ``body_wall_contact_ticks`` (a fault).
* **The bit in its bore.** The 190 mm bit fills the bore it cut: its rim takes the radial offset of
  its axis as penetration (same law, length drill_length/2 at each bit face). This supports the
  head; it is not a fault.
* **The soil face.** A flat rigid punch of the bit's diameter D on the soil: stiffness E* D
  (Sneddon). The face recedes only while the bit turns, at ``DrillingModel.feed_rate_for_force``
  of the face force at the current bit speed; a bit that does not turn meets a stiff wall. The
  face force resists the feed; ``DrillingModel.cutting_moment`` at the actual cut rate resists the
  rotation; the disturbance the paper describes (the rotating bit pushing a mass through
  non-linear contact) is a lateral force at the bit face, ``drilling.lateral_disturbance_ratio``
  times the face force, rotating with the bit angle (one per revolution).

Actuators: the six lead-screw joints are non-backdrivable, so they are position servos that
integrate the commanded joint velocity (POSITION_CONTROL with target velocity, max force from
robot.yaml): a hold command holds without drift. The drill is VELOCITY_CONTROL with the drill's
max torque. Commands are clamped to the motor speed times the ratio and to the joint limits.

Stability at 1 kHz (explicit external forces, semi-implicit Euler in Bullet). The stiffest terms:
pad normal stiffness dF/dδ ~ n F/δ ~ 1.5e5 N/m per point near 250 N per pad; bristles 2.5e5 N/m
per point; eight points on ~6 kg give omega ~ 600 rad/s, roll on the 0.095 m lever omega ~ 1000
rad/s: omega dt ~ 1 < 2. What limits it is the Pereira damping term: with the impact velocity
floored at 1 mm/s its damping coefficient F 0.56/v_imp reaches ~1e5 N s/m per point, and an
explicit damper on mass m is unstable beyond c dt/m = 2. The damping part of each normal force is
therefore limited to ``contact_damping_limit`` (default: 0.5 m_anchor / (4 dt), i.e. the four
points of the lightest anchor give c dt/m = 0.5). Static forces are the model's exactly.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pybullet as pb
from bore_control.config import Gains, RobotParams, load_gains

from bore_sim.dynamics.contact import ImpactMemoryBank, PadContact, StickSlipFrictionBank
from bore_sim.dynamics.drilling import DrillingModel
from bore_sim.urdf import JOINT_NAMES, RobotLayout, generate_urdf

MODULES: tuple[str, ...] = ("ehm", "dpm", "fam", "bpm", "bam")
MODULE_JOINTS: dict[str, tuple[str, ...]] = {
    "ehm": ("drill_joint",),
    "dpm": ("dpm_joint",),
    "fam": ("fam_pad_right_joint", "fam_pad_left_joint"),
    "bpm": ("bpm_joint",),
    "bam": ("bam_pad_right_joint", "bam_pad_left_joint"),
}
MODULE_LINKS: dict[str, str] = {
    "ehm": "ehm_link",
    "dpm": "dpm_link",
    "fam": "fam_link",
    "bpm": "bpm_link",
    "bam": "bam_link",
}
BODY_LINKS: tuple[str, ...] = (
    "bam_link",
    "bpm_link",
    "bpm_slider_link",
    "fam_link",
    "dpm_link",
    "dpm_slider_link",
    "ehm_link",
)
PAD_LINKS: tuple[str, ...] = (
    "fam_pad_right_link",
    "fam_pad_left_link",
    "bam_pad_right_link",
    "bam_pad_left_link",
)


_C1 = np.array([1, 2, 0])  # cross product w x r = w[:, _C1] r[:, _C2] - w[:, _C2] r[:, _C1]
_C2 = np.array([2, 0, 1])
_TANGENT = np.array([-1.0, 1.0])  # t = e_x x n = (-n_z, n_y) from n[::-1]


class SimulationDiverged(RuntimeError):
    """The physics produced a non-finite state."""


# --------------------------------------------------------------------------- plain state records


@dataclass
class JointStateData:
    name: tuple[str, ...]
    position: list[float]
    velocity: list[float]
    effort: list[float]


@dataclass
class AnchorStateData:
    module: str
    pad_position: list[float]
    pad_velocity: list[float]
    normal_force: list[float]
    axial_friction: list[float]
    lateral_friction: list[float]
    slipping: list[bool]
    axial_position: float


@dataclass
class PropulsionStateData:
    module: str
    position: float
    velocity: float
    actuator_force: float
    axial_position: float


@dataclass
class DrillStateData:
    speed: float
    cutting_torque: float
    motor_torque: float
    feed_force: float
    face_position: float
    feed_rate: float
    axial_position: float


@dataclass
class ModulePositionsData:
    ehm: float
    dpm: float
    fam: float
    bpm: float
    bam: float
    face: float
    lateral_offset: float


@dataclass
class WorldState:
    tick: int
    time: float
    joints: JointStateData
    ehm: DrillStateData
    dpm: PropulsionStateData
    fam: AnchorStateData
    bpm: PropulsionStateData
    bam: AnchorStateData
    positions: ModulePositionsData
    body_wall_contact: bool  # a module body touched the wall during this tick
    body_wall_contact_ticks: int


# --------------------------------------------------------------------------- command checking


@dataclass(frozen=True)
class CommandCheck:
    """Result of :func:`check_command`: velocities in the module's joint order, or None if rejected."""

    velocities: tuple[float, ...] | None
    rejected: bool = False
    clamped: bool = False
    reason: str = ""


def joint_speed_limits(robot: RobotParams) -> dict[str, float]:
    """Largest joint speed of every joint (motor speed times transmission ratio)."""
    t = robot.transmission
    pad = t.anchor_motor_max_speed * t.anchor_ratio
    pm = t.propulsion_motor_max_speed * t.propulsion_ratio
    return {
        "drill_joint": t.drill_motor_max_speed * t.drill_ratio,
        "dpm_joint": pm,
        "bpm_joint": pm,
        "fam_pad_right_joint": pad,
        "fam_pad_left_joint": pad,
        "bam_pad_right_joint": pad,
        "bam_pad_left_joint": pad,
    }


def check_command(
    module: str, joint_names: Sequence[str], joint_velocity: Sequence[float], limits: Mapping[str, float]
) -> CommandCheck:
    """Validate one VelocityCommand's content for ``module``.

    Rejected (never reaches the physics): unknown module, joint names that are not exactly the
    module's joints (any order, no duplicates), a length mismatch, NaN or inf. Clamped: a speed
    beyond the joint's limit (motor speed times ratio).
    """
    expected = MODULE_JOINTS.get(module)
    if expected is None:
        return CommandCheck(None, rejected=True, reason=f"unknown module {module!r}")
    names = tuple(joint_names)
    if len(names) != len(joint_velocity):
        return CommandCheck(
            None, rejected=True, reason=f"{len(names)} joint names but {len(joint_velocity)} velocities"
        )
    if len(names) != len(expected) or set(names) != set(expected):
        return CommandCheck(
            None, rejected=True, reason=f"joint names {list(names)}: expected {list(expected)}"
        )
    by_name = dict(zip(names, joint_velocity, strict=False))
    out: list[float] = []
    clamped = False
    for name in expected:
        v = float(by_name[name])
        if not math.isfinite(v):
            return CommandCheck(None, rejected=True, reason=f"{name} velocity {v!r} is not finite")
        lim = limits[name]
        if v > lim or v < -lim:
            v = lim if v > 0 else -lim
            clamped = True
        out.append(v)
    return CommandCheck(tuple(out), clamped=clamped, reason="clamped to the motor speed" if clamped else "")


# --------------------------------------------------------------------------- the world


def _quat_to_matrices(q: np.ndarray) -> np.ndarray:
    """(n, 4) xyzw quaternions -> (n, 3, 3) rotation matrices."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    r = np.empty((q.shape[0], 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - z * w)
    r[:, 0, 2] = 2 * (x * z + y * w)
    r[:, 1, 0] = 2 * (x * y + z * w)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - x * w)
    r[:, 2, 0] = 2 * (x * z - y * w)
    r[:, 2, 1] = 2 * (y * z + x * w)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


@dataclass
class _ContactPoints:
    """Static description of every analytic contact point (vectorised per substep)."""

    link: np.ndarray  # index into the fetched link-state rows
    offset: np.ndarray  # (n, 3) point in the link frame
    extra: np.ndarray  # (n,) radial distance from the point to the contacting surface along n
    nominal: np.ndarray  # (n, 2) nominal outward (y, z) direction, for the circumferential arc
    contact: list[PadContact] = field(default_factory=list)
    kind: list[str] = field(default_factory=list)  # "pad", "body", "bit"


class BoreWorld:
    """The robot in its tunnel; :meth:`step` advances one control tick."""

    def __init__(
        self,
        robot: RobotParams,
        *,
        physics_rate: float = 1000.0,
        control_rate: float = 100.0,
        gains: Gains | None = None,
        reference_feed_rate: float | None = None,
        youngs_modulus: float | None = None,
        initial_pad_travel: float | None = None,
        initial_joint_positions: Mapping[str, float] | None = None,
        disturbance: bool = True,
        contact_damping_limit: float | None = None,
        face_gap: float = 0.0,
    ) -> None:
        if not (math.isfinite(physics_rate) and physics_rate > 0):
            raise ValueError(f"physics_rate = {physics_rate!r}: out of range, valid range (0, inf) Hz")
        if not (math.isfinite(control_rate) and 0 < control_rate <= physics_rate):
            raise ValueError(f"control_rate = {control_rate!r}: out of range, valid range (0, physics_rate]")
        ratio = physics_rate / control_rate
        substeps = round(ratio)
        if abs(ratio - substeps) > 1e-9 * ratio:
            raise ValueError(
                f"physics_rate / control_rate = {ratio!r}: must be an integer number of substeps"
            )
        self.robot = robot
        self.gains = gains if gains is not None else load_gains()
        self.physics_rate = float(physics_rate)
        self.control_rate = float(control_rate)
        self.substeps = substeps
        self.dt = 1.0 / self.physics_rate
        self.tick_dt = 1.0 / self.control_rate
        self.layout = RobotLayout.from_params(robot)
        self.contact = PadContact.from_params(robot, youngs_modulus)
        self.drilling = DrillingModel.from_params(
            robot, self.gains.gait.mission_feed_rate if reference_feed_rate is None else reference_feed_rate
        )
        self.face_stiffness = (
            self.contact.youngs_modulus * robot.geometry.drill_diameter
        )  # Sneddon flat punch
        self.disturbance_ratio = robot.drilling.lateral_disturbance_ratio if disturbance else 0.0
        m_anchor = min(
            robot.fam.body_mass + 2 * robot.fam.pad_mass, robot.bam.body_mass + 2 * robot.bam.pad_mass
        )
        self.contact_damping_limit = (
            0.5 * m_anchor / (4.0 * self.dt)
            if contact_damping_limit is None
            else float(contact_damping_limit)
        )
        c_t = 0.5 * self.contact.friction_damping  # per contact point (half a pad)
        self._friction_velocity_scale = min(1.0, self.contact_damping_limit / c_t) if c_t > 0 else 1.0
        self.speed_limits = joint_speed_limits(robot)
        if initial_pad_travel is None:
            initial_pad_travel = self.pad_travel_for_force(self.gains.gait.anchoring_force)
        self._initial = {name: 0.0 for name in JOINT_NAMES}
        for name in JOINT_NAMES:
            if "pad" in name:
                self._initial[name] = float(initial_pad_travel)
        self._initial["dpm_joint"] = robot.dpm.stroke_min
        self._initial["bpm_joint"] = robot.bpm.stroke_min
        for name, value in (initial_joint_positions or {}).items():
            if name not in self._initial:
                raise ValueError(f"initial joint {name!r}: unknown, valid joints {list(JOINT_NAMES)}")
            self._initial[name] = float(value)
        self._limits = self._joint_limits()
        for name, value in self._initial.items():
            lo, hi = self._limits[name]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(
                    f"initial position of {name} = {value!r}: out of range, valid range [{lo:g}, {hi:g}]"
                )
        if not (math.isfinite(face_gap) and face_gap >= 0.0):
            raise ValueError(f"face_gap = {face_gap!r}: out of range, valid range [0, inf) m")
        self.face_gap = float(face_gap)
        self._loads: dict[int, tuple[float, float, float]] = {}
        self._tmp = tempfile.TemporaryDirectory(prefix="bore_world_")
        self._urdf = Path(self._tmp.name) / "bore_propagator.urdf"
        self._urdf.write_text(generate_urdf(robot))
        self._client = pb.connect(pb.DIRECT)
        self._build_points()
        self.reset()

    # ------------------------------------------------------------------ set-up

    def pad_travel_for_force(self, force: float) -> float:
        """Pad travel at which the static normal force of a pad is ``force`` (bisection on the model)."""
        lo, hi = 0.0, self.robot.fam.stroke_max - self.contact.clearance
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if self.contact.elastic_force(mid) < force:
                lo = mid
            else:
                hi = mid
        return self.contact.clearance + 0.5 * (lo + hi)

    def _joint_limits(self) -> dict[str, tuple[float, float]]:
        r = self.robot
        lim = {
            "drill_joint": (-math.inf, math.inf),
            "dpm_joint": (r.dpm.stroke_min, r.dpm.stroke_max),
            "bpm_joint": (r.bpm.stroke_min, r.bpm.stroke_max),
        }
        for m in ("fam", "bam"):
            a = r.anchor(m)
            lim[f"{m}_pad_right_joint"] = (a.stroke_min, a.stroke_max)
            lim[f"{m}_pad_left_joint"] = (a.stroke_min, a.stroke_max)
        return lim

    def _build_points(self) -> None:
        lay = self.layout
        self._fetch_links = list(PAD_LINKS) + list(BODY_LINKS[1:]) + ["drill_link"]  # bam_link is the base
        rows = {name: i + 1 for i, name in enumerate(self._fetch_links)}
        rows["bam_link"] = 0
        link, offset, extra, nominal, contacts, kinds = [], [], [], [], [], []
        half_pad = replace(
            self.contact,
            length=0.5 * self.contact.length,
            friction_stiffness=0.5 * self.contact.friction_stiffness,
            friction_damping=0.5 * self.contact.friction_damping,
        )
        q = 0.25 * lay.pad_length
        for name in PAD_LINKS:
            sign = -1.0 if "right" in name else 1.0
            for dx in (-q, q):
                link.append(rows[name])
                offset.append((dx, sign * 0.5 * lay.pad_thickness, 0.0))
                extra.append(0.0)
                nominal.append((sign, 0.0))
                contacts.append(half_pad)
                kinds.append("pad")
        self.n_pad_points = len(link)
        for name in BODY_LINKS:
            h = lay.half_lengths[name]
            body = replace(self.contact, length=h)
            for dx in (-h, h):
                link.append(rows[name])
                offset.append((dx, 0.0, 0.0))
                extra.append(lay.module_radius)
                nominal.append((0.0, 0.0))
                contacts.append(body)
                kinds.append("body")
        self.n_body_points = len(link) - self.n_pad_points
        h = lay.half_lengths["drill_link"]
        bit = replace(self.contact, length=h)
        for dx in (-h, h):
            link.append(rows["drill_link"])
            offset.append((dx, 0.0, 0.0))
            extra.append(lay.bore_radius)
            nominal.append((0.0, 0.0))
            contacts.append(bit)
            kinds.append("bit")
        self._pts = _ContactPoints(
            np.array(link),
            np.array(offset, dtype=float),
            np.array(extra, dtype=float),
            np.array(nominal, dtype=float),
            contacts,
            kinds,
        )
        self._rows = rows
        self._li = self._pts.link.tolist()
        self._ox = self._pts.offset[:, 0].tolist()
        self._oy = self._pts.offset[:, 1].tolist()
        self._extra = self._pts.extra.tolist()
        self._nominal = [tuple(v) for v in self._pts.nominal.tolist()]
        # Per-point arrays of the vectorised pass; every point's model is self.contact with its own
        # length (same clearance, E*, restitution, floor), so one vectorised call serves them all.
        self._p_len = np.array([m.length for m in contacts])
        self._half_pad = half_pad
        self._p_ox = self._pts.offset[:, :1].copy()  # (n, 1)
        self._p_oy = self._pts.offset[:, 1:2].copy()
        self._p_e = self._pts.extra[:, None].copy()
        self._p_extra_in = self._pts.extra - lay.bore_radius
        n0 = self._pts.nominal[: self.n_pad_points]
        self._p_n0y, self._p_n0z = n0[:, 0].copy(), n0[:, 1].copy()
        # Rotation columns [R00 R10 R20 R01 R11 R21] = const + (q (x) q).ravel() @ map, per link.
        rot = np.zeros((16, 6))
        const = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
        x, y, z, w = 0, 1, 2, 3
        terms = (
            {(y, y): -2.0, (z, z): -2.0},  # R00 = 1 - 2(yy + zz)
            {(x, y): 2.0, (z, w): 2.0},  # R10 = 2(xy + zw)
            {(x, z): 2.0, (y, w): -2.0},  # R20 = 2(xz - yw)
            {(x, y): 2.0, (z, w): -2.0},  # R01 = 2(xy - zw)
            {(x, x): -2.0, (z, z): -2.0},  # R11 = 1 - 2(xx + zz)
            {(y, z): 2.0, (x, w): 2.0},  # R21 = 2(yz + xw)
        )
        for col, t in enumerate(terms):
            for (i, j), coef in t.items():
                rot[4 * i + j, col] = coef
        self._rot_map, self._rot_const = rot, const
        self._drill_row = rows["drill_link"]
        self._bit_half = lay.half_lengths["drill_link"]
        self._geometry_map = self._make_geometry_map()
        self._ones = np.ones((len(self._fetch_links) + 1, 1))

    def _make_geometry_map(self) -> np.ndarray:
        """Linear map from per-link features [1, y, z, q (x) q] to the (y, z) of every contact point.

        A point at link-frame offset (ox, oy, 0) has y = c_y + ox R10 + oy R11 and z = c_z + ox R20 +
        oy R21, and the rotation entries are quadratic forms of the quaternion (x, y, z, w).
        """
        nf = 19
        n_rows = len(self._fetch_links) + 1
        out = np.zeros((2 * len(self._li), n_rows * nf))

        def qq(i: int, j: int) -> int:
            return 3 + 4 * i + j

        x, y, z, w = 0, 1, 2, 3
        # R10 = 2(xy + zw), R11 = 1 - 2(xx + zz), R20 = 2(xz - yw), R21 = 2(yz + xw)
        r10 = {qq(x, y): 2.0, qq(z, w): 2.0}
        r11 = {0: 1.0, qq(x, x): -2.0, qq(z, z): -2.0}
        r20 = {qq(x, z): 2.0, qq(y, w): -2.0}
        r21 = {qq(y, z): 2.0, qq(x, w): 2.0}
        for k, (row, ox, oy) in enumerate(zip(self._li, self._ox, self._oy, strict=False)):
            base = row * nf
            out[2 * k, base + 1] = 1.0
            out[2 * k + 1, base + 2] = 1.0
            for col, coef in r10.items():
                out[2 * k, base + col] += ox * coef
            for col, coef in r11.items():
                out[2 * k, base + col] += oy * coef
            for col, coef in r20.items():
                out[2 * k + 1, base + col] += ox * coef
            for col, coef in r21.items():
                out[2 * k + 1, base + col] += oy * coef
        return out

    def reset(self) -> None:
        """Back to the initial state (a fresh PyBullet world: bit-identical reruns)."""
        c = self._client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0.0, 0.0, -self.robot.gravity, physicsClientId=c)
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=c)
        self._body = pb.loadURDF(
            str(self._urdf),
            basePosition=(0.0, 0.0, 0.0),
            useFixedBase=False,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        b = self._body
        names = {}
        for i in range(pb.getNumJoints(b, physicsClientId=c)):
            info = pb.getJointInfo(b, i, physicsClientId=c)
            names[info[12].decode()] = i
            names[info[1].decode()] = i
        self._link_index = {name: names[name] for name in self._fetch_links}
        self._fetch_indices = [self._link_index[n] for n in self._fetch_links]
        self._joint_index = [names[n] for n in JOINT_NAMES]
        self._drill_link = self._link_index["drill_link"]
        self._pt_link = [-1 if row == 0 else self._link_index[self._fetch_links[row - 1]] for row in self._li]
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
        for name, j in zip(JOINT_NAMES, self._joint_index, strict=False):
            pb.resetJointState(b, j, self._initial[name], 0.0, physicsClientId=c)
        # Motors: disable the default velocity motors, then our servos.
        t = self.robot.transmission
        self._servo_names = [n for n in JOINT_NAMES if n != "drill_joint"]
        self._servo_index = [self._joint_index[JOINT_NAMES.index(n)] for n in self._servo_names]
        self._servo_force = [
            t.anchor_max_force if "pad" in n else t.propulsion_max_force for n in self._servo_names
        ]
        self._servo_lo = np.array([self._limits[n][0] for n in self._servo_names])
        self._servo_hi = np.array([self._limits[n][1] for n in self._servo_names])
        self._servo_target = np.array([self._initial[n] for n in self._servo_names])
        self._servo_lead = np.array([self.speed_limits[n] * self.tick_dt for n in self._servo_names])
        self._drill_index = self._joint_index[JOINT_NAMES.index("drill_joint")]
        self._drill_torque = t.drill_max_torque
        pb.setJointMotorControl2(
            b,
            self._drill_index,
            pb.VELOCITY_CONTROL,
            targetVelocity=0.0,
            force=self._drill_torque,
            physicsClientId=c,
        )
        self._servo_velocity = np.zeros(len(self._servo_names))
        self._servo_sent: tuple[list[float], list[float]] | None = None
        self._apply_servos(force=True)
        # Contact memories.
        n = len(self._pts.kind)
        self._impact = ImpactMemoryBank(n)
        self._friction = StickSlipFrictionBank(self._half_pad, self.n_pad_points, dims=2)
        self._in_contact = np.zeros(n, dtype=bool)
        self._any_contact = False
        self._fn = np.zeros(n)
        self._ft = np.zeros((n, 2))  # (axial, circumferential) friction per point
        self._fz = np.zeros(n)  # world z component of the friction force
        self._slip = np.zeros(n, dtype=bool)
        # Face and bookkeeping.
        self.tick = 0
        self._body_contact_ticks = 0
        self._body_contact_now = False
        self._lateral_offset = 0.0
        self._feed_force = 0.0
        self._cut_rate = 0.0
        self._cutting_moment = 0.0
        tip = pb.getLinkState(
            b, self._link_index["drill_link"], computeForwardKinematics=1, physicsClientId=c
        )
        self.face_position = tip[0][0] + self.layout.half_lengths["drill_link"] + self.face_gap
        self._loads = {}
        self.initial_face_position = self.face_position

    @property
    def time(self) -> float:
        return self.tick * self.tick_dt

    @property
    def body_wall_contact_ticks(self) -> int:
        return self._body_contact_ticks

    def close(self) -> None:
        if self._client is not None and pb.isConnected(self._client):
            pb.disconnect(self._client)
        self._client = None
        self._tmp.cleanup()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ stepping

    def _apply_servos(self, force: bool = False) -> None:
        """Send the servo targets to PyBullet, unless they equal the last ones sent (a no-op)."""
        sent = (self._servo_target.tolist(), self._servo_velocity.tolist())
        if sent == self._servo_sent and not force:
            return
        self._servo_sent = sent
        pb.setJointMotorControlArray(
            self._body,
            self._servo_index,
            pb.POSITION_CONTROL,
            targetPositions=sent[0],
            targetVelocities=sent[1],
            forces=self._servo_force,
            positionGains=[0.2] * len(self._servo_index),
            velocityGains=[1.0] * len(self._servo_index),
            physicsClientId=self._client,
        )

    def step(self, joint_velocity_commands: Mapping[str, Sequence[float]] | None = None) -> None:
        """Advance one control tick with the modules' joint velocities (missing module: hold).

        ``joint_velocity_commands[module]`` lists the velocities in ``MODULE_JOINTS[module]``
        order. Values are clamped to the joint speed limits; non-finite values are treated as hold
        (the node rejects them before they get here).
        """
        cmd = {name: 0.0 for name in JOINT_NAMES}
        for module, values in (joint_velocity_commands or {}).items():
            for name, v in zip(MODULE_JOINTS[module], values, strict=False):
                v = float(v)
                if math.isfinite(v):
                    lim = self.speed_limits[name]
                    cmd[name] = min(lim, max(-lim, v))
        c = self._client
        b = self._body
        # Servo targets: integrate per substep, kept within limits and a tick's travel of the joint.
        positions = np.array([s[0] for s in pb.getJointStates(b, self._servo_index, physicsClientId=c)])
        vel = np.array([cmd[n] for n in self._servo_names])
        at_lo = (self._servo_target <= self._servo_lo) & (vel < 0)
        at_hi = (self._servo_target >= self._servo_hi) & (vel > 0)
        vel[at_lo | at_hi] = 0.0
        self._servo_velocity = vel
        self._servo_target = np.clip(
            self._servo_target, positions - self._servo_lead, positions + self._servo_lead
        )
        pb.setJointMotorControl2(
            b,
            self._drill_index,
            pb.VELOCITY_CONTROL,
            targetVelocity=cmd["drill_joint"],
            force=self._drill_torque,
            physicsClientId=c,
        )
        self._body_contact_now = False
        lo, hi = self._servo_lo, self._servo_hi
        dt = self.dt
        moving = bool(vel.any())
        last = self.substeps - 1
        for k in range(self.substeps):
            if moving or k == 0:  # a held servo's target stays put after the first clip
                target = np.minimum(np.maximum(self._servo_target + vel * dt, lo), hi)
                if moving:
                    stopped = ((target >= hi) & (vel > 0)) | ((target <= lo) & (vel < 0))
                    if stopped.any():
                        vel = np.where(stopped, 0.0, vel)
                        self._servo_velocity = vel
                        moving = bool(vel.any())
                self._servo_target = target
                self._apply_servos()
            self._apply_contact_forces(k == last)
            pb.stepSimulation(physicsClientId=c)
        if self._body_contact_now:
            self._body_contact_ticks += 1
        self.tick += 1

    def set_external_load(self, link: str, force: Sequence[float] | None) -> None:
        """A constant world-frame force (N) at ``link``'s CoM every substep (tests); None clears it."""
        index = -1 if link == "bam_link" else self._link_index.get(link)
        if index is None:
            raise ValueError(f"link {link!r}: unknown, valid links bam_link, {', '.join(self._link_index)}")
        if force is None:
            self._loads.pop(index, None)
        else:
            self._loads[index] = tuple(float(f) for f in force)

    def _apply_contact_forces(self, last: bool = True) -> None:
        """Explicit forces of this substep: test loads, soil face, wall contacts (one numpy pass).

        ``last``: the tick's last substep, where the message-level lateral offset is taken.
        """
        c = self._client
        b = self._body
        apply = pb.applyExternalForce
        frame = pb.WORLD_FRAME
        for index, load in self._loads.items():
            if index == -1:
                at = pb.getBasePositionAndOrientation(b, physicsClientId=c)[0]
            else:
                at = pb.getLinkState(b, index, physicsClientId=c)[0]
            apply(b, index, load, at, frame, physicsClientId=c)
        base_pos, base_orn = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        base_v, base_w = pb.getBaseVelocity(b, physicsClientId=c)
        states = pb.getLinkStates(b, self._fetch_indices, 1, 1, physicsClientId=c)
        rows = [base_pos + base_orn + base_v + base_w] + [s[0] + s[1] + s[6] + s[7] for s in states]
        a = np.array(rows)
        q = a[:, 3:7]
        rot = (q[:, :, None] * q[:, None, :]).reshape(-1, 16) @ self._rot_map
        rot += self._rot_const
        # Every contact point on its link's axis: position p, velocity v + w x (p - c).
        g = self._pts.link
        ap = a[g]
        rp = rot[g]
        ro = rp[:, :3] * self._p_ox + rp[:, 3:] * self._p_oy
        p = ap[:, :3] + ro
        w = ap[:, 10:13]
        v = ap[:, 7:10] + (w[:, _C1] * ro[:, _C2] - w[:, _C2] * ro[:, _C1])
        yz = p[:, 1:]
        r = np.hypot(yz[:, 0], yz[:, 1])
        depth = r + self._p_extra_in
        if last:
            self._lateral_offset = float(r[self.n_pad_points :].max())
        dt = self.dt
        # ---- soil face and drilling (on the bit, every substep)
        d = rows[self._drill_row]
        dx_, dy_, dz_, dw_ = d[3], d[4], d[5], d[6]
        axis = (
            1.0 - 2.0 * (dy_ * dy_ + dz_ * dz_),
            2.0 * (dx_ * dy_ + dz_ * dw_),
            2.0 * (dx_ * dz_ - dy_ * dw_),
        )
        h = self._bit_half
        tip = (d[0] + h * axis[0], d[1] + h * axis[1], d[2] + h * axis[2])
        speed = pb.getJointState(b, self._drill_index, physicsClientId=c)[1]
        indent = tip[0] - self.face_position
        force = self.face_stiffness * indent if indent > 0.0 else 0.0
        cut = self.drilling.feed_rate_for_force(force, speed) if force > 0.0 else 0.0
        moment = self.drilling.cutting_moment(cut, speed) if cut > 0.0 else 0.0
        self._feed_force = force
        self._cut_rate = cut
        self._cutting_moment = moment
        self.face_position += cut * dt
        drill_link = self._drill_link
        if force > 0.0:
            fx, fy, fz = -force * axis[0], -force * axis[1], -force * axis[2]
            if self.disturbance_ratio > 0.0:
                # Lateral load rotating with the bit: along the bit's own y axis (which turns with it).
                lat = self.disturbance_ratio * force
                ux = 2.0 * (dx_ * dy_ - dz_ * dw_)
                uy = 1.0 - 2.0 * (dx_ * dx_ + dz_ * dz_)
                uz = 2.0 * (dy_ * dz_ + dx_ * dw_)
                fx, fy, fz = fx + lat * ux, fy + lat * uy, fz + lat * uz
            apply(b, drill_link, (fx, fy, fz), tip, frame, physicsClientId=c)
            if moment > 0.0:
                m = -moment if speed > 0.0 else moment
                pb.applyExternalTorque(
                    b, drill_link, (m * axis[0], m * axis[1], m * axis[2]), frame, physicsClientId=c
                )
        # ---- wall contacts: points touching now or until the last substep (all points at once;
        # the untouched ones come out with zero force and unchanged state)
        touching = depth > 0.0
        hit = touching.nonzero()[0].tolist()
        if not hit and not self._any_contact:
            return
        n = yz / np.maximum(r, 1e-12)[:, None]  # outward unit normal (y, z)
        rate = v[:, 1] * n[:, 0] + v[:, 2] * n[:, 1]
        impact = self._impact.update(depth, rate)
        model = self.contact
        elastic, damping = model.normal_force_parts(depth, rate, impact, self._p_len)
        damping -= elastic
        limit = self.contact_damping_limit * np.abs(rate)
        fn = np.maximum(elastic + np.minimum(np.maximum(damping, -limit), limit), 0.0)
        f = np.empty((len(depth), 3))
        f[:, 0] = 0.0
        np.multiply(n, -fn[:, None], out=f[:, 1:])
        k = self.n_pad_points
        active_p = touching[:k] | self._in_contact[:k]
        # A point that touches again starts a fresh bristle at its new position: the anchor left
        # where it last lost contact would otherwise kick the pad back toward that spot.
        self._friction.has_anchor[touching[:k] & ~self._in_contact[:k]] = False
        if np.count_nonzero(active_p):
            # Pads: friction on the wall, tangent t = e_x x n, arc from the pad's nominal direction.
            qy_, qz_ = yz[:k, 0], yz[:k, 1]
            n0y, n0z = self._p_n0y, self._p_n0z
            arc = self.layout.bore_radius * np.arctan2(n0y * qz_ - n0z * qy_, n0y * qy_ + n0z * qz_)
            t = n[:k, ::-1] * _TANGENT
            vp = v[:k]
            x_t = np.empty((k, 2))
            x_t[:, 0] = p[:k, 0]
            x_t[:, 1] = arc * touching[:k]
            v_t = np.empty((k, 2))
            v_t[:, 0] = vp[:, 0]
            v_t[:, 1] = vp[:, 1] * t[:, 0] + vp[:, 2] * t[:, 1]
            v_t *= self._friction_velocity_scale
            ft, slip = self._friction.update(x_t, v_t, fn[:k], dt, active_p)
            f[:k, 0] = ft[:, 0]
            ftz = ft[:, 1:] * t
            f[:k, 1:] += ftz
            self._ft[:k] = ft
            self._fz[:k] = ftz[:, 1]
            self._slip[:k] = slip & touching[:k]
        self._in_contact = touching
        self._any_contact = bool(hit)
        self._fn = fn
        if not hit:
            return
        if not self._body_contact_now and np.count_nonzero(touching[k : k + self.n_body_points]):
            self._body_contact_now = True
        at = p
        at[:, 1:] += self._p_e * n  # on the surface that touches the wall
        forces = f.tolist()
        points = at.tolist()
        links = self._pt_link
        for i in hit:
            apply(b, links[i], forces[i], points[i], frame, physicsClientId=c)

    # ------------------------------------------------------------------ state

    def joint_states(self) -> JointStateData:
        states = pb.getJointStates(self._body, self._joint_index, physicsClientId=self._client)
        return JointStateData(
            JOINT_NAMES, [s[0] for s in states], [s[1] for s in states], [s[3] for s in states]
        )

    def module_states(self) -> WorldState:
        """All module states after the last tick, as plain dataclasses mirroring bore_msgs."""
        c = self._client
        b = self._body
        joints = self.joint_states()
        jp = dict(zip(JOINT_NAMES, joints.position, strict=False))
        jv = dict(zip(JOINT_NAMES, joints.velocity, strict=False))
        je = dict(zip(JOINT_NAMES, joints.effort, strict=False))
        base = pb.getBasePositionAndOrientation(b, physicsClientId=c)[0]
        idx = [self._link_index[MODULE_LINKS[m]] for m in ("ehm", "dpm", "fam", "bpm")]
        links = pb.getLinkStates(b, idx, physicsClientId=c)
        x = {
            "ehm": links[0][0][0],
            "dpm": links[1][0][0],
            "fam": links[2][0][0],
            "bpm": links[3][0][0],
            "bam": base[0],
        }

        def anchor(module: str, first: int) -> AnchorStateData:
            s = slice(first, first + 4)
            fn = self._fn[s]
            ft = self._ft[s]
            fz = self._fz[s]
            sl = self._slip[s]
            right, left = f"{module}_pad_right_joint", f"{module}_pad_left_joint"
            return AnchorStateData(
                module,
                [jp[right], jp[left]],
                [jv[right], jv[left]],
                [float(fn[0] + fn[1]), float(fn[2] + fn[3])],
                [float(ft[0, 0] + ft[1, 0]), float(ft[2, 0] + ft[3, 0])],
                [float(fz[0] + fz[1]), float(fz[2] + fz[3])],
                [bool(sl[0] or sl[1]), bool(sl[2] or sl[3])],
                x[module],
            )

        def prop(module: str) -> PropulsionStateData:
            j = f"{module}_joint"
            return PropulsionStateData(module, jp[j], jv[j], je[j], x[module])

        ehm = DrillStateData(
            jv["drill_joint"],
            self._cutting_moment,
            je["drill_joint"],
            self._feed_force,
            self.face_position,
            self._cut_rate,
            x["ehm"],
        )
        positions = ModulePositionsData(
            x["ehm"], x["dpm"], x["fam"], x["bpm"], x["bam"], self.face_position, self._lateral_offset
        )
        return WorldState(
            self.tick,
            self.time,
            joints,
            ehm,
            prop("dpm"),
            anchor("fam", 0),
            prop("bpm"),
            anchor("bam", 4),
            positions,
            self._body_contact_now,
            self._body_contact_ticks,
        )
