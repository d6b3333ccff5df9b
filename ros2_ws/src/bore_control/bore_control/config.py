"""Load and validate the gains file; the robot's parameters are bore_description's.

``bore_control/config/gains.yaml`` is the single source of truth for every number of the
controllers and the gait; the robot file and its loader live in :mod:`bore_description.params`
(re-exported here, so ``bore_control.config.load_robot_params`` keeps working for one release).
Each section maps onto a frozen dataclass whose fields carry their valid range (see
bore_description.params for the rules and messages).

Pure Python (PyYAML only): no rclpy import.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# The robot half of the configuration is bore_description's; re-exported for one release.
from bore_description.params import (
    ROBOT_ENV,  # noqa: F401
    ROBOT_FILE,  # noqa: F401
    Anchor,  # noqa: F401
    Drill,  # noqa: F401
    ExcavationHead,  # noqa: F401
    Geometry,  # noqa: F401
    ParameterError,  # noqa: F401
    Propulsion,  # noqa: F401
    RobotParams,  # noqa: F401
    Transmission,  # noqa: F401
    choice,
    load_robot_params,  # noqa: F401
    nonneg,  # noqa: F401
    positive,  # noqa: F401
    read_yaml,
    register_validator,
    robot_file,  # noqa: F401
    robot_params_from_dict,  # noqa: F401
    validated,
    value_range,
    with_overrides,  # noqa: F401
    within,  # noqa: F401
)

CONFIG_DIR = Path(__file__).resolve().parent / "config"
GAINS_FILE = CONFIG_DIR / "gains.yaml"
GAINS_ENV = "BORE_GAINS_CONFIG"


def gains_file() -> Path:
    """The gains.yaml loaded by default: ``$BORE_GAINS_CONFIG`` if set (non-empty), else the packaged one."""
    value = os.environ.get(GAINS_ENV, "")
    return Path(value) if value else GAINS_FILE


# --------------------------------------------------------------------------- gains and gait


@dataclass(frozen=True)
class AnchorGains:
    kp: float = nonneg(1e6)
    ki: float = nonneg(1e6)
    kd: float = nonneg(1e6)
    derivative_filter_tau: float = nonneg(10.0)
    retract_position: float = within(0.0, 0.025)
    retract_gain: float = positive(1e6)
    centring_gain: float = nonneg(1e3)  # 1/s, differential mode: pad travel difference to zero
    #: per_pad: the paper's force PID on each pad; common_differential: one PID on the mean force
    #: plus the centring loop on the pad travel difference
    law: str = choice("per_pad", "common_differential")
    #: activation -1: paper = backwards motion at the motor's speed limit (to the stroke minimum);
    #: retract_to = a P loop to retract_position
    release: str = choice("paper", "retract_to")


@dataclass(frozen=True)
class PropulsionGains:
    kp: float = nonneg(1e6)
    ki: float = nonneg(1e6)
    kd: float = nonneg(1e6)
    derivative_filter_tau: float = nonneg(10.0)


@dataclass(frozen=True)
class DrillGains:
    kp: float = nonneg(1e6)
    ki: float = nonneg(1e6)
    kd: float = nonneg(1e6)
    reference_filter_tau: float = nonneg(10.0)
    command_filter_tau: float = nonneg(10.0)  # first-order lag on the PID's motor command


@dataclass(frozen=True)
class GaitParams:
    anchoring_force: float = positive(1e4)
    force_tolerance: float = nonneg(1e4)
    anchor_dwell: float = nonneg(60.0)
    release_force: float = positive(1e4)
    holding_force: float = positive(1e4)
    pm_safety_threshold: float = within(0.0, 0.010)
    position_tolerance: float = positive(0.005)
    cycles: int = field(metadata=value_range(1, 1000))
    mission_feed_rate: float = positive(0.1)
    stale_timeout: float = positive(60.0)
    stale_resume_max: int = field(metadata=value_range(0, 1000))
    stale_resume_window: float = positive(1e5)
    stale_hold_limit: float = positive(1e5)
    engage_hysteresis: float = nonneg(1e3)
    clear_hysteresis: float = nonneg(1e3)
    engaging_time_limit: float = positive(1e5)
    drilling_time_limit: float = positive(1e5)
    elongating_bpm_time_limit: float = positive(1e5)
    locking_fam_time_limit: float = positive(1e5)
    contracting_bpm_time_limit: float = positive(1e5)
    locking_bam_time_limit: float = positive(1e5)
    feed_torque_fraction: float = field(metadata=value_range(0.0, 1.0, lo_open=True))
    feed_force_limit: float = positive(1e5)
    feed_adapt_rate: float = positive(1e3)
    feed_scale_min: float = field(metadata=value_range(0.0, 1.0, lo_open=True))
    slip_feed_fraction: float = field(metadata=value_range(0.0, 1.0, lo_open=True))
    head_hold_gain: float = nonneg(1e3)
    #: the profile the switches were set from (PROFILES): paper or load-aware
    mode: str = choice("paper", "load-aware")
    #: paper: the DPM feeds at mission_feed_rate; load_aware: scaled by the drill's speed ratio and
    #: limited by the measured cutting moment and feed force (feed_* entries)
    feed: str = choice("paper", "load_aware")
    #: ELONGATING_BPM: independent = the DPM's and the BPM's own position PIDs, the phase ends with
    #: both at their targets; head_hold = the DPM follows the BPM (x_DPM + x_BPM held, head_hold_gain)
    elongation: str = choice("independent", "head_hold")
    #: none: the paper's table as it is; anchorage: never release the last engaged anchor, no
    #: propulsion until the released anchor is clear
    interlock: str = choice("none", "anchorage")
    #: constant: anchoring_force; load_aware: the load_aware_* target following the axial load
    anchor_target: str = choice("constant", "load_aware")
    #: safety_threshold: strokes end pm_safety_threshold short of the limits; actuator_margin:
    #: load_aware_stroke_margin short
    stroke_end: str = choice("safety_threshold", "actuator_margin")
    load_aware_friction: float = field(metadata=value_range(0.0, 2.0, lo_open=True))
    load_aware_friction_min: float = field(metadata=value_range(0.0, 2.0, lo_open=True))
    load_aware_slip_fraction: float = field(metadata=value_range(0.0, 1.0, lo_open=True))
    load_aware_slip_ticks: int = field(metadata=value_range(1, 1000))
    load_aware_margin: float = within(1.0, 10.0)
    load_aware_force_min: float = positive(1e4)
    load_aware_force_max: float = positive(1e4)
    load_aware_force_fall_tau: float = nonneg(100.0)
    load_aware_stroke_margin: float = within(0.0, 0.010)


def pm_threshold(gait: GaitParams) -> float:
    """How far short of their stroke limits the propulsion modules stop (m): the paper's safety
    threshold, or with ``stroke_end: actuator_margin`` the actuator's position limit (the material margin)."""
    return gait.load_aware_stroke_margin if gait.stroke_end == "actuator_margin" else gait.pm_safety_threshold


