"""bringup's mission options that set a file entry are checked with that entry's range, once."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.unit


@pytest.mark.parametrize(
    ("option", "value", "entry"),
    [
        ("friction", 3.0, "soil.friction_coefficient = 3.0"),
        ("youngs_modulus", -1.0, "soil.youngs_modulus_composite = -1.0"),
        ("cycles", 0, "gait.cycles = 0"),
        ("feed_rate", float("nan"), "gait.mission_feed_rate = nan"),
        ("control_rate", 0.5, "control_rate = 0.5"),
    ],
)
def test_option_refused_with_the_files_range(option: str, value: float, entry: str) -> None:
    from bore_bringup.config_files import FILE_OPTIONS
    from bore_bringup.options import MissionConfig
    from bore_control.config import load_gains, with_overrides
    from bore_sim.plant import load_plant_params

    problems = MissionConfig(**{option: value}).validate()
    flag = "--" + option.replace("_", "-")
    assert len(problems) == 1 and problems[0].startswith(f"{flag} {value!r}: {entry}: out of range"), problems
    # The same words as the file's own loader, which every node uses.
    where, key, kind = FILE_OPTIONS[option]
    base = load_gains() if where == "gains" else load_plant_params()
    with pytest.raises(ValueError) as exc:
        with_overrides(base, **{key: kind(value)})
    assert problems[0].removeprefix(f"{flag} {value!r}: ") in exc.value.problems


def test_good_options_pass_and_reach_the_in_process_parameters() -> None:
    from bore_bringup import inprocess
    from bore_bringup.options import MissionConfig

    assert MissionConfig(cycles=2, friction=0.4, youngs_modulus=1.5e6, feed_rate=1e-4).validate() == []
    world, _gait, (_robot, gains), _controllers, _rate = inprocess.build(
        cycles=2, friction=0.4, feed_rate=1e-4
    )
    try:
        assert gains.gait.cycles == 2 and gains.gait.mission_feed_rate == 1e-4
        assert world.plant.soil.friction_coefficient == 0.4
    finally:
        world.close()


def test_in_process_loop_refuses_an_option_with_the_same_words() -> None:
    from bore_bringup import inprocess
    from bore_bringup.options import MissionConfig
    from bore_control.config import ParameterError

    with pytest.raises(ParameterError) as exc:
        inprocess.build(youngs_modulus=-1.0)
    assert exc.value.problems == MissionConfig(youngs_modulus=-1.0).validate()


def test_file_options_reach_the_nodes_through_the_effective_files_only(tmp_path) -> None:
    """One configuration path: an option that sets a file's entry is written into the run's effective
    file (which every node reads) and into no node's parameters; only the simulator, which reads no
    controller's file, gets the effective gains' control rate and anchoring force as parameters."""
    import yaml
    from bore_bringup.config_files import FILE_OPTIONS, option_overrides, prepare_config
    from bore_bringup.graph import node_specs
    from bore_bringup.options import MissionConfig
    from bore_control.config import gains_from_dict
    from bore_sim.plant import plant_params_from_dict

    cfg = MissionConfig(
        cycles=1, anchoring_force=300.0, friction=0.4, youngs_modulus=2e8, feed_rate=1e-4, control_rate=50.0
    )
    assert cfg.validate() == []
    file_keys = {key.rsplit("__", 1)[-1] for _where, key, _kind in FILE_OPTIONS.values()}
    for spec in node_specs(cfg):
        if spec.name == "simulator":
            assert (spec.parameters["control_rate"], spec.parameters["initial_pad_force"]) == (50.0, 300.0)
            assert not (file_keys - {"control_rate"}) & set(spec.parameters), spec.parameters
        else:
            assert not file_keys & set(spec.parameters), (spec.name, spec.parameters)
    opts = cfg.file_options()
    env, problems = prepare_config(
        None,
        None,
        None,
        tmp_path,
        gains_overrides=option_overrides("gains", **opts),
        plant_overrides=option_overrides("plant", **opts),
    )
    assert problems == []
    gains_text = (tmp_path / "config" / "gains.yaml").read_text()
    gains = gains_from_dict(yaml.safe_load(gains_text), "gains")
    assert (gains.gait.cycles, gains.gait.anchoring_force, gains.control_rate) == (1, 300.0, 50.0)
    assert gains.gait.mission_feed_rate == 1e-4
    assert "# with gait.cycles = 1, gait.anchoring_force = 300.0" in gains_text
    plant = plant_params_from_dict(yaml.safe_load((tmp_path / "config" / "plant.yaml").read_text()), "plant")
    assert (plant.soil.friction_coefficient, plant.soil.youngs_modulus_composite) == (0.4, 2e8)
    assert set(env.values()) == {
        str((tmp_path / "config" / n).resolve()) for n in ("robot.yaml", "gains.yaml", "plant.yaml")
    }


def test_steer_reaches_the_nodes_as_the_in_process_loop_configures_it(tmp_path, monkeypatch) -> None:
    """``bringup --screws independent --steer 2,0``: the robot's screws, the PMs' moved stroke ends and
    the swept bore go into the effective files; the tilts into the propulsion controllers' parameters
    (the simulator gets none of bore_control's, only ``stop_on_jam``); the refusals are the in-process
    loop's words."""
    import math

    import yaml
    from bore_bringup.config_files import prepare_config
    from bore_bringup.graph import node_specs
    from bore_bringup.options import MissionConfig
    from bore_control.config import gains_from_dict, load_gains, load_robot_params
    from bore_control.steering import configure, steer_problems

    coupled = MissionConfig(steer=(2.0, 0.0)).validate()
    assert coupled == steer_problems(load_robot_params(), math.radians(2.0), 0.0) and coupled
    cfg = MissionConfig(cycles=1, screws="independent", steer=(2.0, 0.0))
    steer, changes, margin, problems = cfg.steer_setup()
    env, written = prepare_config(
        None,
        None,
        None,
        tmp_path,
        gains_overrides=changes,
        plant_overrides=cfg.steer_plant_overrides(),
        robot_overrides=cfg.robot_overrides(),
    )
    assert written == []
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    assert cfg.validate() == []
    robot = load_robot_params()
    assert robot.dpm.screws == robot.bpm.screws == "independent"
    expected, expected_gains, expected_margin, _ = configure(robot, load_gains(), 2.0, 0.0)
    gains = gains_from_dict(yaml.safe_load((tmp_path / "config" / "gains.yaml").read_text()), "gains")
    assert gains.gait == expected_gains.gait and margin == expected_margin > 1e-3
    assert "model: swept" in (tmp_path / "config" / "plant.yaml").read_text()
    specs = {s.name: s.parameters for s in node_specs(cfg)}
    assert (specs["dpm_controller"]["tilt_pitch"], specs["dpm_controller"]["tilt_yaw"]) == (
        expected.pitch,
        0.0,
    )
    assert specs["bpm_controller"]["tilt_pitch"] == expected.bpm_pitch
    assert specs["simulator"]["stop_on_jam"] is True
    assert not {"tilt_pitch", "tilt_yaw"} & set(specs["simulator"])
    assert MissionConfig(screws="independent", steer=(9.0, 0.0)).validate() == steer_problems(
        robot, math.radians(9.0), 0.0
    )
