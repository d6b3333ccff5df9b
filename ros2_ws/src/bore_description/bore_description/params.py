"""The robot's description: geometry, masses, transmissions, limits and the drill's operating
point, as ``robot.yaml`` in this package and the validated :class:`RobotParams`.

The single source of truth of every robot number, read by the controllers (bore_control), the
plant and simulator (bore_sim) and the URDF generator (:mod:`bore_description.urdf`). The soil and
the plant's model parameters are bore_sim's (``bore_sim/config/plant.yaml``). Each section
maps onto a frozen dataclass whose fields carry their valid range; loading rejects unknown keys,
missing keys, wrong types and out-of-range values with a :class:`ParameterError` that names every
bad entry, its value and the valid range. Pure Python (PyYAML only), no rclpy import.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: The five modules, front to back (excavation head, drill propulsion, front anchor, body propulsion,
#: back anchor): the order of every per-module tuple of the project.
MODULES: tuple[str, ...] = ("ehm", "dpm", "fam", "bpm", "bam")

CONFIG_DIR = Path(__file__).resolve().parent / "config"
ROBOT_FILE = CONFIG_DIR / "robot.yaml"
# Environment variable that selects the file loaded when no path is given: one setting reaches
# every node process (they inherit the environment) and the in-process code alike.
ROBOT_ENV = "BORE_ROBOT_CONFIG"


def robot_file() -> Path:
    """The robot.yaml loaded by default: ``$BORE_ROBOT_CONFIG`` if set (non-empty), else the packaged one."""
    value = os.environ.get(ROBOT_ENV, "")
    return Path(value) if value else ROBOT_FILE


class ParameterError(ValueError):
    """One or more parameters are missing, unknown, of the wrong type or out of range."""

    def __init__(self, problems: list[str], source: str = "") -> None:
        self.problems = list(problems)
        where = f" in {source}" if source else ""
        super().__init__(f"invalid parameters{where}:\n  " + "\n  ".join(self.problems))


def value_range(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> dict:
    """A valid range, as the field metadata of the parameter files and the nodes' parameters carry it
    (:func:`describe_range` words it, :func:`in_range` checks it)."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open}


def positive(hi: float = math.inf) -> Any:
    """A float field that must be > 0 (and <= hi)."""
    return field(metadata=value_range(0.0, hi, lo_open=True))


def nonneg(hi: float = math.inf) -> Any:
    """A float field that must be >= 0 (and <= hi)."""
    return field(metadata=value_range(0.0, hi))


def within(lo: float, hi: float) -> Any:
    """A float field in the closed range [lo, hi]."""
    return field(metadata=value_range(lo, hi))


def choice(*values: str) -> Any:
    """A string field that must be one of ``values``."""
    return field(metadata={"choices": tuple(values)})


def describe_range(meta: Mapping[str, Any]) -> str:
    """``[lo, hi]``, ``(lo, hi]``, ... (an infinite bound is open), or the choices of a string field."""
    if "choices" in meta:
        return "one of " + ", ".join(meta["choices"])
    left = "(" if meta.get("lo_open") else "["
    right = ")" if meta.get("hi_open") or math.isinf(meta["hi"]) else "]"
    return f"{left}{meta['lo']:g}, {meta['hi']:g}{right}"


def in_range(value: float, meta: Mapping[str, Any]) -> bool:
    lo_ok = value > meta["lo"] if meta.get("lo_open") else value >= meta["lo"]
    hi_ok = value < meta["hi"] if meta.get("hi_open") else value <= meta["hi"]
    return lo_ok and hi_ok


# --------------------------------------------------------------------------- the robot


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
    # The three lead screws (bore_description.screw_platform): driven as one joint (the paper) or each
    # its own; their axes' pitch radius, the first one's angle, the nut's outer radius (fits the hull).
    screws: str = choice("coupled", "independent")
    screw_pitch_radius: float = positive(1.0)
    screw_phase: float = within(-math.pi, math.pi)
    screw_nut_radius: float = positive(0.1)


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
class Drill:
    """The drill's operating point: the bit's nominal speed and its entering angle."""

    drilling_speed: float = positive(1e3)
    entering_angle: float = field(metadata=value_range(0.0, math.pi / 2, lo_open=True))


@dataclass(frozen=True)
class RobotParams:
    """All robot parameters (robot.yaml)."""

    geometry: Geometry
    ehm: ExcavationHead
    dpm: Propulsion
    fam: Anchor
    bpm: Propulsion
    bam: Anchor
    transmission: Transmission
    drilling: Drill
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


# --------------------------------------------------------------------------- loading