#: Every departure of the controller and the gait from the paper, as a switch of gains.yaml:
#: dotted key -> (the paper's value, the project's improved value). docs/deviations.md has a row
#: for each, with its effect on the default mission.
SWITCHES: dict[str, tuple[Any, Any]] = {
    "anchor.law": ("per_pad", "common_differential"),
    "anchor.release": ("paper", "retract_to"),
    "gait.anchor_dwell": (0.0, 0.2),
    "gait.feed": ("paper", "load_aware"),
    "gait.elongation": ("independent", "head_hold"),
    "gait.interlock": ("none", "anchorage"),
    "gait.anchor_target": ("constant", "load_aware"),
    "gait.stroke_end": ("safety_threshold", "actuator_margin"),
}

#: The named profiles (``--gait``): paper = every switch at the paper's value (the paper's
#: activation table, per-pad force PIDs, independent PM position PIDs, +-1 activations, nothing
#: else); load-aware = the project's controller, every switch at its improved value.
PROFILES: dict[str, dict[str, Any]] = {
    "paper": {key: values[0] for key, values in SWITCHES.items()},
    "load-aware": {key: values[1] for key, values in SWITCHES.items()},
}


def profile_overrides(profile: str) -> dict[str, Any]:
    """The :func:`with_overrides` changes that set ``gait.mode`` to ``profile`` and every switch to
    its value in that profile."""
    if profile not in PROFILES:
        raise ParameterError([f"gait.mode = {profile!r}: expected one of {', '.join(PROFILES)}"])
    changes: dict[str, Any] = {"gait__mode": profile}
    changes.update({key.replace(".", "__"): value for key, value in PROFILES[profile].items()})
    return changes


