"""The world of the bore propagator: the robot in its tunnel, the soil face, the contacts.

Pure core of the simulator (numpy; no rclpy; the multibody engine behind :mod:`bore_sim.engines`:
PyBullet DIRECT by default, or MuJoCo, plant.yaml ``world.engine``). Frames: tunnel frame = world,
REP 103, x along the tunnel axis toward the face, z up, gravity -z, origin on the tunnel axis at
the BAM base's start position. Every number comes from robot.yaml (bore_description) and
plant.yaml (:mod:`bore_sim.plant`: soil, cutting law, damping bound); the caller gives the initial
pad force (the gait's anchoring force), so the plant reads no controller parameter.

What is modelled, per physics substep (all forces explicit wrenches; the laws are
:mod:`bore_sim.dynamics.substep`'s kernels, this module steps the engine and applies what they return):

* **The tunnel** (plant.yaml ``tunnel:``, :mod:`bore_sim.dynamics.bore_path`): the bore's cut
  cross-sections, straight along x from a metre behind the BAM base to the face; with ``swept`` a
  section at the bit's tip along its axis per ``section_spacing`` of face advance. Every wall contact
  below is measured against the nearest section: "radial" is the distance from that section's axis,
  "axial" along it; the face's normal is the last section's axis. Gravity stays -z.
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
  such a contact counts in ``body_wall_contact_ticks`` (a fault). Its friction is the pads' bristle
  law with ``soil.body_friction_coefficient`` (hull on soil).
* **The bit in its bore.** The 190 mm bit fills the bore it cut: its rim takes the radial offset of
  its axis as penetration (same law, length drill_length/2 at each bit face). This supports the
  head; it is not a fault. In the swept bore a turning bit's rim cuts the wall it is pressed on
  (``tunnel.gauge_drillability``: :func:`~bore_sim.dynamics.substep.substep_gauge_cut`).
* **The soil face.** (With ``drilling.face_sliding_mass`` > 0, the paper's Unity scene instead: a
  block of that mass in front of the bit, sliding forward on the tunnel floor with Coulomb friction
  ``drilling.face_sliding_friction`` when the bit pushes it harder than that friction, cutting
  nothing.) A flat rigid punch of the bit's diameter D on the soil: stiffness E* D
  (Sneddon). The face recedes only while the bit turns forward relative to the soil (its angular
  velocity in the tunnel frame, not the drill joint's speed relative to the EHM), at the Sandvik
  feed rate of the face force at that speed (:func:`~bore_sim.dynamics.drilling.cutting_load_point`);
  a bit that stands or turns backwards does not cut. With ``face.law: elastic`` it meets a stiff
  wall; with ``elastoplastic`` (the default) only ``face.elastic_indentation`` delta_e of its
  indentation is recoverable: the rest gives way permanently at the rate 1/``face.relaxation_time``
  times the bit's standstill (1 - the cutting moment's engagement), so a stopped bit held against the
  face sees its force decay to the elastic part E* D delta_e, and unloading follows the elastic
  branch (the face does not come back). Under a turning bit the cut is the face's failure and the
  law is the Sandvik one alone, so drilling is unchanged. The face force resists
  the feed; the cutting moment, M_0 = F D / (2000 sin kappa_r) regularised below
  ``drilling.moment_regularisation_speed`` and taken implicitly, resists the rotation (continuous
  through zero speed, never driving the bit); the disturbance the paper describes (the rotating bit
  pushing a mass through non-linear contact) is a lateral force at the bit face,
  ``drilling.lateral_disturbance_ratio`` times the face force times the moment's engagement (0 on a
  stopped bit), rotating with the bit angle (one per revolution). k_c is the soil's
  (``drilling.reference_feed_rate``), not the gait's.

Actuators: the six lead-screw joints are non-backdrivable, so they are position servos that
integrate the commanded joint velocity (POSITION_CONTROL with target velocity, max force from
robot.yaml): a hold command holds without drift. A PM with ``independent`` screws is commanded per
screw; the servo plan integrates the three lengths and drives the URDF's serial tilt chain (extension,
yaw, pitch) to the plate pose they fix (docs/DESIGN.md, the propulsion modules' three screws).
The drill is VELOCITY_CONTROL with the drill's max torque. Commands are clamped to the motor speed
times the ratio and to the joint limits.

Stability at 1 kHz (explicit external forces, semi-implicit Euler in Bullet). The stiffest terms:
pad normal stiffness dF/dδ ~ n F/δ ~ 1.5e5 N/m per point near 250 N per pad; bristles 2.5e5 N/m
per point; eight points on ~6 kg give omega ~ 600 rad/s, roll on the 0.095 m lever omega ~ 1000
rad/s: omega dt ~ 1 < 2. What limits it is the Pereira damping term: with the impact velocity
floored at 1 mm/s its damping coefficient F 0.56/v_imp reaches ~1e5 N s/m per point, and an
explicit damper on mass m is unstable beyond c dt/m = 2. The damping part of each normal force,
and the bristle damping, are therefore limited to ``contact_damping_limit`` (default:
``world.damping_stability_ratio`` m_anchor / (4 dt), i.e. the four points of the lightest anchor
give c dt/m = 0.5); ``BoreWorld.damping_report`` states the limits against the file's values.
Static forces are the model's exactly.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from bore_description.params import RobotParams
from bore_description.screw_platform import ScrewPlatform
from bore_description.urdf import (
    JOINT_NAMES,
    RobotLayout,
    generate_urdf,
    independent_modules,
    movable_joint_names,
    screw_joint_names,
    tilt_joint_names,
    tilt_limit,
    tilt_torque,
)
from numba import njit

from bore_sim.dynamics.bore_path import B_OFFSET, B_TX, B_TZ, BorePath
from bore_sim.dynamics.contact import PadContact
from bore_sim.dynamics.contact_kernels import (
    _max,
    _min,
)
from bore_sim.dynamics.drilling import DrillingModel
from bore_sim.dynamics.substep import (
    F_WIDTH,
    G_EXTRA,
    G_EXTRA_IN,
    G_N0Y,
    G_N0Z,
    G_OX,
    G_OY,
    G_STIFFNESS,
    P_BIT_HALF,
    P_BIT_INERTIA,
    P_BODY_MU,
    P_BORE_RADIUS,
    P_DAMPING_FACTOR,
    P_DAMPING_LIMIT,
    P_DISTURBANCE,
    P_DT,
    P_EXPONENT,
    P_FACE_ELASTIC_LIMIT,
    P_FACE_MASS,
    P_FACE_SLIDING_FORCE,
    P_FACE_STIFFNESS,
    P_FACE_YIELD_FRACTION,
    P_FORCE_PER_FEED,
    P_FRICTION_C,
    P_FRICTION_K,
    P_FRICTION_MU,
    P_FRICTION_V_SCALE,
    P_IMPACT_FLOOR,
    P_MOMENT_PER_FORCE,
    P_REGULARISATION_SPEED,
    P_WIDTH,
    S_FN,
    S_FT0,
    S_FT1,
    S_FZ,
    S_SLIP,
    S_WIDTH,
    W_BIT_SPEED,
    W_BODY,
    W_CUT,
    W_FACE,
    W_FEED,
    W_LATERAL,
    W_MOMENT,
    W_WIDTH,
    substep_forces,
    substep_gauge_cut,
    substep_kinematics,
)
from bore_sim.engines import make_engine
from bore_sim.engines.base import CarriedState
from bore_sim.plant import PlantParams, load_plant_params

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


def module_joints(robot: RobotParams) -> dict[str, tuple[str, ...]]:
    """The joints each module's VelocityCommand names for ``robot``: :data:`MODULE_JOINTS`, with a PM
    whose screws are ``independent`` commanded per screw (``<pm>_screw_1..3_joint``)."""
    out = dict(MODULE_JOINTS)
    for module in independent_modules(robot):
        out[module] = screw_joint_names(module)
    return out


PAD_LINKS: tuple[str, ...] = (
    "fam_pad_right_link",
    "fam_pad_left_link",
    "bam_pad_right_link",
    "bam_pad_left_link",
)


@njit(cache=True)
def _servo_plan(
    target: np.ndarray,
    velocity: np.ndarray,
    positions: np.ndarray,
    lead: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    dt: float,
    targets_out: np.ndarray,
    velocities_out: np.ndarray,
) -> None:
    """Servo targets and velocities of every substep of a tick (they do not depend on the physics).

    Integrated per substep, kept within the limits and a tick's travel of the joint; a joint
    that reaches a limit stops. ``target``/``velocity`` are updated in place to the tick's end.
    """
    nj = target.shape[0]
    moving = False
    for j in range(nj):
        v = velocity[j]
        if (target[j] <= lo[j] and v < 0.0) or (target[j] >= hi[j] and v > 0.0):
            velocity[j] = 0.0
        if velocity[j] != 0.0:
            moving = True
        # np.clip(target, positions - lead, positions + lead)
        target[j] = _min(_max(target[j], positions[j] - lead[j]), positions[j] + lead[j])
    for k in range(targets_out.shape[0]):
        if moving or k == 0:  # a held servo's target stays put after the first clip
            for j in range(nj):
                target[j] = _min(_max(target[j] + velocity[j] * dt, lo[j]), hi[j])
            if moving:
                moving = False
                for j in range(nj):
                    v = velocity[j]
                    if (target[j] >= hi[j] and v > 0.0) or (target[j] <= lo[j] and v < 0.0):
                        velocity[j] = 0.0
                    if velocity[j] != 0.0:
                        moving = True
        for j in range(nj):
            targets_out[k, j] = target[j]
            velocities_out[k, j] = velocity[j]


@njit(cache=True)
def _plate_pose(l1: float, l2: float, l3: float, yz: np.ndarray) -> tuple[float, float, float]:
    """Screw lengths -> (extension, a, b) of the plate x = e + a y + b z (screw_platform (2)), taken
    from the differences to screw 1 (the sums of y_i and z_i vanish): equal lengths give e = l1 and
    a = b = 0 exactly, so equal screws drive the plate as the coupled joint, bit for bit."""
    d2, d3 = l2 - l1, l3 - l1
    scale = 2.0 / (3.0 * yz[2, 0])
    return (
        l1 + (d2 + d3) / 3.0,
        scale * (d2 * yz[0, 1] + d3 * yz[0, 2]),
        scale * (d2 * yz[1, 1] + d3 * yz[1, 2]),
    )


@njit(cache=True)
def _platform_plan(
    targets: np.ndarray,
    velocities: np.ndarray,
    copy_cols: np.ndarray,
    groups: np.ndarray,
    yz: np.ndarray,
    out_targets: np.ndarray,
    out_velocities: np.ndarray,
) -> None:
    """The servo plan of the screws (per substep: lengths, rates) as targets of the serial tilt chain:
    extension, yaw, pitch (screw_platform (2), (3)) and their rates. ``copy_cols`` (n, 2): plan
    column -> PyBullet column of the joints that are their own servo; ``groups`` (g, 6): a platform's
    three screw columns and its extension, yaw, pitch columns; ``yz`` (g, 3, 3): rows y_i, z_i and
    [r^2, ., .] per platform."""
    for k in range(targets.shape[0]):
        for c in range(copy_cols.shape[0]):
            out_targets[k, copy_cols[c, 1]] = targets[k, copy_cols[c, 0]]
            out_velocities[k, copy_cols[c, 1]] = velocities[k, copy_cols[c, 0]]
        for g in range(groups.shape[0]):
            c1, c2, c3, ce, cy, cp = groups[g]
            e, a, b = _plate_pose(targets[k, c1], targets[k, c2], targets[k, c3], yz[g])
            e_dot, a_dot, b_dot = _plate_pose(velocities[k, c1], velocities[k, c2], velocities[k, c3], yz[g])
            yaw = math.atan(-a)
            cos_yaw = math.cos(yaw)
            u = b * cos_yaw
            yaw_dot = -a_dot / (1.0 + a * a)
            out_targets[k, ce] = e
            out_targets[k, cy] = yaw
            out_targets[k, cp] = math.atan(u)
            out_velocities[k, ce] = e_dot
            out_velocities[k, cy] = yaw_dot
            out_velocities[k, cp] = (b_dot * cos_yaw - b * math.sin(yaw) * yaw_dot) / (1.0 + u * u)


def _platform_yz(platform: ScrewPlatform) -> np.ndarray:
    """The (3, 3) constant of :func:`_platform_plan`: the screws' y_i, z_i and r^2 scale rows."""
    yz = np.zeros((3, 3))
    yz[0], yz[1] = platform.positions[:, 0], platform.positions[:, 1]
    yz[2] = platform.radius**2
    return yz


def quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """The rotation matrix of the quaternion (x, y, z, w), in Bullet's ``setRotation`` arithmetic
    (``getMatrixFromQuaternion``: the same numbers on either engine)."""
    x, y, z, w = q
    s = 2.0 / (x * x + y * y + z * z + w * w)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return np.array(
        [
            [1.0 - (yy + zz), xy - wz, xz + wy],
            [xy + wz, 1.0 - (xx + zz), yz - wx],
            [xz - wy, yz + wx, 1.0 - (xx + yy)],
        ]
    )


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
    position: float  # the plate's axial extension (coupled: the joint)
    velocity: float
    actuator_force: float  # the screws' axial force together
    axial_position: float
    # Per screw (independent screws only; empty when coupled): extension, rate, axial force.
    screw_position: list[float] = field(default_factory=list)
    screw_velocity: list[float] = field(default_factory=list)
    screw_force: list[float] = field(default_factory=list)
    # The plate's tilt relative to the rear plate (rad; 0 when coupled).
    pitch: float = 0.0
    yaw: float = 0.0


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
    limits = {
        "drill_joint": t.drill_motor_max_speed * t.drill_ratio,
        "dpm_joint": pm,
        "bpm_joint": pm,
        "fam_pad_right_joint": pad,
        "fam_pad_left_joint": pad,
        "bam_pad_right_joint": pad,
        "bam_pad_left_joint": pad,
    }
    for module in ("dpm", "bpm"):  # each screw as fast as the coupled joint (one motor per screw)
        limits.update(dict.fromkeys(screw_joint_names(module), pm))
    return limits


