"""The plant's own parameters: the soil, its cutting law, the dynamics models' compliances and the
simulator's numerical bounds (``bore_sim/config/plant.yaml``).

The robot itself (geometry, masses, transmissions, limits) is bore_description's robot.yaml; these
are what only the plant needs, so the plant (world, dynamics) reads no controller parameter and the
controllers read no soil. Loading validates like bore_description.params (unknown, missing,
mistyped, out-of-range keys, each named with its value and valid range); the cross checks against
the robot's geometry need the robot (:func:`plant_params_from_dict` with ``robot``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bore_description.params import (
    ParameterError,
    RobotParams,
    check_value,
    choice,
    load_robot_params,
    nonneg,
    positive,
    read_yaml,
    register_validator,
    validated,
    value_range,
    within,
)

CONFIG_DIR = Path(__file__).resolve().parent / "config"
PLANT_FILE = CONFIG_DIR / "plant.yaml"
# Environment variable that selects the file loaded when no path is given (reaches node processes).
PLANT_ENV = "BORE_PLANT_CONFIG"
# Sections of plant.yaml a soil file may override.
SOIL_SECTIONS = ("soil", "drilling", "face")


def plant_file() -> Path:
    """The plant.yaml loaded by default: ``$BORE_PLANT_CONFIG`` if set (non-empty), else the packaged one."""
    value = os.environ.get(PLANT_ENV, "")
    return Path(value) if value else PLANT_FILE


def within_open(lo: float, hi: float) -> Any:
    """A float field in the open range (lo, hi)."""
    return field(metadata=value_range(lo, hi, lo_open=True, hi_open=True))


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
    body_friction_coefficient: float = within(0.0, 2.0)


@dataclass(frozen=True)
class Cutting:
    """The soil's cutting law (Sandvik) and the simulator's drilling load."""

    feed_force: float = positive(1e5)
    paper_feed_rate: float = positive(1.0)
    reference_feed_rate: float = positive(1.0)
    lateral_disturbance_ratio: float = within(0.0, 1.0)
    moment_regularisation_speed: float = positive(1e3)
    face_sliding_mass: float = nonneg(1e4)
    face_sliding_friction: float = within(0.0, 2.0)


@dataclass(frozen=True)
class FaceLaw:
    """How the soil face carries the load of a bit that does not cut (plant.yaml ``face:``)."""

    law: str = choice("elastic", "elastoplastic")
    elastic_indentation: float = within_open(0.0, 0.01)  # m, delta_e: the recoverable indentation
    relaxation_time: float = within_open(0.0, 100.0)  # s, tau: the plastic flow's time constant


@dataclass(frozen=True)
class TunnelParams:
    """The tunnel the robot bores (plant.yaml ``tunnel:``, :mod:`bore_sim.dynamics.bore_path`)."""

    model: str = choice("straight", "swept")  # straight: the x axis (the paper's); swept: the cut path
    section_spacing: float = within_open(0.0, 0.01)  # m of face advance between stored cross-sections
    # The bit's gauge cuts the wall its rim is pressed on (swept only): the lateral drillability relative
    # to the face's per mm of engaged gauge length (0: a rigid wall, the rim only presses it)
    gauge_drillability: float = within(0.0, 10.0)


@dataclass(frozen=True)
class ImuParams:
    """The drill head's simulated IMU (plant.yaml ``imu:``; :mod:`bore_sim.imu`): the error densities
    of :class:`bore_common.imu_noise.ImuNoise` (SI), the noise's seed and the sample rate."""

    gyro_noise_density: float = nonneg(1.0)  # rad/s/sqrt(Hz)
    gyro_bias_random_walk: float = nonneg(1.0)  # rad/s/sqrt(s)
    gyro_initial_bias: float = nonneg(1.0)  # rad/s, 1 sigma
    accel_noise_density: float = nonneg(10.0)  # m/s^2/sqrt(Hz)
    accel_bias_random_walk: float = nonneg(10.0)  # m/s^2/sqrt(s)
    seed: int = field(metadata=value_range(0, 2**31 - 1))
    rate: float = within_open(0.0, 1e4)  # Hz; the control rate must be a whole multiple of it