def build_params(cls: type, data: Any, path: str, problems: list[str]) -> Any:
    """Build dataclass ``cls`` from ``data``, appending every problem found to ``problems``."""
    if not isinstance(data, Mapping):
        problems.append(f"{path or '<root>'}: expected a mapping, got {type(data).__name__} {data!r}")
        return None
    fields = {f.name: f for f in dataclasses.fields(cls)}
    namespace = vars(sys.modules[cls.__module__])  # where cls's section types are defined
    for key in data:
        if key not in fields:
            problems.append(f"{path}{key}: unknown key (valid keys: {', '.join(fields)})")
    values: dict[str, Any] = {}
    for name, f in fields.items():
        dotted = f"{path}{name}"
        ftype = f.type if isinstance(f.type, str) else f.type.__name__
        if name not in data:
            # Say what belongs there, so the message alone is enough to fix the file.
            if dataclasses.is_dataclass(namespace.get(ftype)):
                expected = f"a mapping of {ftype} keys"
            else:
                kind = {"int": "an integer", "str": "a string"}.get(ftype, "a number")
                expected = f"{kind} {'' if ftype == 'str' else 'in '}{describe_range(f.metadata)}"
            problems.append(f"{dotted}: missing (expected {expected})")
            continue
        raw = data[name]
        if dataclasses.is_dataclass(namespace.get(ftype)):
            values[name] = build_params(namespace[ftype], raw, dotted + ".", problems)
            continue
        value = check_value(f, raw, dotted, problems)
        if value is not None:
            values[name] = value
    if len(values) != len(fields) or any(v is None for v in values.values()):
        return None
    return cls(**values)


def check_value(f: dataclasses.Field, raw: Any, dotted: str, problems: list[str]) -> int | float | str | None:
    """The value of scalar field ``f``, or None after appending what is wrong with ``raw``."""
    meta = f.metadata
    ftype = f.type if isinstance(f.type, str) else f.type.__name__
    if ftype == "str":
        if not isinstance(raw, str) or raw not in meta["choices"]:
            problems.append(f"{dotted} = {raw!r}: expected {describe_range(meta)}")
            return None
        return raw
    if ftype == "int":
        if isinstance(raw, bool) or not isinstance(raw, int):
            problems.append(f"{dotted} = {raw!r}: expected an integer in {describe_range(meta)}")
            return None
    elif isinstance(raw, bool) or not isinstance(raw, (int, float)):
        problems.append(f"{dotted} = {raw!r}: expected a number in {describe_range(meta)}")
        return None
    if not math.isfinite(raw):
        problems.append(
            f"{dotted} = {raw!r}: out of range (not a finite number), valid range {describe_range(meta)}"
        )
        return None
    if not in_range(raw, meta):
        problems.append(f"{dotted} = {raw!r}: out of range, valid range {describe_range(meta)}")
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
    hull = 0.5 * p.geometry.module_diameter
    for name in ("dpm", "bpm"):
        sec = getattr(p, name)
        reach = sec.screw_pitch_radius + sec.screw_nut_radius
        if reach > hull:
            problems.append(
                f"{name}.screw_pitch_radius = {sec.screw_pitch_radius!r}: the screws' nuts do not fit the "
                f"hull (screw_pitch_radius + screw_nut_radius = {reach:g} must not exceed "
                f"geometry.module_diameter/2 = {hull:g})"
            )
    if p.geometry.drill_diameter <= p.geometry.module_diameter:
        problems.append(
            f"geometry.drill_diameter = {p.geometry.drill_diameter!r}: must exceed "
            f"geometry.module_diameter = {p.geometry.module_diameter!r}"
        )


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


def read_yaml(path: Path) -> Any:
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


def validated(
    cls: type, data: Any, source: str, cross_checks: Callable[[Any, list[str]], None] | None = None
) -> Any:
    """``cls`` built from ``data`` and cross-checked (``cross_checks`` appends its problems); raises
    :class:`ParameterError` naming every problem. The one loader of every parameter file."""
    problems: list[str] = []
    params = build_params(cls, data, "", problems)
    if params is not None and cross_checks is not None:
        cross_checks(params, problems)
    if problems:
        raise ParameterError(problems, source)
    return params


def robot_params_from_dict(data: Mapping[str, Any], source: str = "") -> RobotParams:
    """Validate ``data`` (the content of robot.yaml) and return the parameters."""
    return validated(RobotParams, data, source, _cross_checks_robot)


def load_robot_params(path: str | Path | None = None) -> RobotParams:
    """Load robot.yaml (:func:`robot_file` unless ``path`` is given) and validate it."""
    path = Path(path) if path is not None else robot_file()
    return robot_params_from_dict(read_yaml(path), str(path))


# Validators of every parameter dataclass with cross checks, by type: with_overrides re-validates
# through them. Each owning module registers its own (the gains and the plant register theirs).
VALIDATORS: dict[type, Any] = {}


def register_validator(cls: type, from_dict: Any) -> None:
    """``from_dict(data, source)`` validates a dict of ``cls`` (see :func:`with_overrides`)."""
    VALIDATORS[cls] = from_dict


register_validator(RobotParams, robot_params_from_dict)


def with_overrides(params: Any, **changes: Any) -> Any:
    """Return a copy of a parameter dataclass with ``changes``, re-validated.

    Nested sections are addressed with double underscores: ``transmission__drill_max_torque=30``.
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
    validate = VALIDATORS.get(type(params))
    if validate is not None:
        return validate(data, "overrides")
    problems: list[str] = []
    result = build_params(type(params), data, "", problems)
    if problems:
        raise ParameterError(problems, "overrides")
    return result