def profile_gains(gains: Gains, profile: str, **changes: Any) -> Gains:
    """``gains`` with the profile ``profile`` applied (:func:`profile_overrides`), then ``changes``
    (``with_overrides`` keys, e.g. a single switch flipped back)."""
    return with_overrides(gains, **{**profile_overrides(profile), **changes})


def switch_values(gains: Gains) -> dict[str, Any]:
    """Every switch's value in ``gains`` (dotted key -> value)."""
    values = {}
    for key in SWITCHES:
        section, name = key.split(".")
        values[key] = getattr(getattr(gains, section), name)
    return values


def off_profile(gains: Gains) -> list[str]:
    """The switches whose value differs from the profile ``gains.gait.mode`` names (a file that
    flips single switches); empty for a pure profile."""
    profile = PROFILES[gains.gait.mode]
    return [key for key, value in switch_values(gains).items() if value != profile[key]]


@dataclass(frozen=True)
class Gains:
    """Controller gains and gait parameters (gains.yaml)."""

    anchor: AnchorGains
    propulsion: PropulsionGains
    drill: DrillGains
    gait: GaitParams
    control_rate: float = field(metadata=value_range(1.0, 10000.0))


def _cross_checks_gains(g: Gains, problems: list[str]) -> None:
    """Combinations of gait entries with which a mission can never complete."""
    gait = g.gait
    if gait.force_tolerance >= gait.anchoring_force:
        problems.append(
            f"gait.force_tolerance = {gait.force_tolerance!r}: must be below gait.anchoring_force = "
            f"{gait.anchoring_force!r}"
        )
    if gait.release_force >= gait.anchoring_force - gait.force_tolerance:
        problems.append(
            f"gait.release_force = {gait.release_force!r}: must be below the anchored threshold "
            f"{gait.anchoring_force - gait.force_tolerance:g}"
        )
    engage = gait.holding_force + gait.engage_hysteresis
    if gait.anchoring_force < engage:
        # The pads are servoed to the anchoring force: below this the interlock never lets an anchor go.
        problems.append(
            f"gait.anchoring_force = {gait.anchoring_force!r}: must be at least gait.holding_force + "
            f"gait.engage_hysteresis = {gait.holding_force:g} + {gait.engage_hysteresis:g} = {engage:g} N "
            f"(an anchor servoed to less never counts as engaged, so the other is never released)"
        )
    if gait.clear_hysteresis >= gait.release_force:
        problems.append(
            f"gait.clear_hysteresis = {gait.clear_hysteresis!r}: must be below gait.release_force = "
            f"{gait.release_force!r} (a released anchor would never count as clear)"
        )
    if gait.release_force >= gait.holding_force:
        problems.append(
            f"gait.release_force = {gait.release_force!r}: must be below gait.holding_force = "
            f"{gait.holding_force!r} (an anchor cannot be clear and engaged at once)"
        )
    anchored = gait.holding_force + gait.engage_hysteresis + gait.force_tolerance
    if gait.load_aware_force_min < anchored:
        # An anchor servoed to the floor must count as anchored and engaged, or the gait never goes on.
        problems.append(
            f"gait.load_aware_force_min = {gait.load_aware_force_min!r}: must be at least "
            f"gait.holding_force + gait.engage_hysteresis + gait.force_tolerance = {anchored:g} N"
        )
    if gait.load_aware_force_max < gait.load_aware_force_min:
        problems.append(
            f"gait.load_aware_force_max = {gait.load_aware_force_max!r}: must be at least "
            f"gait.load_aware_force_min = {gait.load_aware_force_min!r}"
        )
    if gait.load_aware_friction_min > gait.load_aware_friction:
        problems.append(
            f"gait.load_aware_friction_min = {gait.load_aware_friction_min!r}: must not exceed "
            f"gait.load_aware_friction = {gait.load_aware_friction!r}"
        )
    for name in ("engaging", "locking_fam", "locking_bam"):
        limit = getattr(gait, f"{name}_time_limit")
        if limit <= gait.anchor_dwell:
            problems.append(
                f"gait.{name}_time_limit = {limit!r}: must exceed gait.anchor_dwell = {gait.anchor_dwell!r} "
                f"(the state ends only after the anchor has been anchored that long)"
            )