@dataclass(frozen=True)
class WorldParams:
    """Numerical bounds of the simulator's explicit contact forces."""

    damping_stability_ratio: float = within_open(0.0, 2.0)
    engine: str = choice("pybullet", "mujoco")  # the multibody engine (bore_sim.engines)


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
class PlantParams:
    """All plant parameters (plant.yaml)."""

    soil: Soil
    drilling: Cutting
    face: FaceLaw
    model: ModelParams
    world: WorldParams
    tunnel: TunnelParams
    imu: ImuParams


def plant_problems(plant: PlantParams, robot: RobotParams) -> list[str]:
    """What the plant file gets wrong about this robot (the soil's clearance is the robot's)."""
    problems: list[str] = []
    g = robot.geometry
    clearance = 0.5 * (g.drill_diameter - g.module_diameter)
    if abs(clearance - plant.soil.radial_clearance) > 1e-9:
        problems.append(
            f"soil.radial_clearance = {plant.soil.radial_clearance!r}: must equal (geometry.drill_diameter - "
            f"geometry.module_diameter)/2 = {clearance:g} of the robot file"
        )
    for name in ("fam", "bam"):
        if getattr(robot, name).stroke_max <= plant.soil.radial_clearance:
            problems.append(
                f"soil.radial_clearance = {plant.soil.radial_clearance!r}: the pads of the robot file's "
                f"{name} (stroke_max = {getattr(robot, name).stroke_max!r}) never reach the wall"
            )
    return problems


def plant_params_from_dict(
    data: Mapping[str, Any], source: str = "", robot: RobotParams | None = None
) -> PlantParams:
    """Validate ``data`` (the content of plant.yaml), against ``robot`` if given, and return it."""
    if robot is None:
        return validated(PlantParams, data, source)
    return validated(PlantParams, data, source, lambda p, problems: problems.extend(plant_problems(p, robot)))


register_validator(PlantParams, plant_params_from_dict)


def load_plant_params(path: str | Path | None = None, robot: RobotParams | None = None) -> PlantParams:
    """Load plant.yaml (:func:`plant_file` unless ``path`` is given) and validate it against ``robot``
    (default: :func:`bore_description.params.load_robot_params`)."""
    path = Path(path) if path is not None else plant_file()
    robot = robot if robot is not None else load_robot_params()
    return plant_params_from_dict(read_yaml(path), str(path), robot)


def soil_overlay_from_dict(data: Any, source: str = "") -> dict[str, dict[str, float]]:
    """Validate the content of a soil file: a ``soil:`` mapping (and optionally ``drilling:``,
    ``face:``) whose keys override plant.yaml's sections of the same name. Every key is optional;
    each given one is checked against its field's type and range (cross checks need the whole plant
    file and the robot: see :func:`apply_soil_overlay`)."""
    problems: list[str] = []
    sections = {"soil": Soil, "drilling": Cutting, "face": FaceLaw}
    overlay: dict[str, dict[str, float]] = {}
    if not isinstance(data, Mapping):
        shown = "an empty file" if data is None else f"{type(data).__name__} {data!r}"
        raise ParameterError(
            [f"<root>: expected a mapping with a soil: section (optionally drilling:, face:), got {shown}"],
            source,
        )
    for key in data:
        if key not in sections:
            problems.append(f"{key}: unknown section (valid sections: {', '.join(SOIL_SECTIONS)})")
    if "soil" not in data:
        problems.append("soil: missing (a soil file overrides plant.yaml's soil: section)")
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
            value = check_value(fields[key], raw, f"{name}.{key}", problems)
            if value is not None:
                values[key] = value
        overlay[name] = values
    if problems:
        raise ParameterError(problems, source)
    return overlay


def load_soil_overlay(path: str | Path) -> dict[str, dict[str, float]]:
    """Load and validate a soil file (see :func:`soil_overlay_from_dict`)."""
    return soil_overlay_from_dict(read_yaml(Path(path)), str(path))


def apply_soil_overlay(plant_data: Mapping[str, Any], overlay: Mapping[str, Mapping[str, Any]]) -> dict:
    """A copy of plant.yaml's content with the soil file's values in place (validate it with
    :func:`plant_params_from_dict`)."""
    merged = {key: dict(value) if isinstance(value, Mapping) else value for key, value in plant_data.items()}
    for section, values in overlay.items():
        base = merged.get(section)
        merged[section] = {**(base if isinstance(base, Mapping) else {}), **values}
    return merged
