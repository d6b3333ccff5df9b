"""Bad input to the dynamics (issue 3 part 5): every kind of invalid parameter is rejected with a
message naming the parameter, its value and the valid range, through
``bore_description.params.robot_params_from_dict`` (the robot), ``bore_sim.plant.plant_params_from_dict``
(the soil and the models' compliances) and through the model constructors; an
integration that meets NaN stops with the time and the state."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from bore_description.params import (
    ROBOT_FILE,
    ParameterError,
    load_robot_params,
    read_yaml,
    robot_params_from_dict,
)
from bore_sim.dynamics.actuator import VelocityServo
from bore_sim.dynamics.contact import PadContact
from bore_sim.dynamics.drilling import DrillingModel
from bore_sim.dynamics.integrator import ImplicitEulerStepper, ModuleState
from bore_sim.dynamics.model import Joint, ModuleModel, SimulationError
from bore_sim.dynamics.modules import build_anchor_model
from bore_sim.plant import PLANT_FILE, load_plant_params, plant_params_from_dict

PLANT_SECTIONS = ("soil", "model", "world")

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def robot_dict() -> dict:
    return read_yaml(ROBOT_FILE)


@pytest.fixture(scope="module")
def plant_dict() -> dict:
    return read_yaml(PLANT_FILE)


def _rejected(data: dict, *fragments: str, parse=robot_params_from_dict) -> str:
    with pytest.raises(ParameterError) as info:
        parse(data)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


def _with(data: dict, section: str, key: str, value) -> dict:
    out = copy.deepcopy(data)
    out[section][key] = value
    return out


@pytest.mark.parametrize(
    ("section", "key", "value", "valid"),
    [
        ("fam", "pad_mass", 0.0, "(0, 10]"),  # non-positive mass
        ("ehm", "drill_mass", -1.0, "(0, 100]"),
        ("dpm", "slider_mass", 0.0, "(0, 100]"),
        ("soil", "youngs_modulus_composite", 0.0, "(0, 1e+12]"),  # non-positive E*
        ("soil", "youngs_modulus_composite_soft", -2.0e6, "(0, 1e+12]"),
        ("fam", "stroke_max", 0.030, "[0, 0.025]"),  # strokes outside the paper's ranges
        ("bpm", "stroke_max", 0.021, "[0, 0.02]"),
        ("bam", "stroke_min", -0.001, "[0, 0.025]"),
        ("geometry", "pad_length", 0.0, "(0, 0.5]"),  # zero pad length
        ("model", "connection_stiffness", 0.0, "[1000, 1e+10]"),  # the model compliances
        ("model", "prismatic_servo_damping", -1.0, "[0, 1e+06]"),
        ("soil", "restitution", math.nan, "[0, 1]"),
    ],
)
def test_out_of_range_names_parameter_value_and_range(robot_dict, plant_dict, section, key, value, valid):
    plant = section in PLANT_SECTIONS
    data = _with(plant_dict if plant else robot_dict, section, key, value)
    parse = plant_params_from_dict if plant else robot_params_from_dict
    _rejected(data, f"{section}.{key} = {value!r}", valid, parse=parse)


def test_unknown_key_is_rejected(plant_dict):
    data = _with(plant_dict, "soil", "youngs_modulus", 2.0e6)
    _rejected(
        data, "soil.youngs_modulus: unknown key", "youngs_modulus_composite", parse=plant_params_from_dict
    )


def test_missing_key_and_section_are_rejected(robot_dict, plant_dict):
    data = copy.deepcopy(plant_dict)
    del data["soil"]["friction_coefficient"]
    _rejected(data, "soil.friction_coefficient: missing", parse=plant_params_from_dict)
    data = copy.deepcopy(plant_dict)
    del data["model"]
    _rejected(data, "model: missing", parse=plant_params_from_dict)
    data = copy.deepcopy(robot_dict)
    del data["transmission"]
    _rejected(data, "transmission: missing")


def test_removed_speed_filter_tau_is_unknown(robot_dict):
    _rejected(
        _with(robot_dict, "drilling", "speed_filter_tau", 0.2), "drilling.speed_filter_tau: unknown key"
    )


def test_every_problem_is_reported_at_once(robot_dict):
    data = _with(_with(robot_dict, "fam", "pad_mass", 0.0), "geometry", "pad_length", 0.0)
    message = _rejected(data, "fam.pad_mass = 0.0", "geometry.pad_length = 0.0")
    assert message.count("out of range") == 2


# ------------------------------------------------------------------ model constructors


def _contact(**changes) -> PadContact:
    values = dict(
        length=0.05,
        youngs_modulus=2.188e6,
        clearance=0.015,
        restitution=0.5,
        impact_velocity_floor=1e-3,
        friction_coefficient=0.5,
        friction_stiffness=5e5,
        friction_damping=1e3,
    )
    values.update(changes)
    return PadContact(**values)


@pytest.mark.parametrize(
    ("key", "value", "valid"),
    [
        ("length", 0.0, "(0, inf)"),
        ("youngs_modulus", 0.0, "(0, inf)"),
        ("youngs_modulus", -1.0, "(0, inf)"),
        ("clearance", 0.0, "(0, inf)"),
        ("restitution", 1.5, "[0, 1]"),
        ("friction_stiffness", math.nan, "(0, inf)"),
    ],
)
def test_pad_contact_rejects(key, value, valid):
    with pytest.raises(ValueError) as info:
        _contact(**{key: value})
    assert f"{key} = {value!r}" in str(info.value) and valid in str(info.value)


def _joint(**changes) -> Joint:
    values = dict(
        name="pad",
        kind="prismatic",
        axis=np.array([0.0, 1.0, 0.0]),
        rotation=np.eye(3),
        translation=np.zeros(3),
        mass=0.15,
        com=np.zeros(3),
        inertia_com=1e-4 * np.eye(3),
        lower=0.0,
        upper=0.025,
    )
    values.update(changes)
    return Joint(**values)


def test_model_constructors_reject_bad_masses_and_strokes():
    with pytest.raises(ValueError, match=r"joint pad: mass = 0\.0: out of range, valid range \(0, inf\)"):
        _joint(mass=0.0)
    with pytest.raises(ValueError, match=r"lower = 0\.03 must be below upper = 0\.025"):
        _joint(lower=0.03)
    with pytest.raises(ValueError, match=r"base mass = -1\.0: out of range, valid range \(0, inf\)"):
        ModuleModel("m", -1.0, np.zeros(3), np.eye(3), [_joint()], [], 9.81)
    with pytest.raises(ValueError, match=r"kind = 'ball'"):
        _joint(kind="ball")
    with pytest.raises(ValueError, match=r"diameter = 0\.0: out of range, valid range \(0, inf\)"):
        DrillingModel(diameter=0.0, entering_angle=1.0, specific_cutting_force=1.0)


def test_servo_rejects_non_positive_effort():
    robot = load_robot_params()
    model = build_anchor_model(robot, "fam")
    with pytest.raises(
        ValueError, match=r"max_effort = \[0\.0, 0\.0\]: out of range, valid range \(0, inf\)"
    ):
        VelocityServo(model, 0.0, load_plant_params(robot=robot).model)


# ------------------------------------------------------------------ NaN during integration


def test_integration_meeting_nan_stops_with_time_and_state():
    robot = load_robot_params()
    model = build_anchor_model(robot, "fam")
    stepper = ImplicitEulerStepper(model)
    state = ModuleState.at_rest(model)
    dt = 1e-3
    for _ in range(3):
        stepper.step(state, stepper.terms(state), dt, np.zeros(model.nv))
    tau = np.zeros(model.nv)
    tau[6] = math.nan
    with pytest.raises(SimulationError) as info:
        stepper.step(state, stepper.terms(state), dt, tau)
    message = str(info.value)
    assert "non-finite state at t = 0.004000 s" in message
    for part in ("position [", "quat [", "q [", "nu [", "nan"):
        assert part in message, message
