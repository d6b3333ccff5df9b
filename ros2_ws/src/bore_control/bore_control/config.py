"""Load and validate the robot/soil parameter file and the gains file.

The two YAML files in ``bore_control/config`` are the single source of truth for every number
of the robot and its controllers. Each section maps onto a frozen dataclass whose fields carry
their valid range; loading rejects unknown keys, missing keys, wrong types and out-of-range
values with a :class:`ParameterError` that names every bad entry, its value and the valid range.

Pure Python (PyYAML only): no rclpy import, so the dynamics library, module simulations and
unit tests use it directly.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

CONFIG_DIR = Path(__file__).resolve().parent / "config"
ROBOT_FILE = CONFIG_DIR / "robot.yaml"
GAINS_FILE = CONFIG_DIR / "gains.yaml"
# Environment variables that select the files loaded when no path is given: one setting reaches
# every node process (they inherit the environment) and the in-process code alike.
ROBOT_ENV = "BORE_ROBOT_CONFIG"
GAINS_ENV = "BORE_GAINS_CONFIG"
# Sections of robot.yaml a soil file may override.
SOIL_SECTIONS = ("soil", "drilling")


def robot_file() -> Path:
    """The robot.yaml loaded by default: ``$BORE_ROBOT_CONFIG`` if set (non-empty), else the packaged one."""
    value = os.environ.get(ROBOT_ENV, "")
    return Path(value) if value else ROBOT_FILE


def gains_file() -> Path:
    """The gains.yaml loaded by default: ``$BORE_GAINS_CONFIG`` if set (non-empty), else the packaged one."""
    value = os.environ.get(GAINS_ENV, "")
    return Path(value) if value else GAINS_FILE


class ParameterError(ValueError):
    """One or more parameters are missing, unknown, of the wrong type or out of range."""

    def __init__(self, problems: list[str], source: str = "") -> None:
        self.problems = list(problems)
        where = f" in {source}" if source else ""
        super().__init__(f"invalid parameters{where}:\n  " + "\n  ".join(self.problems))


def _range(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> dict:
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open}


def positive(hi: float = math.inf) -> Any:
    """A float field that must be > 0 (and <= hi)."""
    return field(metadata=_range(0.0, hi, lo_open=True))


def nonneg(hi: float = math.inf) -> Any:
    """A float field that must be >= 0 (and <= hi)."""
    return field(metadata=_range(0.0, hi))


def within(lo: float, hi: float) -> Any:
    """A float field in the closed range [lo, hi]."""
    return field(metadata=_range(lo, hi))


def _describe(meta: Mapping[str, Any]) -> str:
    left = "(" if meta["lo_open"] else "["
    right = ")" if meta["hi_open"] or math.isinf(meta["hi"]) else "]"
    hi = "inf" if math.isinf(meta["hi"]) else f"{meta['hi']:g}"
    return f"{left}{meta['lo']:g}, {hi}{right}"


def _in_range(value: float, meta: Mapping[str, Any]) -> bool:
    lo_ok = value > meta["lo"] if meta["lo_open"] else value >= meta["lo"]
    hi_ok = value < meta["hi"] if meta["hi_open"] else value <= meta["hi"]
    return lo_ok and hi_ok


# --------------------------------------------------------------------------- robot and soil


@dataclass(frozen=True)
class Geometry:
    module_diameter: float = positive(1.0)
    drill_diameter: float = positive(1.0)
    pad_length: float = positive(0.5)
    pad_width: float = positive(0.5)
    pad_thickness: float = positive(0.1)


@dataclass(frozen=True)
class ExcavationHead:
    body_length: float = positive(1.0)
    body_mass: float = positive(100.0)
    drill_length: float = positive(1.0)
    drill_mass: float = positive(100.0)
    drill_radius_of_gyration: float = positive(0.5)


@dataclass(frozen=True)
class Propulsion:
    length: float = positive(1.0)
    body_mass: float = positive(100.0)
    slider_mass: float = positive(100.0)
    stroke_min: float = within(0.0, 0.020)  # paper: 0..20 mm
    stroke_max: float = within(0.0, 0.020)


@dataclass(frozen=True)
class Anchor:
    body_length: float = positive(1.0)
    body_mass: float = positive(100.0)
    pad_mass: float = positive(10.0)
    stroke_min: float = within(0.0, 0.025)  # paper: 0..25 mm
    stroke_max: float = within(0.0, 0.025)


@dataclass(frozen=True)
class Transmission:
    anchor_ratio: float = positive(1.0)
    anchor_motor_max_speed: float = positive(1e5)
    anchor_max_force: float = positive(1e5)
    propulsion_ratio: float = positive(1.0)
    propulsion_motor_max_speed: float = positive(1e5)
    propulsion_max_force: float = positive(1e5)
    drill_ratio: float = positive(1e3)
    drill_motor_max_speed: float = positive(1e4)
    drill_max_torque: float = positive(1e4)


@dataclass(frozen=True)
class Soil:
    youngs_modulus_composite: float = positive(1e12)
    youngs_modulus_composite_soft: float = positive(1e12)
    restitution: float = within(0.0, 1.0)
    impact_velocity_floor: float = positive(1.0)
    friction_coefficient: float = within(0.0, 2.0)
    friction_stiffness: float = positive(1e9)
    friction_damping: float = nonneg(1e7)
    radial_clearance: float = positive(0.1)


@dataclass(frozen=True)
class Drilling:
    feed_force: float = positive(1e5)
    entering_angle: float = field(metadata=_range(0.0, math.pi / 2, lo_open=True))
    paper_feed_rate: float = positive(1.0)
    drilling_speed: float = positive(1e3)
    lateral_disturbance_ratio: float = within(0.0, 1.0)


@dataclass(frozen=True)
class ModelParams:
    """Compliances of the dynamics models that the paper leaves out (ideal joints and supports)."""

    prismatic_servo_stiffness: float = within(1e3, 1e10)  # N/m
    prismatic_servo_damping: float = within(0.0, 1e6)  # N s/m
    revolute_servo_stiffness: float = within(1.0, 1e8)  # N m/rad
    revolute_servo_damping: float = within(0.0, 1e4)  # N m s/rad
    connection_stiffness: float = within(1e3, 1e10)  # N/m per connecting frame
    connection_damping: float = within(0.0, 1e6)  # N s/m
    connection_rotational_stiffness: float = within(1.0, 1e8)  # N m/rad
    connection_rotational_damping: float = within(0.0, 1e4)  # N m s/rad


@dataclass(frozen=True)
class RobotParams:
    """All robot and soil parameters (robot.yaml)."""

    geometry: Geometry
    ehm: ExcavationHead
    dpm: Propulsion
    fam: Anchor
    bpm: Propulsion
    bam: Anchor
    transmission: Transmission
    soil: Soil
    drilling: Drilling
    model: ModelParams
    gravity: float = nonneg(100.0)

    def anchor(self, module: str) -> Anchor:
        """The anchor section of ``module`` ("fam" or "bam")."""
        if module not in ("fam", "bam"):
            raise ValueError(f"unknown anchoring module {module!r}: valid are 'fam', 'bam'")
        return getattr(self, module)

    def propulsion(self, module: str) -> Propulsion:
        """The propulsion section of ``module`` ("dpm" or "bpm")."""
        if module not in ("dpm", "bpm"):
            raise ValueError(f"unknown propulsion module {module!r}: valid are 'dpm', 'bpm'")
        return getattr(self, module)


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
    cycles: int = field(metadata=_range(1, 1000))
    mission_feed_rate: float = positive(0.1)
    stale_timeout: float = positive(60.0)
    engage_hysteresis: float = nonneg(1e3)
    clear_hysteresis: float = nonneg(1e3)
    engaging_time_limit: float = positive(1e5)
    drilling_time_limit: float = positive(1e5)
    elongating_bpm_time_limit: float = positive(1e5)
    locking_fam_time_limit: float = positive(1e5)
    contracting_bpm_time_limit: float = positive(1e5)
    locking_bam_time_limit: float = positive(1e5)
    feed_torque_fraction: float = field(metadata=_range(0.0, 1.0, lo_open=True))
    feed_force_limit: float = positive(1e5)
    feed_adapt_rate: float = positive(1e3)
    feed_scale_min: float = field(metadata=_range(0.0, 1.0, lo_open=True))
    slip_feed_fraction: float = field(metadata=_range(0.0, 1.0, lo_open=True))
    head_hold_gain: float = nonneg(1e3)


@dataclass(frozen=True)
class Gains:
    """Controller gains and gait parameters (gains.yaml)."""

    anchor: AnchorGains
    propulsion: PropulsionGains
    drill: DrillGains
    gait: GaitParams
    control_rate: float = field(metadata=_range(1.0, 10000.0))


# --------------------------------------------------------------------------- loading


def _build(cls: type, data: Any, path: str, problems: list[str]) -> Any:
    """Build dataclass ``cls`` from ``data``, appending every problem found to ``problems``."""
    if not isinstance(data, Mapping):
        problems.append(f"{path or '<root>'}: expected a mapping, got {type(data).__name__} {data!r}")
        return None
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            problems.append(f"{path}{key}: unknown key (valid keys: {', '.join(fields)})")
    values: dict[str, Any] = {}
    for name, f in fields.items():
        dotted = f"{path}{name}"
        ftype = f.type if isinstance(f.type, str) else f.type.__name__
        if name not in data:
            # Say what belongs there, so the message alone is enough to fix the file.
            if dataclasses.is_dataclass(globals().get(ftype)):
                expected = f"a mapping of {ftype} keys"
            else:
                expected = f"{'an integer' if ftype == 'int' else 'a number'} in {_describe(f.metadata)}"
            problems.append(f"{dotted}: missing (expected {expected})")
            continue
        raw = data[name]
        if dataclasses.is_dataclass(globals().get(ftype)):
            values[name] = _build(globals()[ftype], raw, dotted + ".", problems)
            continue
        value = _check_value(f, raw, dotted, problems)
        if value is not None:
            values[name] = value
    if len(values) != len(fields) or any(v is None for v in values.values()):
        return None
    return cls(**values)


def _check_value(f: dataclasses.Field, raw: Any, dotted: str, problems: list[str]) -> int | float | None:
    """The value of scalar field ``f``, or None after appending what is wrong with ``raw``."""
    meta = f.metadata
    ftype = f.type if isinstance(f.type, str) else f.type.__name__
    if ftype == "int":
        if isinstance(raw, bool) or not isinstance(raw, int):
            problems.append(f"{dotted} = {raw!r}: expected an integer in {_describe(meta)}")
            return None
    elif isinstance(raw, bool) or not isinstance(raw, (int, float)):
        problems.append(f"{dotted} = {raw!r}: expected a number in {_describe(meta)}")
        return None
    if not math.isfinite(raw):
        problems.append(
            f"{dotted} = {raw!r}: out of range (not a finite number), valid range {_describe(meta)}"
        )
        return None
    if not _in_range(raw, meta):
        problems.append(f"{dotted} = {raw!r}: out of range, valid range {_describe(meta)}")
        return None
    return int(raw) if ftype == "int" else float(raw)


def _cross_checks_robot(p: RobotParams, problems: list[str]) -> None:
    for name in ("dpm", "bpm", "fam", "bam"):
        sec = getattr(p, name)
        if sec.stroke_min >= sec.stroke_max:
            problems.append(
                f"{name}.stroke_min = {sec.stroke_min!r}: must be below "
                f"{name}.stroke_max = {sec.stroke_max!r}"
            )
    clearance = 0.5 * (p.geometry.drill_diameter - p.geometry.module_diameter)
    if p.geometry.drill_diameter <= p.geometry.module_diameter:
        problems.append(
            f"geometry.drill_diameter = {p.geometry.drill_diameter!r}: must exceed "
            f"geometry.module_diameter = {p.geometry.module_diameter!r}"
        )
    elif abs(clearance - p.soil.radial_clearance) > 1e-9:
        problems.append(
            f"soil.radial_clearance = {p.soil.radial_clearance!r}: must equal (drill_diameter - "
            f"module_diameter)/2 = {clearance:g}"
        )
    for name in ("fam", "bam"):
        if getattr(p, name).stroke_max <= p.soil.radial_clearance:
            problems.append(
                f"{name}.stroke_max = {getattr(p, name).stroke_max!r}: pads must reach the wall, valid "
                f"range ({p.soil.radial_clearance:g}, 0.025]"
            )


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
    dpm_travel = (robot.dpm.stroke_max - robot.dpm.stroke_min) - 2.0 * g.pm_safety_threshold
    bpm_travel = (robot.bpm.stroke_max - robot.bpm.stroke_min) - 2.0 * g.pm_safety_threshold
    for name, travel in (("dpm", dpm_travel), ("bpm", bpm_travel)):
        if travel <= 2.0 * g.position_tolerance:
            problems.append(
                f"gait.pm_safety_threshold = {g.pm_safety_threshold!r}: leaves {travel * 1e3:g} mm of the "
                f"{name} stroke, no more than 2 gait.position_tolerance"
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


class _Yaml12FloatLoader(yaml.SafeLoader):
    """SafeLoader that reads ``2.188e6`` as a float (YAML 1.2), not as a string (YAML 1.1)."""


_Yaml12FloatLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _read_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParameterError([f"cannot read {path}: {exc.strerror or exc}"], str(path)) from exc
    except UnicodeDecodeError as exc:
        raise ParameterError([f"cannot read {path}: not a text file ({exc.reason})"], str(path)) from exc
    try:
        return yaml.load(text, Loader=_Yaml12FloatLoader)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as exc:
        # One line (the default str() spans several): what is wrong and where.
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ParameterError([f"not valid YAML: {what}{where}"], str(path)) from exc


def robot_params_from_dict(data: Mapping[str, Any], source: str = "") -> RobotParams:
    """Validate ``data`` (the content of robot.yaml) and return the parameters."""
    problems: list[str] = []
    params = _build(RobotParams, data, "", problems)
    if params is not None:
        _cross_checks_robot(params, problems)
    if problems:
        raise ParameterError(problems, source)
    return params


def gains_from_dict(data: Mapping[str, Any], source: str = "") -> Gains:
    """Validate ``data`` (the content of gains.yaml) and return the gains."""
    problems: list[str] = []
    gains = _build(Gains, data, "", problems)
    if gains is not None:
        _cross_checks_gains(gains, problems)
    if problems:
        raise ParameterError(problems, source)
    return gains


def load_robot_params(path: str | Path | None = None) -> RobotParams:
    """Load robot.yaml (:func:`robot_file` unless ``path`` is given) and validate it."""
    path = Path(path) if path is not None else robot_file()
    return robot_params_from_dict(_read_yaml(path), str(path))


def load_gains(path: str | Path | None = None) -> Gains:
    """Load gains.yaml (:func:`gains_file` unless ``path`` is given) and validate it."""
    path = Path(path) if path is not None else gains_file()
    return gains_from_dict(_read_yaml(path), str(path))


def soil_overlay_from_dict(data: Any, source: str = "") -> dict[str, dict[str, float]]:
    """Validate the content of a soil file: a ``soil:`` mapping (and optionally ``drilling:``) whose
    keys override robot.yaml's sections of the same name. Every key is optional; each given one is
    checked against its field's type and range (cross checks need the whole robot: see
    :func:`apply_soil_overlay`)."""
    problems: list[str] = []
    sections = {"soil": Soil, "drilling": Drilling}
    overlay: dict[str, dict[str, float]] = {}
    if not isinstance(data, Mapping):
        shown = "an empty file" if data is None else f"{type(data).__name__} {data!r}"
        raise ParameterError(
            [f"<root>: expected a mapping with a soil: section (and optionally drilling:), got {shown}"],
            source,
        )
    for key in data:
        if key not in sections:
            problems.append(f"{key}: unknown section (valid sections: {', '.join(SOIL_SECTIONS)})")
    if "soil" not in data:
        problems.append("soil: missing (a soil file overrides robot.yaml's soil: section)")
    for name, cls in sections.items():
        if name not in data:
            continue
        raw_section = data[name]
        if not isinstance(raw_section, Mapping):
            problems.append(f"{name} = {raw_section!r}: expected a mapping of {cls.__name__} keys")
            continue
        fields = {f.name: f for f in dataclasses.fields(cls)}
        values: dict[str, float] = {}
        for key, raw in raw_section.items():
            if key not in fields:
                problems.append(f"{name}.{key}: unknown key (valid keys: {', '.join(fields)})")
                continue
            value = _check_value(fields[key], raw, f"{name}.{key}", problems)
            if value is not None:
                values[key] = value
        overlay[name] = values
    if problems:
        raise ParameterError(problems, source)
    return overlay


def load_soil_overlay(path: str | Path) -> dict[str, dict[str, float]]:
    """Load and validate a soil file (see :func:`soil_overlay_from_dict`)."""
    return soil_overlay_from_dict(_read_yaml(Path(path)), str(path))


def apply_soil_overlay(robot_data: Mapping[str, Any], overlay: Mapping[str, Mapping[str, Any]]) -> dict:
    """A copy of robot.yaml's content with the soil file's values in place (validate it with
    :func:`robot_params_from_dict`)."""
    merged = {key: dict(value) if isinstance(value, Mapping) else value for key, value in robot_data.items()}
    for section, values in overlay.items():
        base = merged.get(section)
        merged[section] = {**(base if isinstance(base, Mapping) else {}), **values}
    return merged


def with_overrides(params: Any, **changes: Any) -> Any:
    """Return a copy of a parameter dataclass with ``changes``, re-validated.

    Nested sections are addressed with double underscores: ``soil__friction_coefficient=0.4``.
    """
    data = dataclasses.asdict(params)
    for key, value in changes.items():
        node = data
        parts = key.split("__")
        for part in parts[:-1]:
            if part not in node or not isinstance(node[part], dict):
                raise ParameterError([f"{'.'.join(parts)}: unknown key"])
            node = node[part]
        if parts[-1] not in node:
            raise ParameterError([f"{'.'.join(parts)}: unknown key"])
        node[parts[-1]] = value
    if isinstance(params, RobotParams):
        return robot_params_from_dict(data, "overrides")
    if isinstance(params, Gains):
        return gains_from_dict(data, "overrides")
    problems: list[str] = []
    result = _build(type(params), data, "", problems)
    if problems:
        raise ParameterError(problems, "overrides")
    return result
