"""The paper's module simulations (its Sec. IV "Simulink" runs) on the Euler-Lagrange models.

    ros2 run bore_tools module_sim --module am|pm|ehm --out DIR
    python -m bore_tools.module_sim --module am --out DIR

Each run prints a short summary and writes DIR/<module>.csv (time series, units in the header)
and DIR/<module>.png (laid out like the paper's figure). Every robot and controller number comes
from robot.yaml, plant.yaml and gains.yaml; the control laws are bore_control's (AnchorControl,
PropulsionControl, DrillControl, on its PID). Joints are velocity-driven: the control law's
joint velocity goes to a stiff velocity servo (``dynamics.actuator``) whose force F_m enters the
model. Physics at ``PHYSICS_RATE`` with the linearly implicit integrator, control at the gains'
control rate.

Scenario choices (the paper's switch times are not printed; these reproduce its description):

- AM: engage at 0 s, release at 7 s, engage at 11 s, 20 s in all; right pad on E* (robot.yaml
  soil) and left pad on the soft soil. The module is free-floating; its neighbours (the robot,
  held by its other anchor) act through f0 at O0 and f4 at O4 as stiff spring-dampers
  (``dynamics.connection``). The tunnel wall is fixed in the world. An imbalance of the pad
  forces pushes the module against its neighbours ("pushed towards the second joint"); the
  connecting forces are the paper's "forces on the module".
- PM: O0 is held by the anchoring module behind it (the paper: "wrenches are countered at O0");
  elongate at 0 s, contract at 10 s; f0 is the wrench that support applies.
- EHM: O0 held likewise; drill on at 1 s, off at 7 s. The DPM feeds the bit so that its feed per
  revolution grows with the speed, f_n = f_n,ref * clip(w / w_ref, 0, 1) (v_f = v_f,paper *
  clip(.)^2): the drilling load then ramps with the drill's lagged spin-up (SPEC section 3).
- Noise (AM, PM): band-limited white noise of power ``NOISE_POWER`` and sample time
  ``NOISE_SAMPLE_TIME`` (std sqrt(P / Ts) ~ 4.5e-5 m, zero-order hold), switched on
  ``NOISE_SETTLE_TIME`` after each switch; seeded, so runs are reproducible. AM: a displacement
  of each pad's contact surface (added to its penetration). PM: a displacement of the slider
  (added to the servo's position, so the lead screw is pushed off its set point).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from bore_control.config import Gains, RobotParams, load_gains, load_robot_params
from bore_control.control_laws import BACKWARD, FORWARD, AnchorControl, DrillControl, PropulsionControl
from bore_sim.dynamics.actuator import VelocityServo
from bore_sim.dynamics.connection import ConnectionSupport
from bore_sim.dynamics.contact import PadContact
from bore_sim.dynamics.drilling import DrillingModel
from bore_sim.dynamics.integrator import ImplicitEulerStepper, ModuleState
from bore_sim.dynamics.modules import build_anchor_model, build_excavation_model, build_propulsion_model
from bore_sim.dynamics.spatial import force_transform
from bore_sim.dynamics.tunnel_contact import TunnelWallContacts
from bore_sim.plant import PlantParams, load_plant_params
from numba import njit

PHYSICS_RATE = 1000.0  # Hz, as the simulator's (DESIGN: 1 kHz physics, 100 Hz control)
NOISE_POWER = 1e-10  # paper: band-limited white noise "limit" 1e-10
NOISE_SAMPLE_TIME = 0.05  # s, paper
NOISE_SETTLE_TIME = 3.0  # s after a switch before the noise starts ("after settling")
NOISE_SEED = 20250101
AM_DURATION = 20.0  # s, paper
AM_SCHEDULE = ((0.0, FORWARD), (7.0, BACKWARD), (11.0, FORWARD))
PM_DURATION = 20.0
PM_SCHEDULE = ((0.0, FORWARD), (10.0, BACKWARD))
EHM_DURATION = 10.0
EHM_DRILL_ON = (1.0, 7.0)  # s, drill switched on and off


@dataclass
class SimResult:
    module: str
    columns: list[str]  # "name_unit"
    data: np.ndarray  # rows: samples
    summary: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


def _activation_at(schedule, t: float) -> tuple[int, float]:
    """The activation valid at ``t`` and when it started."""
    current, since = schedule[0][1], schedule[0][0]
    for start, activation in schedule:
        if t >= start:
            current, since = activation, start
    return current, since


class BandLimitedNoise:
    """Zero-order-hold white noise: a new N(0, P/Ts) sample every Ts, one channel per joint."""

    def __init__(self, power: float, sample_time: float, channels: int, seed: int) -> None:
        if not power >= 0 or not sample_time > 0:
            raise ValueError(
                f"noise power = {power!r} (valid [0, inf)), sample_time = {sample_time!r} (valid (0, inf))"
            )
        self.std = math.sqrt(power / sample_time)
        self.sample_time = sample_time
        self.rng = np.random.default_rng(seed)
        self.value = np.zeros(channels)
        self.next_sample = -math.inf

    def __call__(self, t: float, active: bool) -> np.ndarray:
        if t >= self.next_sample - 1e-12:
            self.value = self.rng.normal(0.0, self.std, self.value.shape)
            self.next_sample = t + self.sample_time
        return self.value if active else np.zeros_like(self.value)


@njit(cache=True)
def _add_forces(
    tau: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    joint_tau: np.ndarray,
    joint_stiffness: np.ndarray,
    joint_damping: np.ndarray,
    extra_tau: np.ndarray,
    extra_stiffness: np.ndarray,
    extra_damping: np.ndarray,
) -> None:
    """In place: the joint servos' force and diagonal K, D on the joint rows, and a full
    (force, K, D) on everything (one call instead of six numpy operations per physics step)."""
    nv = tau.shape[0]
    first = nv - joint_tau.shape[0]
    for i in range(joint_tau.shape[0]):
        j = first + i
        tau[j] += joint_tau[i]
        stiffness[j, j] += joint_stiffness[i]
        damping[j, j] += joint_damping[i]
    for i in range(nv):
        tau[i] += extra_tau[i]
        for j in range(nv):
            stiffness[i, j] += extra_stiffness[i, j]
            damping[i, j] += extra_damping[i, j]


def _rates(gains: Gains, physics_rate: float) -> tuple[float, int]:
    substeps = int(round(physics_rate / gains.control_rate))
    if substeps < 1 or abs(substeps * gains.control_rate - physics_rate) > 1e-9 * physics_rate:
        raise ValueError(
            f"physics_rate = {physics_rate!r}: must be a whole multiple of "
            f"control_rate = {gains.control_rate!r}"
        )
    return 1.0 / physics_rate, substeps


# ---------------------------------------------------------------------------------------------- AM


def simulate_am(
    robot: RobotParams,
    gains: Gains,
    duration: float = AM_DURATION,
    physics_rate: float = PHYSICS_RATE,
    noise_power: float = NOISE_POWER,
    seed: int = NOISE_SEED,
    module: str = "fam",
    plant: PlantParams | None = None,
) -> SimResult:
    """Engage / release / engage of an anchoring module on two soils, force PID of the paper."""
    plant = plant if plant is not None else load_plant_params(robot=robot)
    dt, substeps = _rates(gains, physics_rate)
    model = build_anchor_model(robot, module)
    soils = (plant.soil.youngs_modulus_composite, plant.soil.youngs_modulus_composite_soft)
    contacts = [PadContact.from_params(robot, youngs_modulus=e, plant=plant) for e in soils]
    tunnel = TunnelWallContacts(
        model,
        contacts,
        ["right_contact", "left_contact"],
        wall_radius=0.5 * robot.geometry.drill_diameter,
        module_radius=0.5 * robot.geometry.module_diameter,
    )
    servo = VelocityServo(model, robot.transmission.anchor_max_force, plant.model)
    # The paper's AM simulation holds the body on its connections: its per-pad force PIDs.
    control = AnchorControl(robot, gains, module, per_pad=True)
    stepper = ImplicitEulerStepper(model)
    state = ModuleState.at_rest(model)
    servo.reset(state.q)
    noise = BandLimitedNoise(noise_power, NOISE_SAMPLE_TIME, model.nj, seed)
    support = ConnectionSupport(model, ["O0", "O4"], plant.model)
    support.reset(state.position, state.rotation, state.q)
    com0 = model.com_world(state.position, state.quat, state.q)
    steps = int(round(duration / dt))
    columns = [
        "time_s", "activation", "q_right_m", "q_left_m", "qdot_cmd_right_m_per_s", "qdot_cmd_left_m_per_s",
        "normal_force_right_N", "normal_force_left_N", "actuator_force_right_N", "actuator_force_left_N",
        "connecting_force_y_N", "connecting_force_z_N", "com_dx_m", "com_dy_m", "com_dz_m", "body_z_m",
        "noise_right_m", "noise_left_m", "slipping_right", "slipping_left",
    ]  # fmt: skip
    rows = np.zeros((steps + 1, len(columns)))
    # Per step, for the columns computed once at the end (the CoM, the connecting force).
    positions, quats = np.zeros((steps + 1, 3)), np.zeros((steps + 1, 4))
    connecting_forces = np.zeros((steps + 1, 2, 3))
    command = np.zeros(model.nj)
    activation = FORWARD
    offset = np.zeros(model.nj)
    for k in range(steps + 1):
        t = k * dt
        terms = stepper.terms(state)
        rotation = state.rotation
        if k % substeps == 0:
            activation, since = _activation_at(AM_SCHEDULE, t)
            forces = tunnel.report.normal_force
            command = np.array(
                control.update(activation, [state.q[0], state.q[1]], [forces[0], forces[1]], dt * substeps)
            )
            offset = noise(t, activation == FORWARD and t - since >= NOISE_SETTLE_TIME)
        tau, stiffness, damping = tunnel.evaluate(state.position, rotation, terms, dt, offset)
        servo_tau, servo_k, servo_d = servo.update(state.q, state.nu[6:], command, dt)
        tau_s, stiffness_s, damping_s = support.evaluate(state.position, rotation, terms)
        _add_forces(tau, stiffness, damping, servo_tau, servo_k, servo_d, tau_s, stiffness_s, damping_s)
        effort = servo.effort
        report = tunnel.report
        positions[k], quats[k] = state.position, state.quat
        connecting_forces[k] = support.wrenches_world[:, 3:]
        q = state.q
        normal, slipping = report.normal_force, report.slipping
        rows[k, :10] = (
            t, activation, q[0], q[1], command[0], command[1], normal[0], normal[1], effort[0], effort[1],
        )  # fmt: skip
        rows[k, 16:] = (offset[0], offset[1], slipping[0], slipping[1])
        if k < steps:
            stepper.step(state, terms, dt, tau, stiffness, damping, rotation)
    module_force = connecting_forces.sum(axis=1)
    rows[:, 10], rows[:, 11] = module_force[:, 1], module_force[:, 2]
    rows[:, 12:15] = model.com_world_many(positions, quats, rows[:, 2:4]) - com0
    rows[:, 15] = positions[:, 2]
    result = SimResult("am", columns, rows)
    _summarise_am(result, gains)
    return result


def _first_time_at_least(t: np.ndarray, values: np.ndarray, threshold: float, after: float = 0.0) -> float:
    index = np.nonzero((values >= threshold) & (t >= after))[0]
    return float(t[index[0]]) if index.size else math.nan


def _max_or_nan(values: np.ndarray) -> float:
    return float(np.max(values)) if values.size else math.nan


def _summarise_am(result: SimResult, gains: Gains) -> None:
    t = result.column("time_s")
    right, left = result.column("normal_force_right_N"), result.column("normal_force_left_N")
    target = gains.gait.anchoring_force
    threshold = target - gains.gait.force_tolerance
    noise_on = np.abs(result.column("noise_right_m")) > 0
    com = np.stack([result.column(c) for c in ("com_dx_m", "com_dy_m", "com_dz_m")], axis=1)
    summary = {
        "right_reaches_anchoring_s": _first_time_at_least(t, right, threshold),
        "left_reaches_anchoring_s": _first_time_at_least(t, left, threshold),
        "right_reaches_anchoring_again_s": _first_time_at_least(t, right, threshold, AM_SCHEDULE[2][0]),
        "left_reaches_anchoring_again_s": _first_time_at_least(t, left, threshold, AM_SCHEDULE[2][0]),
        "right_first_contact_s": _first_time_at_least(t, right, 1e-9),
        "left_first_contact_s": _first_time_at_least(t, left, 1e-9),
        "force_before_noise_right_N": float(right[t < AM_SCHEDULE[0][0] + NOISE_SETTLE_TIME][-1]),
        "force_before_noise_left_N": float(left[t < AM_SCHEDULE[0][0] + NOISE_SETTLE_TIME][-1]),
        "noise_peak_force_deviation_N": float(
            np.max(np.abs(np.concatenate((right[noise_on], left[noise_on])) - target))
        )
        if noise_on.any()
        else 0.0,
        "released_force_max_N": _max_or_nan(
            np.maximum(right, left)[(t > AM_SCHEDULE[1][0] + 2.0) & (t < AM_SCHEDULE[2][0])]
        ),
        "com_max_displacement_m": float(np.max(np.linalg.norm(com, axis=1))),
        "body_z_max_m": float(np.max(np.abs(result.column("body_z_m")))),
        "target_N": target,
    }
    result.summary = summary


# ---------------------------------------------------------------------------------------------- PM


def simulate_pm(
    robot: RobotParams,
    gains: Gains,
    duration: float = PM_DURATION,
    physics_rate: float = PHYSICS_RATE,
    noise_power: float = NOISE_POWER,
    seed: int = NOISE_SEED,
    module: str = "bpm",
    plant: PlantParams | None = None,
) -> SimResult:
    """Elongate / contract a propulsion module held at O0, position PID of the paper, noise."""
    plant = plant if plant is not None else load_plant_params(robot=robot)
    dt, substeps = _rates(gains, physics_rate)
    model = build_propulsion_model(robot, module)
    servo = VelocityServo(model, robot.transmission.propulsion_max_force, plant.model)
    control = PropulsionControl(robot, gains, module)
    stepper = ImplicitEulerStepper(model, fixed_base=True)
    state = ModuleState.at_rest(model)
    servo.reset(state.q)
    noise = BandLimitedNoise(noise_power, NOISE_SAMPLE_TIME, model.nj, seed)
    steps = int(round(duration / dt))
    columns = [
        "time_s", "activation", "q_pm_m", "target_m", "qdot_cmd_m_per_s", "actuator_force_N",
        "f0_moment_x_Nm", "f0_moment_y_Nm", "f0_moment_z_Nm", "f0_force_x_N", "f0_force_y_N", "f0_force_z_N",
        "noise_m",
    ]  # fmt: skip
    rows = np.zeros((steps + 1, len(columns)))
    command = np.zeros(1)
    activation, offset = FORWARD, np.zeros(1)
    for k in range(steps + 1):
        t = k * dt
        terms = stepper.terms(state)
        if k % substeps == 0:
            activation, since = _activation_at(PM_SCHEDULE, t)
            command = np.array([control.update(activation, True, float(state.q[0]), dt * substeps)])
            offset = noise(t, t - since >= NOISE_SETTLE_TIME)
        servo_tau, servo_k, servo_d = servo.update(state.q, state.nu[6:], command, dt, offset)
        effort = servo.effort
        tau = np.zeros(model.nv)
        tau[6:] = servo_tau
        stiffness = np.zeros((model.nv, model.nv))
        damping = np.zeros((model.nv, model.nv))
        stiffness[6:, 6:] = np.diag(servo_k)
        damping[6:, 6:] = np.diag(servo_d)
        q_before = float(state.q[0])
        if k < steps:
            stepper.step(state, terms, dt, tau, stiffness, damping)
        wrench = stepper.support_wrench  # reference frame of the PM is O0
        rows[k] = (
            t,
            activation,
            q_before,
            control.target(activation),
            command[0],
            effort[0],
            *wrench,
            offset[0],
        )
    rows[-1, 6:12] = rows[-2, 6:12]
    result = SimResult("pm", columns, rows)
    t = result.column("time_s")
    q = result.column("q_pm_m")
    moment = result.column("f0_moment_z_Nm")
    result.summary = {
        "max_elongation_m": float(q.max()),
        "min_after_contract_m": float(q[t > PM_SCHEDULE[1][0] + NOISE_SETTLE_TIME].min()),
        "static_moment_retracted_Nm": float(moment[1]),
        "static_moment_elongated_Nm": float(
            moment[(t > PM_SCHEDULE[1][0] - 1.0) & (t < PM_SCHEDULE[1][0])].mean()
        ),
        "noise_peak_position_error_mm": float(
            1e3
            * np.max(np.abs(q - result.column("target_m"))[(t > NOISE_SETTLE_TIME) & (t < PM_SCHEDULE[1][0])])
        ),
        "max_actuator_force_N": float(np.max(np.abs(result.column("actuator_force_N")))),
    }
    return result


# ---------------------------------------------------------------------------------------------- EHM


def _drilling_load(
    drilling: DrillingModel, robot: RobotParams, plant: PlantParams, speed: float
) -> tuple[float, float, float]:
    """Feed rate, feed force and cutting moment of the EHM scenario at drill speed ``speed``."""
    engagement = min(max(speed / robot.drilling.drilling_speed, 0.0), 1.0)
    feed_rate = plant.drilling.paper_feed_rate * engagement**2
    return feed_rate, drilling.feed_force(feed_rate, speed), drilling.cutting_moment(feed_rate, speed)


def simulate_ehm(
    robot: RobotParams,
    gains: Gains,
    duration: float = EHM_DURATION,
    physics_rate: float = PHYSICS_RATE,
    plant: PlantParams | None = None,
) -> SimResult:
    """Drill spin-up through the first-order command lag; drilling force and moment while turning."""
    plant = plant if plant is not None else load_plant_params(robot=robot)
    dt, substeps = _rates(gains, physics_rate)
    model = build_excavation_model(robot)
    servo = VelocityServo(model, robot.transmission.drill_max_torque, plant.model)
    control = DrillControl(robot, gains)
    drilling = DrillingModel.from_params(robot, plant=plant)
    stepper = ImplicitEulerStepper(model, fixed_base=True)
    state = ModuleState.at_rest(model)
    servo.reset(state.q)
    _, o0_position = model.frame_placement("O0", state.q)
    to_o0 = force_transform(np.eye(3), o0_position)
    steps = int(round(duration / dt))
    columns = [
        "time_s", "drill_on", "drill_speed_rad_per_s", "speed_reference_rad_per_s", "speed_command_rad_per_s",
        "pid_output_rad_per_s", "feed_rate_m_per_s", "feed_force_N", "cutting_moment_Nm", "motor_torque_Nm",
        "f0_moment_x_Nm", "f0_moment_y_Nm", "f0_moment_z_Nm", "f0_force_x_N", "f0_force_y_N", "f0_force_z_N",
    ]  # fmt: skip
    rows = np.zeros((steps + 1, len(columns)))
    command = np.zeros(1)
    drill_on = False
    reference_speed = robot.drilling.drilling_speed
    for k in range(steps + 1):
        t = k * dt
        terms = stepper.terms(state)
        speed = float(state.nu[6])
        if k % substeps == 0:
            drill_on = EHM_DRILL_ON[0] <= t < EHM_DRILL_ON[1]
            command = np.array([control.update(drill_on, speed, dt * substeps)])
        feed_rate, feed_force, moment = _drilling_load(drilling, robot, plant, speed)
        # The moment depends on the speed (above the reference speed it falls as 1/n, a negative
        # damping stronger than the drill's inertia tolerates explicitly): take dM/dw implicitly.
        moment_slope = (_drilling_load(drilling, robot, plant, speed + 1e-6)[2] - moment) / 1e-6
        # The face pushes the bit back along -x and resists its rotation (paper: [M 0 0 -F 0 0]).
        load = np.array([-math.copysign(moment, speed), 0.0, 0.0, -feed_force, 0.0, 0.0])
        tau = model.wrench_force("O3", load, terms)
        servo_tau, servo_k, servo_d = servo.update(state.q, state.nu[6:], command, dt)
        effort = servo.effort
        tau[6:] += servo_tau
        stiffness = np.zeros((model.nv, model.nv))
        damping = np.zeros((model.nv, model.nv))
        stiffness[6:, 6:] = np.diag(servo_k)
        damping[6:, 6:] = np.diag(servo_d)
        damping[6, 6] += moment_slope
        if k < steps:
            stepper.step(state, terms, dt, tau, stiffness, damping)
        wrench = to_o0 @ stepper.support_wrench
        filtered = control.pid.filtered_reference
        rows[k] = (
            t, drill_on, speed, control.reference if filtered is None else filtered, command[0],
            control.pid_output, feed_rate, feed_force, moment,
            effort[0], *wrench,
        )  # fmt: skip
    rows[-1, 10:] = rows[-2, 10:]
    result = SimResult("ehm", columns, rows)
    t = result.column("time_s")
    moment = result.column("cutting_moment_Nm")
    on = (t >= EHM_DRILL_ON[0]) & (t < EHM_DRILL_ON[1])
    result.summary = {
        "final_speed_rad_per_s": float(result.column("drill_speed_rad_per_s")[on][-1]),
        # Peak-to-peak speed over the last 2 s of drilling (a limit cycle shows up here).
        "speed_ripple_rad_per_s": float(
            np.ptp(result.column("drill_speed_rad_per_s")[on & (t >= EHM_DRILL_ON[1] - 2.0)])
        ),
        "reference_speed_rad_per_s": reference_speed,
        "steady_feed_force_N": float(result.column("feed_force_N")[on][-1]),
        "steady_cutting_moment_Nm": float(moment[on][-1]),
        "max_moment_rate_Nm_per_s": float(np.max(np.abs(np.diff(moment) / np.diff(t)))),
        "time_to_90pct_moment_s": _first_time_at_least(t, moment, 0.9 * moment[on][-1]) - EHM_DRILL_ON[0],
        "max_motor_torque_Nm": float(np.max(np.abs(result.column("motor_torque_Nm")))),
    }
    return result


# ---------------------------------------------------------------------------------------------- output


def write_csv(result: SimResult, path: Path) -> None:
    header = ",".join(result.columns)
    np.savetxt(path, result.data, delimiter=",", header=header, comments="", fmt="%.9g")


def plot(result: SimResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.column("time_s")
    c = result.column
    if result.module == "am":
        fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
        axes[0].plot(t, 1e3 * c("q_right_m"), label="$q_1$ right pad ($E^*$ = stiff)")
        axes[0].plot(t, 1e3 * c("q_left_m"), label="$q_2$ left pad (soft)")
        axes[0].axhline(15.0, color="grey", lw=0.7, ls="--", label="wall (15 mm)")
        axes[0].set_ylabel("joint position [mm]")
        axes[1].plot(t, c("normal_force_right_N"), label="$F_{n,R}$")
        axes[1].plot(t, c("normal_force_left_N"), label="$F_{n,L}$")
        axes[1].plot(t, c("actuator_force_right_N"), lw=0.7, ls=":", label="$F_{m,R}$")
        axes[1].plot(t, c("actuator_force_left_N"), lw=0.7, ls=":", label="$F_{m,L}$")
        axes[1].set_ylabel("pad forces [N]")
        axes[2].plot(t, c("connecting_force_z_N"), label="$f_0 + f_4$: $F_z$ (pad axis)")
        axes[2].plot(t, c("connecting_force_y_N"), label="$f_0 + f_4$: $F_y$ (vertical)")
        axes[2].set_ylabel("forces on the module [N]")
        axes[3].plot(t, 1e6 * c("com_dz_m"), label="CoM $\\Delta z$")
        axes[3].plot(t, 1e6 * c("com_dy_m"), label="CoM $\\Delta y$")
        axes[3].plot(t, 1e6 * c("body_z_m"), lw=0.7, label="body $z$")
        axes[3].set_ylabel("displacement [um]")
        fig.suptitle("AM: joint positions and forces (right pad E* = stiff soil, left pad soft soil)")
    elif result.module == "pm":
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        axes[0].plot(t, 1e3 * c("q_pm_m"), label="$q_{PM}$")
        axes[0].plot(t, 1e3 * c("target_m"), ls="--", label="reference")
        axes[0].set_ylabel("joint position [mm]")
        axes[1].plot(t, c("actuator_force_N"), label="$F_m$")
        axes[1].plot(t, c("f0_force_x_N"), label="$f_0$: $F_x$")
        axes[1].plot(t, c("f0_force_y_N"), label="$f_0$: $F_y$")
        axes[1].set_ylabel("force [N]")
        axes[2].plot(t, c("f0_moment_z_Nm"), label="$f_0$: moment about paper $z$ (= REP 103 $-y$)")
        axes[2].set_ylabel("moment [N m]")
        fig.suptitle("PM: elongation and the wrench at $O_0$")
    else:
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        axes[0].plot(t, c("drill_speed_rad_per_s"), label="drill speed $\\dot q_D$")
        axes[0].plot(t, c("speed_reference_rad_per_s"), ls="--", label="reference")
        axes[0].plot(t, c("speed_command_rad_per_s"), ls=":", label="motor command (after the 0.2 s lag)")
        axes[0].set_ylabel("speed [rad/s]")
        axes[1].plot(t, c("feed_force_N"), label="feed force $F_f$")
        axes[1].plot(t, -c("f0_force_x_N"), ls=":", label="$-f_0$: $F_x$")
        axes[1].set_ylabel("force [N]")
        axes[2].plot(t, c("cutting_moment_Nm"), label="cutting moment $M_{exc}$")
        axes[2].plot(t, c("motor_torque_Nm"), ls=":", label="motor torque")
        axes[2].set_ylabel("moment [N m]")
        fig.suptitle("EHM: spin-up through the first-order command lag and drilling load")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


SIMULATIONS = {"am": simulate_am, "pm": simulate_pm, "ehm": simulate_ehm}


def run(
    module: str,
    out: Path,
    robot: RobotParams | None = None,
    gains: Gains | None = None,
    plant: PlantParams | None = None,
) -> SimResult:
    robot = robot if robot is not None else load_robot_params()
    gains = gains if gains is not None else load_gains()
    plant = plant if plant is not None else load_plant_params(robot=robot)
    out.mkdir(parents=True, exist_ok=True)
    result = SIMULATIONS[module](robot, gains, plant=plant)
    write_csv(result, out / f"{module}.csv")
    plot(result, out / f"{module}.png")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="module_sim", description=__doc__.split("\n\n")[0])
    parser.add_argument("--module", choices=sorted(SIMULATIONS), required=True)
    parser.add_argument("--out", type=Path, default=Path("module_sim_out"), help="output directory")
    parser.add_argument(
        "--robot", type=Path, default=None, help="robot.yaml to use (default: the packaged one)"
    )
    parser.add_argument(
        "--gains", type=Path, default=None, help="gains.yaml to use (default: the packaged one)"
    )
    parser.add_argument(
        "--plant", type=Path, default=None, help="plant.yaml to use (default: the packaged one)"
    )
    args = parser.parse_args(argv)
    try:
        robot = load_robot_params(args.robot)
        gains = load_gains(args.gains)
        plant = load_plant_params(args.plant, robot)
        start = time.perf_counter()
        result = run(args.module, args.out, robot, gains, plant)
        wall = time.perf_counter() - start
    except (ValueError, RuntimeError) as exc:
        print(f"module_sim: {exc}", file=sys.stderr)
        return 1
    print(f"module_sim {args.module}: {result.data[-1, 0]:.1f} s simulated in {wall:.2f} s wall time")
    for key, value in result.summary.items():
        print(f"  {key}: {value:.6g}" if isinstance(value, float) else f"  {key}: {value}")
    print(f"  wrote {args.out / (args.module + '.csv')} and {args.out / (args.module + '.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
