"""Study files of ``sweep``: parse, validate and expand a parameter study into its design points.

A study file is YAML with the top-level keys

- ``cycles``: gait cycles of every point (``gait.cycles`` of the gains file; default: the base file's);
- ``grid``: dotted key -> list of values; the design is the full product (first key slowest);
- ``random``: dotted key -> ``[low, high]``, with ``points`` (how many) and ``seed`` (default 0):
  a seeded Latin-hypercube design (:class:`scipy.stats.qmc.LatinHypercube`); integer parameters
  are rounded;
- ``plots``: result columns to plot against each swept key (default ``[advancement_mm]``);
- ``max_sim_time``: sim seconds after which an in-process point stops (default 2000; with ``plan``
  at least the longest the gait allows the plan's cycles, bore_bringup.plan_mission);
- ``plan``: every point bores along a bore plan (in-process only), a mapping of ``file`` (the plan
  file, relative to the study file's folder or absolute), ``true_pose`` (steer on the true pose;
  default false: on the estimate), ``max_tilt_deg`` (default 3) and ``tracking_limit_mm`` (default
  10); the results gain the tracking and estimate errors; ``cycles`` caps the plan's cycles (default:
  the base file's). The IMU's keys are plant.yaml's
  (``imu.gyro_initial_bias``, ...), swept like any other.

Either ``grid`` or ``random``, not both.

Dotted keys name one parameter of the robot file (robot.yaml: its sections ``geometry``, ``ehm``,
..., ``transmission``, ``drilling`` and ``gravity``), of the gains file (gains.yaml: ``anchor``,
``propulsion``, ``drill``, ``gait`` and ``control_rate``) or of the plant file (plant.yaml:
``soil``, ``drilling``, ``model``, ``world``). The first part, the section, decides the file:
``soil.youngs_modulus_composite`` is plant.yaml's, ``gait.anchoring_force`` gains.yaml's; for a
section of two files (``drilling``) the key below it decides (``drilling.drilling_speed`` is the
robot's, ``drilling.feed_force`` the plant's). A key may carry the file as a prefix
(``plant.soil.friction_coefficient``, ``gains.gait.cycles``).

Every value is checked by the configuration's own validation (:mod:`bore_control.config`: type,
range and the cross checks such as release force below anchoring force), on every point of the
design, before anything runs; :class:`StudyError` lists every problem. Pure Python (PyYAML, scipy
for the random design): no rclpy, no Dask.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bore_control import config
from bore_sim import plant as plant_config

STUDY_KEYS = ("cycles", "grid", "random", "points", "seed", "plots", "max_sim_time", "plan")
PLAN_KEYS = ("file", "true_pose", "max_tilt_deg", "tracking_limit_mm")
FILES = {"robot": config.RobotParams, "gains": config.Gains, "plant": plant_config.PlantParams}
DEFAULT_PLOTS = ("advancement_mm",)
DEFAULT_MAX_SIM_TIME = 2000.0  # run_mission's default: a 3-cycle mission needs about 300 s
MAX_POINTS = 100_000  # a guard against a typo (an extra zero) in points or a long grid


class StudyError(ValueError):
    """The study cannot run; ``problems`` names each bad entry."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("bad study:\n  " + "\n  ".join(self.problems))


@dataclass(frozen=True)
class Param:
    """A swept parameter: its dotted key as written, the file it belongs to and its path there."""

    key: str
    file: str  # "robot", "gains" or "plant"
    path: tuple[str, ...]
    is_int: bool


@dataclass(frozen=True)
class Point:
    """One design point: the swept values and the effective files they give."""

    index: int
    values: dict[str, float | int]
    robot: dict[str, Any]
    gains: dict[str, Any]
    plant: dict[str, Any]
    #: the study's plan (``Study.plan``), None without one
    plan: dict[str, Any] | None = None

    def key(self, mode: str, max_sim_time: float | None) -> str:
        """Hash of the effective configuration (and what else decides the outcome)."""
        decides: dict[str, Any] = {
            "robot": self.robot,
            "gains": self.gains,
            "plant": self.plant,
            "mode": mode,
            "max_sim_time": max_sim_time,
        }
        if self.plan is not None:
            decides["plan"] = self.plan
        blob = json.dumps(decides, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Study:
    path: Path
    kind: str  # "grid" or "random"
    params: tuple[Param, ...]
    points: tuple[Point, ...]
    plots: tuple[str, ...]
    max_sim_time: float
    cycles: int
    #: every point's plan: file (absolute), true_pose, max_tilt_deg, tracking_limit_mm; None: no plan
    plan: dict[str, Any] | None = None

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.params]