def check_command(
    module: str,
    joint_names: Sequence[str],
    joint_velocity: Sequence[float],
    limits: Mapping[str, float],
    joints: Mapping[str, Sequence[str]] | None = None,
) -> CommandCheck:
    """Validate one VelocityCommand's content for ``module``.

    Rejected (never reaches the physics): unknown module, joint names that are not exactly the
    module's joints (any order, no duplicates; ``joints``: the robot's :func:`module_joints`, default
    :data:`MODULE_JOINTS`), a length mismatch, NaN or inf. Clamped: a speed beyond the joint's limit
    (motor speed times ratio).
    """
    expected = (MODULE_JOINTS if joints is None else joints).get(module)
    if expected is None:
        return CommandCheck(None, rejected=True, reason=f"unknown module {module!r}")
    names = tuple(joint_names)
    if len(names) != len(joint_velocity):
        return CommandCheck(
            None, rejected=True, reason=f"{len(names)} joint names but {len(joint_velocity)} velocities"
        )
    ordered = joint_velocity  # in ``expected``'s order
    if names != tuple(expected):  # (the module's own order, every in-process command: no name lookup)
        if len(names) != len(expected) or set(names) != set(expected):
            return CommandCheck(
                None, rejected=True, reason=f"joint names {list(names)}: expected {list(expected)}"
            )
        by_name = dict(zip(names, joint_velocity, strict=False))
        ordered = [by_name[name] for name in expected]
    out: list[float] = []
    clamped = False
    for name, value in zip(expected, ordered, strict=True):
        v = float(value)
        if not math.isfinite(v):
            return CommandCheck(None, rejected=True, reason=f"{name} velocity {v!r} is not finite")
        lim = limits[name]
        if v > lim or v < -lim:
            v = lim if v > 0 else -lim
            clamped = True
        out.append(v)
    return CommandCheck(tuple(out), clamped=clamped, reason="clamped to the motor speed" if clamped else "")


# --------------------------------------------------------------------------- the world


@dataclass
class _ContactPoints:
    """Static description of every analytic contact point (vectorised per substep)."""

    link: np.ndarray  # index into the fetched link-state rows
    offset: np.ndarray  # (n, 3) point in the link frame
    extra: np.ndarray  # (n,) radial distance from the point to the contacting surface along n
    nominal: np.ndarray  # (n, 2) nominal outward (y, z) direction, for the circumferential arc
    length: np.ndarray  # (n,) contact length L of the point's Pereira law
    kind: list[str] = field(default_factory=list)  # "pad", "body", "bit"