def mission_problems(robot: RobotParams, gains: Gains) -> list[str]:
    """What makes a mission with these (each valid) parameters impossible: a state's time limit
    below the least time the state needs at the configured speeds (strokes over the top speed)."""
    g = gains.gait
    problems: list[str] = []
    threshold = pm_threshold(g)
    threshold_name = (
        "load_aware_stroke_margin" if g.stroke_end == "actuator_margin" else "pm_safety_threshold"
    )
    dpm_travel = (robot.dpm.stroke_max - robot.dpm.stroke_min) - 2.0 * threshold
    bpm_travel = (robot.bpm.stroke_max - robot.bpm.stroke_min) - 2.0 * threshold
    for name, travel in (("dpm", dpm_travel), ("bpm", bpm_travel)):
        if travel <= 2.0 * g.position_tolerance:
            problems.append(
                f"gait.{threshold_name} = {threshold!r}: leaves {travel * 1e3:g} mm of the "
                f"{name} stroke, no more than 2 gait.position_tolerance"
            )
    if g.anchor_target == "load_aware" and g.load_aware_force_max > robot.transmission.anchor_max_force:
        problems.append(
            f"gait.load_aware_force_max = {g.load_aware_force_max!r}: above transmission.anchor_max_force = "
            f"{robot.transmission.anchor_max_force!r} N, the pads can never press that hard"
        )
    if g.anchoring_force > robot.transmission.anchor_max_force:
        problems.append(
            f"gait.anchoring_force = {g.anchoring_force!r}: above transmission.anchor_max_force = "
            f"{robot.transmission.anchor_max_force!r} N, the pads can never press that hard"
        )
    if problems:
        return problems
    pm_speed = robot.transmission.propulsion_motor_max_speed * robot.transmission.propulsion_ratio
    drilling = (dpm_travel - g.position_tolerance) / g.mission_feed_rate
    needs = {
        # The DPM feeds at most at the mission feed rate while drilling.
        "drilling": (
            drilling,
            f"the DPM's {dpm_travel * 1e3:g} mm at gait.mission_feed_rate = {g.mission_feed_rate:g} m/s",
        ),
        # The PMs run at most at the motor's top speed.
        "elongating_bpm": (
            (max(dpm_travel, bpm_travel) - g.position_tolerance) / pm_speed,
            f"the BPM's {bpm_travel * 1e3:g} mm at the top propulsion speed {pm_speed * 1e3:g} mm/s",
        ),
        "contracting_bpm": (
            (bpm_travel - g.position_tolerance) / pm_speed,
            f"the BPM's {bpm_travel * 1e3:g} mm at the top propulsion speed {pm_speed * 1e3:g} mm/s",
        ),
    }
    for name, (need, why) in needs.items():
        limit = getattr(g, f"{name}_time_limit")
        if limit < need:
            problems.append(
                f"gait.{name}_time_limit = {limit!r}: shorter than the {need:.4g} s the state needs at "
                f"least ({why})"
            )
    return problems


def check_mission(robot: RobotParams, gains: Gains, source: str = "") -> None:
    """Raise :class:`ParameterError` with :func:`mission_problems`, if any."""
    problems = mission_problems(robot, gains)
    if problems:
        raise ParameterError(problems, source)


def gains_from_dict(data: Mapping[str, Any], source: str = "") -> Gains:
    """Validate ``data`` (the content of gains.yaml) and return the gains."""
    return validated(Gains, data, source, _cross_checks_gains)


def load_gains(path: str | Path | None = None) -> Gains:
    """Load gains.yaml (:func:`gains_file` unless ``path`` is given) and validate it."""
    path = Path(path) if path is not None else gains_file()
    return gains_from_dict(read_yaml(path), str(path))


register_validator(Gains, gains_from_dict)