def _field_type(f: dataclasses.Field) -> str:
    return f.type if isinstance(f.type, str) else f.type.__name__


def _section_cls(f: dataclasses.Field) -> type | None:
    name = _field_type(f)
    cls = getattr(config, name, None) or getattr(plant_config, name, None)
    return cls if dataclasses.is_dataclass(cls) else None


def _fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def _names(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def valid_sections() -> str:
    """The first parts a dotted key may start with, per file (for messages and ``--help``)."""
    return "; ".join(f"{name}.yaml: {', '.join(_names(cls))}" for name, cls in FILES.items())


def resolve_key(key: Any) -> tuple[Param | None, str | None]:
    """The parameter a dotted key names, or None and what is wrong with it."""
    if not isinstance(key, str) or not key:
        return None, f"{key!r}: expected a dotted key such as gait.anchoring_force"
    parts = key.split(".")
    if parts[0] in FILES:
        files, parts = [parts[0]], parts[1:]
        if not parts:
            return None, f"{key}: names a whole file; add the parameter (valid sections: {valid_sections()})"
    else:
        files = [name for name, cls in FILES.items() if parts[0] in _names(cls)]
        if len(files) > 1 and len(parts) > 1:
            # A section of several files (drilling: robot and plant): the key below it decides.
            files = [
                name for name in files if parts[1] in _names(_section_cls(_fields(FILES[name])[parts[0]]))
            ]
    if not files:
        return None, f"{key}: unknown key (valid sections: {valid_sections()})"
    if len(files) > 1:
        return None, f"{key}: {parts[0]} is a section of several files; prefix {'. or '.join(files)}."
    cls: type = FILES[files[0]]
    walked: list[str] = []
    for i, part in enumerate(parts):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        where = f"{'.'.join(walked)} of {files[0]}.yaml" if walked else f"{files[0]}.yaml"
        if part not in fields:
            return None, f"{key}: unknown key (valid keys of {where}: {', '.join(fields)})"
        walked.append(part)
        sub = _section_cls(fields[part])
        last = i == len(parts) - 1
        if sub is not None and last:
            return None, f"{key}: a section, not a parameter (valid keys: {', '.join(_names(sub))})"
        if sub is None and not last:
            return None, f"{key}: {'.'.join(walked)} is a parameter and has no keys below it"
        if sub is not None:
            cls = sub
        else:
            return Param(key, files[0], tuple(parts), _field_type(fields[part]) == "int"), None
    raise AssertionError("unreachable")


def _set(data: dict[str, Any], path: tuple[str, ...], value: Any) -> dict[str, Any]:
    """A copy of ``data`` with ``value`` at ``path`` (the sections on the way copied too)."""
    out = dict(data)
    node = out
    for part in path[:-1]:
        node[part] = dict(node[part])
        node = node[part]
    node[path[-1]] = value
    return out


def _validate(file: str, data: dict[str, Any]) -> list[str]:
    """The configuration's own problems with ``data`` as the content of robot, gains or plant.yaml."""
    parse = {
        "robot": config.robot_params_from_dict,
        "gains": config.gains_from_dict,
        "plant": plant_config.plant_params_from_dict,
    }[file]
    try:
        parse(data, f"{file}.yaml")
    except config.ParameterError as exc:
        return list(exc.problems)
    return []


def _shown(p: Param, problem: str) -> str:
    """A problem of the file in terms of the study's key (the config names it without a prefix)."""
    inner = ".".join(p.path)
    return problem.replace(inner, p.key, 1) if p.key != inner and problem.startswith(inner) else problem


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def load_study(
    path: str | Path,
    robot_file: str | Path | None = None,
    gains_file: str | Path | None = None,
    plant_file: str | Path | None = None,
    gait: str | None = None,
) -> Study:
    """Read, validate and expand a study file against the base files (default: the effective
    robot.yaml, gains.yaml and plant.yaml, ``$BORE_ROBOT_CONFIG``/``$BORE_GAINS_CONFIG``/
    ``$BORE_PLANT_CONFIG`` or the packaged ones).

    ``gait``: the gains' ``gait.mode`` of every point (sweep ``--gait``; default: the base file's).

    Raises :class:`StudyError` naming every problem, each with its key and the valid range or type.
    """
    path = Path(path)
    problems: list[str] = []
    bases: dict[str, dict[str, Any]] = {}
    for name, given, default, load in (
        ("robot", robot_file, config.robot_file, config.load_robot_params),
        ("gains", gains_file, config.gains_file, config.load_gains),
        ("plant", plant_file, plant_config.plant_file, plant_config.load_plant_params),
    ):
        file = Path(given) if given is not None else default()
        try:
            bases[name] = dataclasses.asdict(load(file))
        except config.ParameterError as exc:
            problems.extend(p if str(file) in p else f"{file}: {p}" for p in exc.problems)
    try:
        data = config.read_yaml(path)
    except config.ParameterError as exc:
        problems.extend(p if str(path) in p else f"{path}: {p}" for p in exc.problems)
        raise StudyError(problems) from None
    if gait is not None and "gains" in bases:
        for key, value in config.profile_overrides(gait).items():
            bases["gains"] = _set(bases["gains"], tuple(key.split("__")), value)
        problems.extend(f"--gait {gait}: {p}" for p in _validate("gains", bases["gains"]))
    if problems:
        raise StudyError(problems)

    def bad(problem: str) -> None:
        problems.append(f"{path}: {problem}")

    if not isinstance(data, Mapping):
        shown = "an empty file" if data is None else f"{type(data).__name__} {data!r}"
        raise StudyError(
            [f"{path}: expected a mapping with grid: or random: (and cycles, plots), got {shown}"]
        )
    for key in data:
        if key not in STUDY_KEYS:
            bad(f"{key}: unknown key (valid keys: {', '.join(STUDY_KEYS)})")

    # --- cycles: gait.cycles of every point, checked by the gains file's own range
    cycles = bases["gains"]["gait"]["cycles"]
    if "cycles" in data:
        cycle_problems = _validate("gains", _set(bases["gains"], ("gait", "cycles"), data["cycles"]))
        for problem in cycle_problems:
            bad(f"cycles: {problem}")
        if not cycle_problems:
            cycles = data["cycles"]
            bases["gains"] = _set(bases["gains"], ("gait", "cycles"), cycles)

    # --- max_sim_time: not a file's parameter (a limit of the in-process loop)
    max_sim_time = DEFAULT_MAX_SIM_TIME
    if "max_sim_time" in data:
        v = data["max_sim_time"]
        if not (_number(v) and math.isfinite(v) and v > 0):
            bad(f"max_sim_time = {v!r}: expected a number of sim seconds in (0, inf)")
        else:
            max_sim_time = float(v)

    # --- plan: every point along it
    plan = _study_plan(data["plan"], path, bases.get("robot"), bad) if "plan" in data else None

    # --- plots
    plots: tuple[str, ...] = DEFAULT_PLOTS
    if "plots" in data:
        v = data["plots"]
        if isinstance(v, str):
            v = [v]
        valid = plot_columns()
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            bad(f"plots = {v!r}: expected a list of figure names ({', '.join(valid)})")
        else:
            for x in v:
                if x not in valid:
                    bad(f"plots: {x}: unknown figure (valid: {', '.join(valid)})")
            plots = tuple(v)

    # --- the design
    kinds = [k for k in ("grid", "random") if k in data]
    if len(kinds) == 2:
        bad("grid and random: give one of them, not both")
    elif not kinds:
        bad("no design: give grid: (key -> list of values) or random: (key -> [low, high], points, seed)")
    kind = kinds[0] if kinds else "grid"
    if kind == "grid":
        for key in ("points", "seed"):
            if key in data:
                bad(f"{key}: only with random:, not with grid:")
    spec = data.get(kind)
    params: list[Param] = []
    columns: list[list[Any]] = []
    if kinds and not isinstance(spec, Mapping):
        bad(f"{kind} = {spec!r}: expected a mapping of dotted keys")
    elif kinds and not spec:
        bad(f"{kind}: empty design (no keys)")
    elif kinds:
        seen: dict[tuple[str, tuple[str, ...]], str] = {}
        # A grid key with a single value is part of every point: the other keys' values are checked
        # against the base files with it applied (e.g. a holding force below the smallest anchoring force).
        check_bases = dict(bases)
        for key, values in spec.items() if kind == "grid" else ():
            p, _ = resolve_key(key)
            if p is not None and isinstance(values, list) and len(values) == 1:
                check_bases[p.file] = _set(check_bases[p.file], p.path, values[0])
        for key, values in spec.items():
            p, why = resolve_key(key)
            if p is None:
                bad(f"{kind}: {why}")
                continue
            if (p.file, p.path) in seen:
                bad(f"{kind}: {key}: the same parameter as {seen[(p.file, p.path)]}")
                continue
            seen[(p.file, p.path)] = key
            if p.file == "gains" and p.path == ("gait", "cycles") and "cycles" in data:
                bad(f"{kind}: {key}: swept and also given as cycles:; drop one")
                continue
            vals = _grid_values(p, values, bad) if kind == "grid" else _random_range(p, values, bad)
            if vals is None:
                continue
            # Each value alone against the base files: the config names key, value and range.
            value_problems = []
            for v in vals:
                checked = _validate(p.file, _set(check_bases[p.file], p.path, v))
                value_problems += [_shown(p, q) for q in checked]
            for q in dict.fromkeys(value_problems):  # one line per distinct problem
                bad(f"{kind}: {q}")
            params.append(p)
            columns.append(vals)
        if kind == "random":
            n = data.get("points")
            seed = data.get("seed", 0)
            if n is None:
                bad("points: missing (random: needs the number of points)")
            elif isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_POINTS:
                bad(f"points = {n!r}: expected an integer in [1, {MAX_POINTS}]")
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                bad(f"seed = {seed!r}: expected an integer >= 0")
    if problems:
        raise StudyError(problems)

    if kind == "grid":
        size = math.prod(len(c) for c in columns)
        if size > MAX_POINTS:
            raise StudyError([f"{path}: grid: {size} points, more than {MAX_POINTS}"])
        rows = [list(r) for r in itertools.product(*columns)]
    else:
        rows = _latin_hypercube(params, columns, int(data["points"]), int(data.get("seed", 0)))

    # Every point as a whole (the cross checks combine keys, e.g. release vs anchoring force).
    points: list[Point] = []
    for i, row in enumerate(rows):
        files = {name: base for name, base in bases.items()}
        for p, v in zip(params, row, strict=True):
            files[p.file] = _set(files[p.file], p.path, v)
        values = {p.key: v for p, v in zip(params, row, strict=True)}
        point_problems = [q for name in FILES for q in _validate(name, files[name])]
        if not point_problems:
            # What the files together make impossible (a time limit at the point's speeds, a
            # clearance that is not the robot's).
            robot = config.robot_params_from_dict(files["robot"])
            point_problems = config.mission_problems(robot, config.gains_from_dict(files["gains"]))
            point_problems += plant_config.plant_problems(
                plant_config.plant_params_from_dict(files["plant"]), robot
            )
        if point_problems:
            shown = ", ".join(f"{k}={v}" for k, v in values.items())
            problems.extend(f"{path}: point {i} ({shown}): {q}" for q in point_problems)
            continue
        points.append(Point(len(points), values, files["robot"], files["gains"], files["plant"], plan))
    if problems:
        raise StudyError(
            problems[:50] + ([f"... and {len(problems) - 50} more"] if len(problems) > 50 else [])
        )
    return Study(path, kind, tuple(params), tuple(points), plots, max_sim_time, int(cycles), plan)


def _study_plan(spec: Any, path: Path, robot: dict[str, Any] | None, bad: Any) -> dict[str, Any] | None:
    """The study's ``plan:`` checked: the file loads, the robot of the base files can follow it."""
    if not isinstance(spec, Mapping) or "file" not in spec:
        bad(f"plan = {spec!r}: expected a mapping with file (and {', '.join(PLAN_KEYS[1:])})")
        return None
    for key in spec:
        if key not in PLAN_KEYS:
            bad(f"plan.{key}: unknown key (valid keys: {', '.join(PLAN_KEYS)})")
    out = {"file": "", "true_pose": False, "max_tilt_deg": 3.0, "tracking_limit_mm": 10.0}
    out.update({k: v for k, v in spec.items() if k in PLAN_KEYS})
    if not isinstance(out["true_pose"], bool):
        bad(f"plan.true_pose = {out['true_pose']!r}: expected true or false")
    for key in ("max_tilt_deg", "tracking_limit_mm"):
        if not (_number(out[key]) and math.isfinite(out[key]) and out[key] > 0):
            bad(f"plan.{key} = {out[key]!r}: expected a number in (0, inf)")
            return None
    file = Path(str(out["file"]))
    file = file if file.is_absolute() else (path.parent / file)
    out["file"] = str(file.resolve())
    from bore_bringup.plan_mission import setup_problems
    from bore_control.plan import PlanError, load_plan

    try:
        setup = plan_setup(out, load_plan(file))
    except PlanError as exc:
        for problem in exc.problems:
            bad(f"plan.file {file}: {problem}")
        return None
    if robot is not None:
        robot_params = config.robot_params_from_dict(robot)
        robot_params = config.with_overrides(
            robot_params, dpm__screws="independent", bpm__screws="independent"
        )
        for problem in setup_problems(setup, robot_params):
            bad(f"plan.file {file}: {problem}")
    return out


def plan_setup(plan: dict[str, Any], loaded: Any = None) -> Any:
    """A study's ``plan`` as the in-process mission's ``PlanSetup`` (``loaded``: the plan, else read)."""
    from bore_bringup.plan_mission import PlanSetup
    from bore_control.plan import load_plan

    return PlanSetup(
        loaded if loaded is not None else load_plan(plan["file"]),
        plan["file"],
        bool(plan["true_pose"]),
        float(plan["tracking_limit_mm"]) * 1e-3,
        math.radians(float(plan["max_tilt_deg"])),
    )


def _grid_values(p: Param, values: Any, bad: Any) -> list[Any] | None:
    if not isinstance(values, list):
        bad(f"grid: {p.key} = {values!r}: expected a list of values")
        return None
    if not values:
        bad(f"grid: {p.key}: empty list (empty design)")
        return None
    dupes = sorted({repr(v) for v in values if values.count(v) > 1})
    if dupes:
        bad(f"grid: {p.key}: repeated value {', '.join(dupes)} (each value once)")
        return None
    return values


def _random_range(p: Param, values: Any, bad: Any) -> list[Any] | None:
    if not (isinstance(values, list) and len(values) == 2):
        bad(f"random: {p.key} = {values!r}: expected [low, high]")
        return None
    lo, hi = values
    if _number(lo) and _number(hi) and not lo < hi:
        bad(f"random: {p.key} = {values!r}: low must be below high")
        return None
    return values  # both ends go through the configuration's check (types, range)


def _latin_hypercube(params: list[Param], ranges: list[list[Any]], n: int, seed: int) -> list[list[Any]]:
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=len(params), seed=seed).random(n)
    rows: list[list[Any]] = []
    seen: set[tuple[Any, ...]] = set()
    for u in unit:
        row: list[Any] = []
        for p, (lo, hi), x in zip(params, ranges, u, strict=True):
            v = lo + float(x) * (hi - lo)
            row.append(int(round(v)) if p.is_int else v)
        if tuple(row) not in seen:  # rounding integer keys can repeat a point; run it once
            seen.add(tuple(row))
            rows.append(row)
    return rows