class BoreWorld:
    """The robot in its tunnel; :meth:`step` advances one control tick."""

    def __init__(
        self,
        robot: RobotParams,
        plant: PlantParams | None = None,
        *,
        physics_rate: float = 1000.0,
        control_rate: float = 100.0,
        youngs_modulus: float | None = None,
        initial_pad_force: float | None = None,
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
        self.plant = plant if plant is not None else load_plant_params(robot=robot)
        plant = self.plant
        self.physics_rate = float(physics_rate)
        self.control_rate = float(control_rate)
        self.substeps = substeps
        self.dt = 1.0 / self.physics_rate
        self.tick_dt = 1.0 / self.control_rate
        self.layout = RobotLayout.from_params(robot)
        self.contact = PadContact.from_params(robot, youngs_modulus, plant)
        self.drilling = DrillingModel.for_soil(robot, plant)
        self.face_stiffness = (
            self.contact.youngs_modulus * robot.geometry.drill_diameter
        )  # Sneddon flat punch
        self.disturbance_ratio = plant.drilling.lateral_disturbance_ratio if disturbance else 0.0
        m_anchor = min(
            robot.fam.body_mass + 2 * robot.fam.pad_mass, robot.bam.body_mass + 2 * robot.bam.pad_mass
        )
        # The stability bound of an explicit damper, per contact point (see plant.yaml's world:).
        self.damping_stability_bound = plant.world.damping_stability_ratio * m_anchor / (4.0 * self.dt)
        self.contact_damping_limit = (
            self.damping_stability_bound if contact_damping_limit is None else float(contact_damping_limit)
        )
        c_t = 0.5 * self.contact.friction_damping  # per contact point (half a pad)
        self._friction_velocity_scale = min(1.0, self.contact_damping_limit / c_t) if c_t > 0 else 1.0
        self.speed_limits = joint_speed_limits(robot)
        if (initial_pad_force is None) == (initial_pad_travel is None):
            raise ValueError(
                "BoreWorld: give exactly one of initial_pad_force (N per pad) or initial_pad_travel (m)"
            )
        if initial_pad_travel is None:
            if not (math.isfinite(initial_pad_force) and initial_pad_force >= 0.0):
                raise ValueError(
                    f"initial_pad_force = {initial_pad_force!r}: out of range, valid range [0, inf) N"
                )
            initial_pad_travel = self.pad_travel_for_force(initial_pad_force)
        self.damping_report = self._damping_report(float(initial_pad_force or 0.0))
        # The URDF's movable joints (with independent screws: each such PM's extension, yaw, pitch) and
        # the joints each module is commanded in (its screws).
        self.joint_names = movable_joint_names(robot)
        self.module_joints = module_joints(robot)
        self.tilted_modules = independent_modules(robot)
        self.platforms = {m: ScrewPlatform.from_params(robot, m) for m in self.tilted_modules}
        self._initial = {name: 0.0 for name in self.joint_names}
        for name in self.joint_names:
            if "pad" in name:
                self._initial[name] = float(initial_pad_travel)
        self._initial["dpm_joint"] = robot.dpm.stroke_min
        self._initial["bpm_joint"] = robot.bpm.stroke_min
        for name, value in (initial_joint_positions or {}).items():
            if name not in self._initial:
                raise ValueError(f"initial joint {name!r}: unknown, valid joints {list(self.joint_names)}")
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
        self._urdf_tilted = Path(self._tmp.name) / "bore_propagator_tilted.urdf"
        self.urdf = generate_urdf(robot)  # the model PyBullet loads (/robot_description)
        coupled = robot
        for module in independent_modules(robot):
            coupled = replace(coupled, **{module: replace(robot.propulsion(module), screws="coupled")})
        self._urdf.write_text(generate_urdf(coupled))  # = self.urdf with coupled screws
        self._urdf_tilted.write_text(self.urdf)
        self._drill_command = 0.0
        # The multibody engine (plant.yaml world.engine); the laws above stay in this module's kernels.
        self.engine = make_engine(plant.world.engine, self.dt, robot.gravity)
        self._loaded = False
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
        for m in independent_modules(r):
            section = r.propulsion(m)
            for name in screw_joint_names(m):  # every screw over the coupled joint's stroke
                lim[name] = (section.stroke_min, section.stroke_max)
            tilt = tilt_limit(r, m)
            for name in tilt_joint_names(m):
                lim[name] = (-tilt, tilt)
        return lim

    def _build_points(self) -> None:
        lay = self.layout
        self._fetch_links = list(PAD_LINKS) + list(BODY_LINKS[1:]) + ["drill_link"]  # bam_link is the base
        rows = {name: i + 1 for i, name in enumerate(self._fetch_links)}
        rows["bam_link"] = 0
        link, offset, extra, nominal, lengths, kinds = [], [], [], [], [], []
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
                lengths.append(half_pad.length)
                kinds.append("pad")
        self.n_pad_points = len(link)
        for name in BODY_LINKS:
            h = lay.half_lengths[name]
            for dx in (-h, h):
                link.append(rows[name])
                offset.append((dx, 0.0, 0.0))
                extra.append(lay.module_radius)
                nominal.append((0.0, -1.0))
                lengths.append(h)
                kinds.append("body")
        self.n_body_points = len(link) - self.n_pad_points
        h = lay.half_lengths["drill_link"]
        for dx in (-h, h):
            link.append(rows["drill_link"])
            offset.append((dx, 0.0, 0.0))
            extra.append(lay.bore_radius)
            nominal.append((0.0, 0.0))
            lengths.append(h)
            kinds.append("bit")
        self._pts = _ContactPoints(
            np.array(link),
            np.array(offset, dtype=float),
            np.array(extra, dtype=float),
            np.array(nominal, dtype=float),
            np.array(lengths, dtype=float),
            kinds,
        )
        self._li = self._pts.link.tolist()
        n_rub = self.n_pad_points + self.n_body_points
        self._drill_row = rows["drill_link"]
        # The substep kernels' constant arrays (their columns: bore_sim.dynamics.substep).
        # Every point's model is self.contact with its own length (same clearance, E*,
        # restitution, floor), so one kernel serves them all.
        geo = np.zeros((len(kinds), 7))
        geo[:, G_OX] = self._pts.offset[:, 0]
        geo[:, G_OY] = self._pts.offset[:, 1]
        geo[:, G_EXTRA] = self._pts.extra
        geo[:, G_EXTRA_IN] = self._pts.extra - lay.bore_radius
        geo[:, G_STIFFNESS] = self.contact.point_stiffness(self._pts.length)
        geo[:n_rub, G_N0Y] = self._pts.nominal[:n_rub, 0]
        geo[:n_rub, G_N0Z] = self._pts.nominal[:n_rub, 1]
        self._geo = geo
        half = half_pad
        prm = np.zeros(P_WIDTH)
        prm[P_EXPONENT] = self.contact.exponent
        prm[P_DAMPING_FACTOR] = self.contact.damping_factor
        prm[P_IMPACT_FLOOR] = self.contact.impact_velocity_floor
        prm[P_DAMPING_LIMIT] = self.contact_damping_limit
        prm[P_FRICTION_K] = half.friction_stiffness
        prm[P_FRICTION_C] = half.friction_damping
        prm[P_FRICTION_MU] = half.friction_coefficient
        prm[P_FRICTION_V_SCALE] = self._friction_velocity_scale
        prm[P_BORE_RADIUS] = lay.bore_radius
        prm[P_DT] = self.dt
        prm[P_FACE_STIFFNESS] = self.face_stiffness
        prm[P_BIT_HALF] = lay.half_lengths["drill_link"]
        prm[P_DISTURBANCE] = self.disturbance_ratio
        prm[P_FORCE_PER_FEED] = self.drilling.force_per_feed
        prm[P_MOMENT_PER_FORCE] = self.drilling.moment_per_force
        prm[P_REGULARISATION_SPEED] = self.plant.drilling.moment_regularisation_speed
        prm[P_BIT_INERTIA] = self.robot.ehm.drill_mass * self.robot.ehm.drill_radius_of_gyration**2
        prm[P_BODY_MU] = self.plant.soil.body_friction_coefficient
        block = self.plant.drilling
        prm[P_FACE_MASS] = block.face_sliding_mass
        gravity = self.robot.gravity
        prm[P_FACE_SLIDING_FORCE] = block.face_sliding_friction * block.face_sliding_mass * gravity
        face = self.plant.face
        prm[P_FACE_ELASTIC_LIMIT] = face.elastic_indentation
        if face.law == "elastoplastic":
            prm[P_FACE_YIELD_FRACTION] = -math.expm1(-self.dt / face.relaxation_time)
        self._prm = prm

    def _damping_report(self, pad_force: float) -> list[str]:
        """What the stability bound does to the parameter file's damping (one line each)."""
        limit = self.contact_damping_limit
        per_point = 0.5 * pad_force  # two points per pad
        model = per_point * self.contact.damping_factor / self.contact.impact_velocity_floor
        lines = [
            f"contact normal damping limited to {limit:.4g} N s/m per point (stability bound "
            f"world.damping_stability_ratio m_anchor / (4 dt) = {self.damping_stability_bound:.4g}); the "
            f"Pereira law gives up to {model:.4g} N s/m at {per_point:g} N per point"
        ]
        stated = self.contact.friction_damping
        if self._friction_velocity_scale < 1.0:
            lines.append(
                f"soil.friction_damping = {stated:g} N s/m per pad limited to "
                f"{stated * self._friction_velocity_scale:.4g} N s/m per pad by the same bound"
            )
        return lines

    def _load_body(self, tilted: bool) -> None:
        """Load the robot into the engine: the coupled model, or (``tilted``) the URDF with the serial
        tilt chains of the independent PMs. Replacing a loaded body carries its state over: base pose
        and velocity, every joint's position and velocity (the new tilt joints level and at rest)."""
        engine = self.engine
        carried = None
        if self._loaded and tilted:
            old = self._joint_tuples()
            position, orientation, linear, angular = engine.base_state()
            carried = CarriedState(
                position,
                orientation,
                linear,
                angular,
                {n: (s[0], s[1]) for n, s in zip(self.joint_names, old, strict=True)},
            )
            loads = {name: self._loads.pop(i) for name, i in self._link_index.items() if i in self._loads}
        self._tilt_loaded = tilted
        self._pb_joint_names = self.joint_names if tilted else JOINT_NAMES
        engine.load(
            self._urdf_tilted if tilted else self._urdf,
            self._pb_joint_names,
            self._fetch_links,
            initial=self._initial,
            carried=carried,
        )
        self._loaded = True
        self._link_index = dict(zip(self._fetch_links, engine.link_ids(self._fetch_links), strict=True))
        self._base_id = engine.link_ids(["bam_link"])[0]
        self._drill_link = self._link_index["drill_link"]
        self._module_link_indices = [self._link_index[MODULE_LINKS[m]] for m in ("ehm", "dpm", "fam", "bpm")]
        self._pt_link = [
            self._base_id if row == 0 else self._link_index[self._fetch_links[row - 1]] for row in self._li
        ]
        self._point_link = np.array(self._pt_link, dtype=np.int64)
        if carried is not None:
            self._loads.update({self._link_index[name]: load for name, load in loads.items()})
        # The servos (the drill's is a velocity servo).
        t = self.robot.transmission
        names = self._pb_joint_names
        self._servo_joints = [n for n in names if n != "drill_joint"]
        self._servo_kp = [0.2] * len(self._servo_joints)
        self._servo_kd = [1.0] * len(self._servo_joints)
        self._servo_force = [
            t.anchor_max_force if "pad" in n else t.propulsion_max_force for n in self._servo_joints
        ]
        torque = tilt_torque(self.robot)
        for n in self._servo_joints:
            if n.endswith(("_yaw_joint", "_pitch_joint")):
                self._servo_force[self._servo_joints.index(n)] = torque
        # Rows of the joint states (self.joint_names order) that are the servo coordinates; a tilted
        # PM's screw lengths come from its extension, yaw and pitch (_coordinate_positions).
        rows = self.joint_names
        self._servo_rows = [rows.index(n) if n in rows else -1 for n in self._servo_names]
        self._group_rows = [
            (rows.index(f"{m}_joint"), *(rows.index(n) for n in tilt_joint_names(m)))
            for m in self.tilted_modules
        ]
        self._screw_cols = np.array(
            [[self._servo_names.index(n) for n in screw_joint_names(m)] for m in self.tilted_modules],
            dtype=np.int64,
        ).reshape(-1, 3)
        if tilted:
            self._groups = np.array(
                [
                    [
                        *(self._servo_names.index(n) for n in screw_joint_names(m)),
                        self._servo_joints.index(f"{m}_joint"),
                        *(self._servo_joints.index(n) for n in tilt_joint_names(m)),
                    ]
                    for m in self.tilted_modules
                ],
                dtype=np.int64,
            ).reshape(-1, 6)
            copy = [(i, self._servo_joints.index(n)) for i, n in enumerate(self._servo_names) if n in names]
        else:
            # Level plates: screw 1's plan is the extension (the three are equal).
            self._groups = np.zeros((0, 6), dtype=np.int64)
            copy = []
            for i, n in enumerate(self._servo_names):
                joint = n if n in names else n[:3] + "_joint" if n.endswith("_screw_1_joint") else None
                if joint is not None:
                    copy.append((i, self._servo_joints.index(joint)))
        self._copy_cols = np.array(copy, dtype=np.int64).reshape(-1, 2)
        engine.configure_servos(self._servo_joints, self._servo_kp, self._servo_kd, self._servo_force)
        engine.set_drill("drill_joint", 0.0 if carried is None else self._drill_command, self._drill_torque)
        self._servo_sent: tuple[list[float], list[float]] | None = None
        self._pb_targets = np.zeros((self.substeps, len(self._servo_joints)))
        self._pb_velocities = np.zeros((self.substeps, len(self._servo_joints)))
        self._joints = None
        self._apply_servos(force=True)

    def reset(self) -> None:
        """Back to the initial state (a fresh engine world: bit-identical reruns)."""
        self.engine.reset()
        self._loaded = False
        # The servo plan runs on the commanded coordinates (pads, coupled PM joints, independent
        # screws: _servo_names); PyBullet's servos are the loaded model's joints (_servo_joints).
        self._servo_names = []
        for n in JOINT_NAMES:
            module = n[: -len("_joint")]
            if n != "drill_joint":
                self._servo_names += screw_joint_names(module) if module in self.tilted_modules else [n]
        self._servo_lo = np.array([self._limits[n][0] for n in self._servo_names])
        self._servo_hi = np.array([self._limits[n][1] for n in self._servo_names])
        initial = dict(self._initial)
        for module in self.tilted_modules:  # the screws of a level plate at the initial extension
            initial.update(dict.fromkeys(screw_joint_names(module), self._initial[f"{module}_joint"]))
        self._servo_target = np.array([initial[n] for n in self._servo_names])
        self._servo_lead = np.array([self.speed_limits[n] * self.tick_dt for n in self._servo_names])
        self._servo_velocity = np.zeros(len(self._servo_names))
        self._yz = np.array([_platform_yz(self.platforms[m]) for m in self.tilted_modules]).reshape(-1, 3, 3)
        self._drill_torque = self.robot.transmission.drill_max_torque
        self._drill_command = 0.0
        # PyBullet's joint servos are solver constraints that hold a level plate's tilt joints to about
        # 1e-6 rad only, so the tilt chain is loaded when a plate first tilts: until then a PM with
        # independent screws commanded equal is the coupled joint, bit for bit.
        self._load_body(tilted=False)
        # Contact memories and world scalars of the substep kernel.
        n = len(self._pts.kind)
        self._ps = np.zeros((n, S_WIDTH))
        self._ws = np.zeros(W_WIDTH)
        self._out_force = np.zeros((n + 2, 3))
        self._out_point = np.zeros((n + 2, 3))
        self._out_link = np.zeros(n + 2, dtype=np.int64)
        self._kin = np.zeros((n, 7))
        self._depth = np.zeros(n)
        n_rub = self.n_pad_points + self.n_body_points
        self._arc_args = (np.zeros(n_rub), np.zeros(n_rub))  # atan2(y, x)
        self._plan_targets = np.zeros((self.substeps, len(self._servo_names)))
        self._plan_velocities = np.zeros((self.substeps, len(self._servo_names)))
        self.tick = 0
        self._body_contact_ticks = 0
        self._body_contact_now = False
        rows, _ = self.engine.read_links()  # forward kinematics of the initial pose
        tip_x = float(rows[self._drill_row, 0])
        self.face_position = tip_x + self.layout.half_lengths["drill_link"] + self.face_gap
        self._joints = None
        self._loads = {}
        # The bore: the tunnel the robot stands in (straight, from a metre behind the BAM base to the
        # face), extended by the cut with the swept model (plant.yaml tunnel:).
        self.bore = BorePath(-1.0, self.face_position, self.plant.tunnel.section_spacing)
        self._swept = self.plant.tunnel.model == "swept"
        self._hint = np.full(n, self.bore.count - 1, dtype=np.int64)
        self._frame = np.zeros((n, F_WIDTH))
        self._face_normal = np.zeros(4)
        self._set_face_normal()
        # The gauge's side cut (swept only): each bit rim point stands for half the bit's length and cuts
        # the sections from its own toward the bit's middle.
        half = self.layout.half_lengths["drill_link"]
        self._gauge = self._swept and self.plant.tunnel.gauge_drillability > 0.0
        self._gauge_first = n - 2  # the bit's rim points: rear (-h), front (+h)
        span = int(round(half / self.plant.tunnel.section_spacing))
        self._gauge_spans = np.array([span, -span], dtype=np.int64)
        self._gauge_force_per_feed = self.drilling.specific_cutting_force * half * 1e3  # N per mm/rev

    def _set_face_normal(self) -> None:
        """The face's normal and offset: the last section's axis and o (bore_sim.dynamics.bore_path)."""
        last = self.bore.last
        self._face_normal[:3] = last[B_TX : B_TZ + 1]
        self._face_normal[3] = last[B_OFFSET]

    def _extend_bore(self) -> None:
        """Swept bore: per section spacing of face advance, the section the bit has cut: on its axis
        where it meets the face (the tip less its indentation into the face), along its axis."""
        while self.bore.due(self.face_position):
            state = self.engine.link_poses([self._drill_link])[0]
            x, y, z, w = state[1]
            axis = (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + z * w), 2.0 * (x * z - y * w))
            half = self.layout.half_lengths["drill_link"]
            tip = [p + half * a for p, a in zip(state[0], axis, strict=True)]
            n = self._face_normal
            indent = max(0.0, tip[0] * n[0] + tip[1] * n[1] + tip[2] * n[2] + n[3] - self.face_position)
            self.bore.append(tuple(p - indent * a for p, a in zip(tip, axis, strict=True)), axis)
            self._set_face_normal()

    @property
    def time(self) -> float:
        return self.tick * self.tick_dt

    @property
    def face_position(self) -> float:
        """Axial position (m) of the soil face."""
        return float(self._ws[W_FACE])

    @face_position.setter
    def face_position(self, value: float) -> None:
        self._ws[W_FACE] = value

    @property
    def _fn(self) -> np.ndarray:  # normal force per contact point
        return self._ps[:, S_FN]

    @property
    def _ft(self) -> np.ndarray:  # (axial, circumferential) friction per contact point
        return self._ps[:, S_FT0 : S_FT1 + 1]

    @property
    def _fz(self) -> np.ndarray:  # world z component of the friction force
        return self._ps[:, S_FZ]

    @property
    def _slip(self) -> np.ndarray:
        return self._ps[:, S_SLIP] != 0.0

    @property
    def bit_speed(self) -> float:
        """The bit's spin relative to the soil at the last substep (rad/s, forward > 0)."""
        return float(self._ws[W_BIT_SPEED])

    @property
    def body_wall_normal_force(self) -> float:
        """Sum of the module bodies' normal forces on the wall at the last substep (N)."""
        return float(self._fn[self.n_pad_points : self.n_pad_points + self.n_body_points].sum())

    @property
    def body_wall_friction(self) -> np.ndarray:
        """Sum of the module bodies' (axial, circumferential) wall friction at the last substep (N)."""
        return self._ft[self.n_pad_points : self.n_pad_points + self.n_body_points].sum(axis=0)

    def hull_contacts(self) -> dict[str, float]:
        """Each module body (hull) on the wall at the last substep: link -> normal force (N), both ends."""
        fn = self._fn[self.n_pad_points : self.n_pad_points + self.n_body_points]
        out = {}
        for i, link in enumerate(BODY_LINKS):
            force = float(fn[2 * i] + fn[2 * i + 1])
            if force > 0.0:
                out[link] = force
        return out

    @property
    def body_wall_contact_ticks(self) -> int:
        return self._body_contact_ticks

    def close(self) -> None:
        self.engine.close()
        self._tmp.cleanup()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ stepping

    def _apply_servos(self, force: bool = False) -> None:
        """Send the servo targets to PyBullet, unless they equal the last ones sent (a no-op)."""
        if not self.tilted_modules:
            self._send_servos(self._servo_target.tolist(), self._servo_velocity.tolist(), force)
            return
        targets, velocities = self._pb_targets[:1], self._pb_velocities[:1]
        _platform_plan(
            self._servo_target[None, :],
            self._servo_velocity[None, :],
            self._copy_cols,
            self._groups,
            self._yz,
            targets,
            velocities,
        )
        self._send_servos(targets[0].tolist(), velocities[0].tolist(), force)

    def _plate_tilts(self) -> bool:
        """Whether this tick's servo plan moves any tilted PM's screws apart."""
        cols = self._screw_cols
        plan = self._plan_targets
        return bool(
            np.any(plan[:, cols[:, 1]] != plan[:, cols[:, 0]])
            or np.any(plan[:, cols[:, 2]] != plan[:, cols[:, 0]])
        )

    @property
    def tilt_chain_loaded(self) -> bool:
        """True once a plate has tilted: PyBullet simulates the serial tilt chains from then on."""
        return self._tilt_loaded

    def _coordinate_positions(self, joints: tuple) -> np.ndarray:
        """The servo coordinates' positions from the joint states: a tilted PM's screw lengths from
        its extension, yaw and pitch, l_i = e + a y_i + b z_i (a = -tan yaw, b = tan pitch / cos yaw)."""
        positions = np.array([joints[i][0] if i >= 0 else 0.0 for i in self._servo_rows])
        for g, (re, ry, rp) in enumerate(self._group_rows):
            e, yaw, pitch = joints[re][0], joints[ry][0], joints[rp][0]
            a, b = -math.tan(yaw), math.tan(pitch) / math.cos(yaw)
            yz = self._yz[g]
            for i, col in enumerate(self._screw_cols[g]):
                positions[col] = e + a * yz[0, i] + b * yz[1, i]
        return positions

    def _send_servos(self, targets: list[float], velocities: list[float], force: bool = False) -> None:
        sent = (targets, velocities)
        if sent == self._servo_sent and not force:
            return
        self._servo_sent = sent
        self.engine.send_servos(targets, velocities)

    def _read_state(self) -> None:
        """Link states (forward kinematics recomputed) and drill speed for a substep's contacts.

        Read at the substep, after any test load: the forward kinematics updates the engine's
        link transforms, which the loads and the module states read as stepped.
        """
        self._a, self._drive_torque = self.engine.read_links()

    def _joint_tuples(self) -> tuple:
        """The engine's joint states in :attr:`joint_names` order (a tilt joint not loaded: level, at
        rest)."""
        if self._joints is None:
            states = self.engine.joint_states()
            if len(states) != len(self.joint_names):
                by_name = dict(zip(self._pb_joint_names, states, strict=True))
                level = (0.0, 0.0, (0.0,) * 6, 0.0)
                states = tuple(by_name.get(n, level) for n in self.joint_names)
            self._joints = states
        return self._joints

    def step(self, joint_velocity_commands: Mapping[str, Sequence[float]] | None = None) -> None:
        """Advance one control tick with the modules' joint velocities (missing module: hold).

        ``joint_velocity_commands[module]`` lists the velocities in ``MODULE_JOINTS[module]``
        order. Values are clamped to the joint speed limits; non-finite values are treated as hold
        (the node rejects them before they get here).
        """
        cmd = dict.fromkeys(self._servo_names, 0.0)
        cmd["drill_joint"] = 0.0
        for module, values in (joint_velocity_commands or {}).items():
            for name, v in zip(self.module_joints[module], values, strict=False):
                v = float(v)
                if math.isfinite(v):
                    lim = self.speed_limits[name]
                    cmd[name] = min(lim, max(-lim, v))
        # Servo targets of every substep: integrated, kept within limits and a tick's travel.
        joints = self._joint_tuples()
        if self.tilted_modules:
            positions = self._coordinate_positions(joints)
        else:
            positions = np.array([joints[i][0] for i in self._servo_rows])
        vel = np.array([cmd[n] for n in self._servo_names])
        target = self._servo_target.copy()
        _servo_plan(
            target,
            vel,
            positions,
            self._servo_lead,
            self._servo_lo,
            self._servo_hi,
            self.dt,
            self._plan_targets,
            self._plan_velocities,
        )
        self._servo_target = target
        self._servo_velocity = vel
        if self.tilted_modules:
            if not self._tilt_loaded and self._plate_tilts():
                self._load_body(tilted=True)
            _platform_plan(
                self._plan_targets,
                self._plan_velocities,
                self._copy_cols,
                self._groups,
                self._yz,
                self._pb_targets,
                self._pb_velocities,
            )
            plan_targets, plan_velocities = self._pb_targets, self._pb_velocities
        else:
            plan_targets, plan_velocities = self._plan_targets, self._plan_velocities
        self._drill_command = cmd["drill_joint"]
        engine = self.engine  # its body is replaced when a plate first tilts
        engine.set_drill("drill_joint", cmd["drill_joint"], self._drill_torque)
        self._ws[W_BODY] = 0.0
        if engine.fused_tick:
            # The engine runs the tick's substeps with the same kernels in one call (no Python per substep).
            self._a, self._drive_torque = engine.run_tick(
                plan_targets, plan_velocities, self._substep_arrays(), self._load_rows()
            )
        else:
            targets, velocities = plan_targets.tolist(), plan_velocities.tolist()
            last = self.substeps - 1
            send = self._send_servos
            forces_of = self._apply_contact_forces
            step = engine.step
            for k in range(self.substeps):
                send(targets[k], velocities[k])
                forces_of(k == last)
                step()
        self._joints = None  # joint states: read on demand, once per tick
        if self._swept:
            self._extend_bore()
        self._body_contact_now = bool(self._ws[W_BODY])
        if self._body_contact_now:
            self._body_contact_ticks += 1
        self.tick += 1

    def set_external_load(self, link: str, force: Sequence[float] | None) -> None:
        """A constant world-frame force (N) at ``link``'s CoM every substep (tests); None clears it."""
        index = self._base_id if link == "bam_link" else self._link_index.get(link)
        if index is None:
            raise ValueError(f"link {link!r}: unknown, valid links bam_link, {', '.join(self._link_index)}")
        if force is None:
            self._loads.pop(index, None)
        else:
            self._loads[index] = tuple(float(f) for f in force)

    def _substep_arrays(self) -> tuple:
        """The substep kernels' arrays and constants, as :meth:`_apply_contact_forces` passes them (the
        order of :data:`bore_sim.engines.base.SUBSTEP_ARRAYS`), for an engine that runs a whole tick."""
        return (
            self._pts.link,
            self._geo,
            self._ws,
            self.n_pad_points,
            self.n_body_points,
            self._kin,
            self._depth,
            *self._arc_args,
            self.bore.sections,
            self.bore.count,
            self._hint,
            self._frame,
            self._prm,
            self._ps,
            self._drill_row,
            self._point_link,
            self._out_force,
            self._out_point,
            self._out_link,
            self._face_normal,
            self._drill_link,
            self._gauge,
            self._gauge_first,
            self._gauge_spans,
            self._gauge_force_per_feed,
            self.plant.tunnel.gauge_drillability,
        )

    def _load_rows(self) -> np.ndarray:
        """The test loads as rows (engine link id, fx, fy, fz), in the order they are applied."""
        rows = np.zeros((len(self._loads), 4))
        for i, (index, load) in enumerate(self._loads.items()):
            rows[i, 0] = index
            rows[i, 1:] = load
        return rows

    def _apply_contact_forces(self, last: bool = True) -> None:
        """Explicit forces of this substep: test loads, soil face, wall contacts (one kernel call).

        ``last``: the tick's last substep, where the message-level lateral offset is taken.
        """
        engine = self.engine
        for index, load in self._loads.items():
            engine.apply_load(index, load)
        self._read_state()
        a = self._a
        kin, depth = self._kin, self._depth
        contacts = substep_kinematics(
            a,
            self._pts.link,
            self._geo,
            self._ws,
            self.n_pad_points,
            self.n_body_points,
            last,
            kin,
            depth,
            *self._arc_args,
            self.bore.sections,
            self.bore.count,
            self._hint,
            self._frame,
        )
        face, torque, m = substep_forces(
            a,
            kin,
            depth,
            *self._arc_args,
            contacts,
            self._pts.link,
            self._geo,
            self._prm,
            self._ps,
            self._ws,
            self.n_pad_points,
            self.n_body_points,
            self._drill_row,
            self._drive_torque,
            self._point_link,
            self._out_force,
            self._out_point,
            self._out_link,
            self._face_normal,
            self._frame,
        )
        if self._gauge and m:
            substep_gauge_cut(
                self.bore.sections, self.bore.count, self._hint, self._frame, self._ps, self._gauge_first,
                self._gauge_spans, self._gauge_force_per_feed, self.plant.tunnel.gauge_drillability,
                float(self._ws[W_BIT_SPEED]), self.dt,
            )  # fmt: skip
        if face or m:
            engine.apply_forces(
                face, torque, m, self._out_force, self._out_point, self._out_link, self._drill_link
            )

    # ------------------------------------------------------------------ state

    def base_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Position and orientation (x, y, z, w) of the free-floating base link in the tunnel frame."""
        return self.engine.link_poses([self._base_id])[0]

    def head_pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The head's true pose as stepped (read-only; the IMU's and the viewers' source, never the
        controllers'): the EHM body's origin (m, tunnel frame), its rotation matrix (columns: the body's
        x = the head's axis, y, z; the EHM does not spin with the bit) and the bit's tip on that axis."""
        links = [self._module_link_indices[0], self._drill_link]
        (position, orientation), (tip, _) = self.engine.link_poses(links)
        frame = quaternion_matrix(orientation)
        half = self.layout.half_lengths["drill_link"]
        return np.array(position), frame, np.array(tip) + half * frame[:, 0]

    def module_pitch(self) -> dict[str, float]:
        """Pitch (rad, rotation about the tunnel frame's y axis, nose down +) of each module's body,
        from the links as stepped: the attitude the cantilevered modules take under load."""
        orns = [pose[1] for pose in self.engine.link_poses([*self._module_link_indices, self._base_id])]
        out = {}
        for m, (x, y, z, w) in zip(("ehm", "dpm", "fam", "bpm", "bam"), orns, strict=True):
            out[m] = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
        return out

    def _screw_state(
        self, module: str, jp: Mapping[str, float], jv: Mapping[str, float], je: Mapping[str, float], x: float
    ) -> PropulsionStateData:
        """A tilted PM's state: the plate's extension and tilt from the serial joints, each screw's
        length, rate (J times the joint rates) and axial force (J^-T of the joints' force and moments)."""
        from bore_description.screw_platform import PlatePose

        yaw_joint, pitch_joint = tilt_joint_names(module)
        platform = self.platforms[module]
        e, yaw, pitch = jp[f"{module}_joint"], jp[yaw_joint], jp[pitch_joint]
        pose = PlatePose(e, pitch, yaw)
        jac = platform.jacobian(pose)
        rates = jac @ np.array([jv[f"{module}_joint"], jv[pitch_joint], jv[yaw_joint]])
        forces = platform.screw_forces(pose, [je[f"{module}_joint"], je[pitch_joint], je[yaw_joint]])
        return PropulsionStateData(
            module,
            e,
            jv[f"{module}_joint"],
            je[f"{module}_joint"],
            x,
            platform.lengths(pose).tolist(),
            rates.tolist(),
            forces.tolist(),
            pitch,
            yaw,
        )

    def joint_states(self) -> JointStateData:
        states = self._joint_tuples()
        return JointStateData(
            self.joint_names, [s[0] for s in states], [s[1] for s in states], [s[3] for s in states]
        )

    def module_states(self) -> WorldState:
        """All module states after the last tick, as plain dataclasses mirroring bore_msgs."""
        joints = self.joint_states()
        jp = dict(zip(self.joint_names, joints.position, strict=True))
        jv = dict(zip(self.joint_names, joints.velocity, strict=True))
        je = dict(zip(self.joint_names, joints.effort, strict=True))
        # The links as stepped (no forward kinematics: the transforms the step left).
        poses = self.engine.link_poses([*self._module_link_indices, self._base_id])
        x = {
            "ehm": poses[0][0][0],
            "dpm": poses[1][0][0],
            "fam": poses[2][0][0],
            "bpm": poses[3][0][0],
            "bam": poses[4][0][0],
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
            if module not in self.platforms:
                return PropulsionStateData(module, jp[j], jv[j], je[j], x[module])
            return self._screw_state(module, jp, jv, je, x[module])

        ws = self._ws.tolist()
        face = ws[W_FACE]
        ehm = DrillStateData(
            jv["drill_joint"], ws[W_MOMENT], je["drill_joint"], ws[W_FEED], face, ws[W_CUT], x["ehm"]
        )
        positions = ModulePositionsData(x["ehm"], x["dpm"], x["fam"], x["bpm"], x["bam"], face, ws[W_LATERAL])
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
