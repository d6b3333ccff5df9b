"""The configuration files of a run: validate them all, then record the effective ones in the run folder.

``bringup --robot-config FILE --gains-config FILE --plant-config FILE --soil-config FILE`` hands its files to
:func:`prepare_config` before anything starts. Every file is checked and the problems of all of
them are collected (a run with a bad gains file and a bad soil file names both), each line naming
the file, the entry (dotted key path), its value and what is valid. Only when every file is good
are ``<out>/config/robot.yaml``, ``gains.yaml`` and ``plant.yaml`` (the soil file merged in)
written, and the environment variables returned that make every loader
(:func:`bore_description.params.load_robot_params`, :func:`bore_control.config.load_gains`,
:func:`bore_sim.plant.load_plant_params`, in this process and in every node process started later)
read exactly those files: the run folder records the configuration the run used.

Pure Python (PyYAML): no rclpy, so a refusal costs no ROS start-up.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml
from bore_control import config
from bore_sim import plant as plant_config

CONFIG_SUBDIR = "config"

#: The mission options (bringup, bench, the in-process loop) that change an entry of a parameter file:
#: option -> (file, entry as ``with_overrides`` key, type). Their valid ranges are the files' own.
FILE_OPTIONS: dict[str, tuple[str, str, type]] = {
    "cycles": ("gains", "gait__cycles", int),
    "anchoring_force": ("gains", "gait__anchoring_force", float),
    "feed_rate": ("gains", "gait__mission_feed_rate", float),
    "control_rate": ("gains", "control_rate", float),
    "friction": ("plant", "soil__friction_coefficient", float),
    "youngs_modulus": ("plant", "soil__youngs_modulus_composite", float),
    "gait": ("gains", "gait__mode", str),
}


def option_overrides(file: str, **options: Any) -> dict[str, Any]:
    """The ``with_overrides`` changes of ``file`` ("gains" or "plant") that the given options make
    (None: the file's value)."""
    changes = {}
    for name, value in options.items():
        where, key, kind = FILE_OPTIONS[name]
        if where == file and value is not None:
            changes[key] = kind(value)
            if name == "gait":
                # A profile sets every switch with its name (bore_control.config.PROFILES).
                changes.update(config.profile_overrides(str(value)))
    return changes


def option_problems(gains: Any, plant: Any, **options: Any) -> list[str]:
    """Each option checked against the range of the file entry it sets, named as the option."""
    problems = []
    for name, value in options.items():
        if value is None:
            continue
        where, key, kind = FILE_OPTIONS[name]
        flag = "--" + name.replace("_", "-")
        if kind is str:
            if not isinstance(value, str):
                problems.append(f"{flag} {value!r}: expected a string")
                continue
        elif not isinstance(value, (int, float)) or isinstance(value, bool):
            problems.append(f"{flag} {value!r}: expected a number")
            continue
        try:
            config.with_overrides(gains if where == "gains" else plant, **{key: kind(value)})
        except (config.ParameterError, ValueError, OverflowError) as exc:
            found = getattr(exc, "problems", None) or [str(exc)]
            problems.extend(f"{flag} {value!r}: {p}" for p in found)
    return problems


def _listed(overrides: dict[str, Any]) -> str:
    """``gait__cycles=1`` as ``gait.cycles = 1`` (the header line of an effective file)."""
    return ", ".join(f"{key.replace('__', '.')} = {value!r}" for key, value in overrides.items())


def _named(path: Path, problem: str) -> str:
    """``problem`` prefixed with the file it is about (read errors name it already)."""
    return problem if str(path) in problem else f"{path}: {problem}"


def _read(path: Path, problems: list[str]) -> Any:
    """The parsed content of ``path``, or None after appending why it cannot be read."""
    try:
        return config.read_yaml(path)
    except config.ParameterError as exc:
        problems.extend(_named(path, p) for p in exc.problems)
        return None


def _dump(path: Path, header: list[str], params: Any) -> None:
    # From the validated dataclass, not the raw text: the file reloads to exactly these values.
    body = yaml.safe_dump(dataclasses.asdict(params), sort_keys=False, default_flow_style=False)
    path.write_text("".join(f"# {line}\n" for line in header) + body)


def _validated(path: Path, data: Any, from_dict: Any, problems: list[str]) -> Any:
    """``from_dict(data)`` (None if the file could not be read), its problems named with the file."""
    if data is None:
        return None
    try:
        return from_dict(data, str(path))
    except config.ParameterError as exc:
        problems.extend(_named(path, p) for p in exc.problems)
        return None


def _overridden(path: Path, params: Any, overrides: dict[str, Any] | None, problems: list[str]) -> Any:
    """``params`` (of the file ``path``; None: it was bad) with ``overrides`` applied, or None with
    the problems named after the file."""
    if params is None or not overrides:
        return params
    try:
        return config.with_overrides(params, **overrides)
    except config.ParameterError as exc:
        problems.extend(_named(path, p) for p in exc.problems)
        return None


def prepare_config(
    robot: Path | None,
    gains: Path | None,
    soil: Path | None,
    out_dir: Path,
    plant: Path | None = None,
    gains_overrides: dict[str, Any] | None = None,
    plant_overrides: dict[str, Any] | None = None,
    robot_overrides: dict[str, Any] | None = None,
) -> tuple[dict[str, str], list[str]]:
    """Validate the given files (None: the effective default, ``$BORE_ROBOT_CONFIG`` /
    ``$BORE_GAINS_CONFIG`` / ``$BORE_PLANT_CONFIG`` or the packaged file; no soil file: plant.yaml's
    own soil).

    Returns ``(env, problems)``: with problems, ``env`` is empty and nothing is written; else
    ``env`` maps :data:`bore_description.params.ROBOT_ENV`, ``GAINS_ENV`` and
    :data:`bore_sim.plant.PLANT_ENV` to the files written into ``out_dir/config/``.
    ``gains_overrides``: :func:`bore_control.config.with_overrides` changes applied to the gains
    before they are checked and written (a command-line option such as ``--gait``);
    ``plant_overrides`` the same for the plant, after the soil file; ``robot_overrides`` for the robot
    (``--screws``).
    """
    problems: list[str] = []
    robot_path = Path(robot) if robot is not None else config.robot_file()
    gains_path = Path(gains) if gains is not None else config.gains_file()
    plant_path = Path(plant) if plant is not None else plant_config.plant_file()

    robot_params = _validated(
        robot_path, _read(robot_path, problems), config.robot_params_from_dict, problems
    )
    robot_params = _overridden(robot_path, robot_params, robot_overrides, problems)
    gains_params = _validated(gains_path, _read(gains_path, problems), config.gains_from_dict, problems)
    gains_params = _overridden(gains_path, gains_params, gains_overrides, problems)
    plant_data = _read(plant_path, problems)
    plant_params = _validated(plant_path, plant_data, plant_config.plant_params_from_dict, problems)
    if soil is not None:
        soil_path = Path(soil)
        overlay = _validated(
            soil_path, _read(soil_path, problems), plant_config.soil_overlay_from_dict, problems
        )
        if overlay is not None and plant_params is not None:
            merged = plant_config.apply_soil_overlay(plant_data, overlay)
            try:
                plant_params = plant_config.plant_params_from_dict(merged, str(soil_path))
            except config.ParameterError as exc:
                problems.extend(f"{soil_path}: {p} (applied to {plant_path})" for p in exc.problems)
    if not problems:
        plant_params = _overridden(plant_path, plant_params, plant_overrides, problems)
    if robot_params is not None and plant_params is not None:
        # The plant's cross checks need the robot (the soil's clearance is the robot's geometry).
        where = f"{soil} applied to {plant_path}" if soil is not None else str(plant_path)
        problems.extend(
            f"{where}: {p} (with {robot_path})"
            for p in plant_config.plant_problems(plant_params, robot_params)
        )

    if robot_params is not None and gains_params is not None and not problems:
        # Each file is good alone; what the two together make impossible (time limits at the speeds).
        problems.extend(
            f"{gains_path}: {p} (with {robot_path})"
            for p in config.mission_problems(robot_params, gains_params)
        )
    if problems or robot_params is None or gains_params is None or plant_params is None:
        return {}, problems

    config_dir = Path(out_dir) / CONFIG_SUBDIR
    config_dir.mkdir(parents=True, exist_ok=True)
    robot_out, gains_out = config_dir / "robot.yaml", config_dir / "gains.yaml"
    plant_out = config_dir / "plant.yaml"
    robot_header = [f"Effective robot parameters of this run, from {robot_path.resolve()}"]
    if robot_overrides:
        robot_header.append("with " + _listed(robot_overrides))
    _dump(robot_out, robot_header, robot_params)
    gains_header = [f"Effective gains of this run, from {gains_path.resolve()}"]
    if gains_overrides:
        gains_header.append("with " + _listed(gains_overrides))
    # The controller profile and every switch (docs/deviations.md), also in the body below.
    off = config.off_profile(gains_params)
    gains_header.append(
        f"controller profile {gains_params.gait.mode}"
        + (f", switches off the profile: {', '.join(off)}" if off else "")
        + ": "
        + ", ".join(f"{k} = {v!r}" for k, v in config.switch_values(gains_params).items())
    )
    _dump(gains_out, gains_header, gains_params)
    plant_header = [f"Effective soil and plant parameters of this run, from {plant_path.resolve()}"]
    if soil is not None:
        plant_header.append(f"with the soil file {Path(soil).resolve()} applied")
    if plant_overrides:
        plant_header.append("with " + _listed(plant_overrides))
    _dump(plant_out, plant_header, plant_params)
    return {
        config.ROBOT_ENV: str(robot_out.resolve()),
        config.GAINS_ENV: str(gains_out.resolve()),
        plant_config.PLANT_ENV: str(plant_out.resolve()),
    }, []