#: the result columns of a planned study (summary.json's tracking_error_mm, estimate_error_mm, ...)
PLAN_COLUMNS = [
    "tracking_lateral_max_mm",
    "tracking_lateral_rms_mm",
    "tracking_vertical_max_mm",
    "tracking_vertical_rms_mm",
    "estimate_position_error_mm",
    "estimate_lateral_error_mm",
    "estimate_sigma_lateral_mm",
    "final_position_error_mm",
]


def plot_columns() -> list[str]:
    """The result columns a study may plot (numeric summary figures)."""
    from bore_sim.mission.record import ANCHORS, PAD_NAMES, STATE_NAMES

    cols = [
        "advancement_mm",
        "face_advance_mm",
        "reached_done",
        "cycles_completed",
        "sim_time_s",
        "wall_time_s",
    ]
    cols += [f"slip_{s}_{a}_mm" for s in STATE_NAMES.values() for a in ANCHORS]
    cols += [f"peak_pad_force_{a}_{pad}_n" for a in ANCHORS for pad in PAD_NAMES]
    cols += ["ticks_without_held_anchor", "body_wall_contact_ticks", "max_lateral_offset_mm"]
    cols += PLAN_COLUMNS
    # The advancement budget (summary "budget", mission.slip_budget): losses, mm.
    cols += ["budget_stroke_thresholds_mm", "budget_contraction_shortfall_mm"]
    cols += ["budget_slip_loss_total_mm", "budget_elastic_loss_total_mm", "budget_left_over_mm"]
    cols += [
        f"budget_{kind}_{s}_{a}_mm"
        for kind in ("slip", "elastic")
        for s in STATE_NAMES.values()
        for a in ANCHORS
    ]
    return cols
