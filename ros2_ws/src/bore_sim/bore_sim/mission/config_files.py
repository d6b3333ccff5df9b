"""The configuration files of a run: validate them all, then record the effective ones in the run folder.

``bringup --robot-config FILE --gains-config FILE --soil-config FILE`` hands its files to
:func:`prepare_config` before anything starts. Every file is checked and the problems of all of
them are collected (a run with a bad gains file and a bad soil file names both), each line naming
the file, the entry (dotted key path), its value and what is valid. Only when every file is good
is ``<out>/config/robot.yaml`` (the soil file merged in) and ``<out>/config/gains.yaml`` written,
and the environment variables returned that make every loader (:func:`bore_control.config.load_robot_params`,
:func:`~bore_control.config.load_gains`, in this process and in every node process started
later) read exactly those files: the run folder records the configuration the run used.

Pure Python (PyYAML): no rclpy, so a refusal costs no ROS start-up.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml
from bore_control import config

CONFIG_SUBDIR = "config"


def _named(path: Path, problem: str) -> str:
    """``problem`` prefixed with the file it is about (read errors name it already)."""
    return problem if str(path) in problem else f"{path}: {problem}"


def _read(path: Path, problems: list[str]) -> Any:
    """The parsed content of ``path``, or None after appending why it cannot be read."""
    try:
        return config._read_yaml(path)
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


def prepare_config(
    robot: Path | None, gains: Path | None, soil: Path | None, out_dir: Path
) -> tuple[dict[str, str], list[str]]:
    """Validate the given files (None: the effective default, ``$BORE_ROBOT_CONFIG`` /
    ``$BORE_GAINS_CONFIG`` or the packaged file; no soil file: robot.yaml's own soil).

    Returns ``(env, problems)``: with problems, ``env`` is empty and nothing is written; else
    ``env`` maps :data:`bore_control.config.ROBOT_ENV` and ``GAINS_ENV`` to the files written into
    ``out_dir/config/``.
    """
    problems: list[str] = []
    robot_path = Path(robot) if robot is not None else config.robot_file()
    gains_path = Path(gains) if gains is not None else config.gains_file()

    robot_data = _read(robot_path, problems)
    robot_params = _validated(robot_path, robot_data, config.robot_params_from_dict, problems)
    gains_params = _validated(gains_path, _read(gains_path, problems), config.gains_from_dict, problems)

    if soil is not None:
        soil_path = Path(soil)
        soil_data = _read(soil_path, problems)
        overlay = _validated(soil_path, soil_data, config.soil_overlay_from_dict, problems)
        # The cross checks (e.g. soil.radial_clearance against the geometry) need a good robot file;
        # what fails only after the merge is the soil file's doing.
        if overlay is not None and robot_params is not None:
            merged = config.apply_soil_overlay(robot_data, overlay)
            try:
                robot_params = config.robot_params_from_dict(merged, str(soil_path))
            except config.ParameterError as exc:
                problems.extend(f"{soil_path}: {p} (applied to {robot_path})" for p in exc.problems)

    if robot_params is not None and gains_params is not None and not problems:
        # Each file is good alone; what the two together make impossible (time limits at the speeds).
        problems.extend(
            f"{gains_path}: {p} (with {robot_path})"
            for p in config.mission_problems(robot_params, gains_params)
        )
    if problems or robot_params is None or gains_params is None:
        return {}, problems

    config_dir = Path(out_dir) / CONFIG_SUBDIR
    config_dir.mkdir(parents=True, exist_ok=True)
    robot_out, gains_out = config_dir / "robot.yaml", config_dir / "gains.yaml"
    robot_header = [f"Effective robot and soil parameters of this run, from {robot_path.resolve()}"]
    if soil is not None:
        robot_header.append(f"with the soil file {Path(soil).resolve()} applied")
    _dump(robot_out, robot_header, robot_params)
    _dump(gains_out, [f"Effective gains of this run, from {gains_path.resolve()}"], gains_params)
    return {config.ROBOT_ENV: str(robot_out.resolve()), config.GAINS_ENV: str(gains_out.resolve())}, []
