"""Bad configuration (issue 7 part 4): a robot, gains or soil file with wrong types, missing keys or
out-of-range values makes ``bringup`` refuse to start, naming every bad entry (file, dotted key,
value, valid range or type), with exit code 2 and nothing half-started: no node process, no ``logs/``,
no ``bag/``, no run folder at all.

Each kind runs the real ``bringup`` as a subprocess (fast: it refuses before any ROS start-up). A run
carries a marker variable of its own in its environment, which every process it could start would
inherit, and a ``--domain-id`` of its own; after the exit no process may carry the marker or name the
run's output folder. Good custom files are accepted and are what the loaders of every node read.
"""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from bore_bringup.config_files import prepare_config
from bore_control import config
from bore_sim import plant as plant_config

pytestmark = pytest.mark.unit

BRINGUP = [sys.executable, "-m", "bore_bringup.bringup"]
HEADER = "bringup: refusing to start, bad configuration:"
EXIT_BAD_PARAMETERS = 2
FAST_S = 30.0  # generous on a loaded 2-core machine: a refusal takes well under a second
RUN_MARKER = "BORE_BAD_CONFIG_RUN"


def _robot() -> dict[str, Any]:
    return config.read_yaml(config.ROBOT_FILE)


def _gains() -> dict[str, Any]:
    return config.read_yaml(config.GAINS_FILE)


def _write(path: Path, data: Any) -> Path:
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def _set(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    out = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = out
    for part in parents:
        node = node[part]
    node[last] = value
    return out


def _delete(data: dict[str, Any], dotted: str) -> dict[str, Any]:
    out = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = out
    for part in parents:
        node = node[part]
    del node[last]
    return out


# Each kind: (files written into the test folder -> bringup options, fragments every one of which must
# appear in the message; one problem line is expected per fragment).
Case = Callable[[Path], tuple[list[str], list[str]]]


def wrong_type(d: Path) -> tuple[list[str], list[str]]:
    robot = _set(_set(_robot(), "transmission.drill_ratio", "high"), "geometry.pad_length", "5 cm")
    f = _write(d / "robot.yaml", robot)
    return ["--robot-config", str(f)], [
        f"{f}: transmission.drill_ratio = 'high': expected a number in (0, 1000]",
        f"{f}: geometry.pad_length = '5 cm': expected a number in (0, 0.5]",
    ]


def wrong_type_int(d: Path) -> tuple[list[str], list[str]]:
    f = _write(d / "gains.yaml", _set(_gains(), "gait.cycles", 2.5))
    return ["--gains-config", str(f)], [f"{f}: gait.cycles = 2.5: expected an integer in [1, 1000]"]


def missing_key(d: Path) -> tuple[list[str], list[str]]:
    f = _write(d / "gains.yaml", _delete(_delete(_gains(), "gait.stale_timeout"), "drill.kp"))
    return ["--gains-config", str(f)], [
        f"{f}: gait.stale_timeout: missing (expected a number in (0, 60])",
        f"{f}: drill.kp: missing (expected a number in [0, 1e+06])",
    ]


def missing_section(d: Path) -> tuple[list[str], list[str]]:
    f = _write(d / "robot.yaml", _delete(_robot(), "transmission"))
    return ["--robot-config", str(f)], [
        f"{f}: transmission: missing (expected a mapping of Transmission keys)",
    ]


def unknown_key(d: Path) -> tuple[list[str], list[str]]:
    gains = _set(_set(_gains(), "anchor.kpp", 1.0), "extra_section", {"a": 1})
    f = _write(d / "gains.yaml", gains)
    return ["--gains-config", str(f)], [
        f"{f}: anchor.kpp: unknown key (valid keys: kp, ki, kd,",
        f"{f}: extra_section: unknown key",
    ]


def out_of_range(d: Path) -> tuple[list[str], list[str]]:
    f = _write(d / "gains.yaml", _set(_set(_gains(), "control_rate", 0.5), "gait.cycles", 0))
    return ["--gains-config", str(f)], [
        f"{f}: control_rate = 0.5: out of range, valid range [1, 10000]",
        f"{f}: gait.cycles = 0: out of range, valid range [1, 1000]",
    ]


def malformed_yaml(d: Path) -> tuple[list[str], list[str]]:
    f = _write(d / "gains.yaml", "anchor:\n  kp: [1.0, 2.0\n  ki: 0.0\n")
    return ["--gains-config", str(f)], [f"{f}: not valid YAML: "]


def missing_file(d: Path) -> tuple[list[str], list[str]]:
    f = d / "no-such-robot.yaml"
    return ["--robot-config", str(f)], [f"cannot read {f}: No such file or directory"]


def not_finite(d: Path) -> tuple[list[str], list[str]]:
    text = (
        plant_config.PLANT_FILE.read_text()
        .replace("restitution: 0.5 ", "restitution: .nan ", 1)
        .replace("feed_force: 150.0 ", "feed_force: .inf ", 1)
    )
    f = _write(d / "plant.yaml", text)
    return ["--plant-config", str(f)], [
        f"{f}: soil.restitution = nan: out of range (not a finite number), valid range [0, 1]",
        f"{f}: drilling.feed_force = inf: out of range (not a finite number), valid range (0, 100000]",
    ]


def bad_soil(d: Path) -> tuple[list[str], list[str]]:
    soil = {"soil": {"youngs_modulus_composite": -2.0e6, "colour": "brown"}, "rocks": {"granite": 1}}
    f = _write(d / "soil.yaml", soil)
    return ["--soil-config", str(f)], [
        f"{f}: soil.youngs_modulus_composite = -2000000.0: out of range, valid range (0, 1e+12]",
        f"{f}: soil.colour: unknown key (valid keys: youngs_modulus_composite,",
        f"{f}: rocks: unknown section (valid sections: soil, drilling, face)",
    ]


def soil_cross_check(d: Path) -> tuple[list[str], list[str]]:
    # Valid on its own, but the clearance must match robot.yaml's geometry.
    f = _write(d / "soil.yaml", {"soil": {"radial_clearance": 0.01}})
    return ["--soil-config", str(f)], [
        f"{f} applied to {plant_config.PLANT_FILE}: soil.radial_clearance = 0.01: must equal "
        "(geometry.drill_diameter - geometry.module_diameter)/2 = 0.015 of the robot file",
    ]


def soil_not_a_mapping(d: Path) -> tuple[list[str], list[str]]:
    f = _write(d / "soil.yaml", "- clay\n- sand\n")
    return ["--soil-config", str(f)], [f"{f}: <root>: expected a mapping with a soil: section"]


def two_files(d: Path) -> tuple[list[str], list[str]]:
    g = _write(d / "gains.yaml", _set(_gains(), "gait.anchoring_force", -250.0))
    s = _write(d / "soil.yaml", {"soil": {"friction_coefficient": 3.0}, "drilling": {"feed_force": "lots"}})
    return ["--gains-config", str(g), "--soil-config", str(s)], [
        f"{g}: gait.anchoring_force = -250.0: out of range, valid range (0, 10000]",
        f"{s}: soil.friction_coefficient = 3.0: out of range, valid range [0, 2]",
        f"{s}: drilling.feed_force = 'lots': expected a number in (0, 100000]",
    ]


def three_files(d: Path) -> tuple[list[str], list[str]]:
    r = d / "missing-robot.yaml"
    g = _write(d / "gains.yaml", "gait: {cycles: 3\n")
    s = _write(d / "soil.yaml", {"soil": {"restitution": 1.5}})
    return ["--robot-config", str(r), "--gains-config", str(g), "--soil-config", str(s)], [
        f"cannot read {r}: No such file or directory",
        f"{g}: not valid YAML: ",
        f"{s}: soil.restitution = 1.5: out of range, valid range [0, 1]",
    ]


CASES: list[Case] = [
    wrong_type,
    wrong_type_int,
    missing_key,
    missing_section,
    unknown_key,
    out_of_range,
    malformed_yaml,
    missing_file,
    not_finite,
    bad_soil,
    soil_cross_check,
    soil_not_a_mapping,
    two_files,
    three_files,
]


def _live_processes(marker: str, out: Path) -> list[str]:
    """Processes (not zombies) whose environment carries ``marker`` or whose command line names ``out``."""
    env_entry = f"{RUN_MARKER}={marker}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if (entry / "stat").read_text().rsplit(")", 1)[1].split()[0] in ("Z", "X"):
                continue
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            if env_entry in (entry / "environ").read_bytes().split(b"\0") or str(out) in cmdline:
                found.append(f"{entry.name}: {cmdline.strip()}")
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile, or not ours to read
    return found


def _domain(index: int) -> int:
    """A domain id per run, never this session's (a graph that did start could not join other tests)."""
    session = int(os.environ.get("BORE_TEST_DOMAIN_ID", "0"))
    return [d for d in range(1, 102) if d != session][(index * 7 + session) % 100]


def _refused(spawn, ros_env, tmp_path: Path, args: list[str], index: int) -> tuple[str, Path]:
    """Run bringup with ``args``; assert exit 2, fast, nothing left behind. Returns the output."""
    out = tmp_path / "run"
    marker = uuid.uuid4().hex
    env = {**ros_env, RUN_MARKER: marker}
    t0 = time.monotonic()
    proc = spawn(
        *BRINGUP,
        "--out",
        str(out),
        "--domain-id",
        str(_domain(index)),
        "--quiet",
        "--no-plots",
        "--max-wall-time",
        "60",  # a guard only, should the refusal ever regress into a started mission
        *args,
        env=env,
        name="bringup",
    )
    code = proc.wait(timeout=90)
    elapsed = time.monotonic() - t0
    text = proc.output()
    assert code == EXIT_BAD_PARAMETERS, f"exit {code}, expected {EXIT_BAD_PARAMETERS}:\n{text}"
    assert elapsed < FAST_S, f"refusal took {elapsed:.1f} s (must come before any ROS start-up):\n{text}"
    assert not (out / "logs").exists() and not (out / "bag").exists(), f"half-started run in {out}"
    assert not out.exists(), f"a refused run left {sorted(p.name for p in out.iterdir())} in {out}"
    left = _live_processes(marker, out)
    assert not left, "processes left running after the refusal:\n  " + "\n  ".join(left)
    return text, out


@pytest.mark.parametrize("case", CASES, ids=[c.__name__ for c in CASES])
@pytest.mark.ros
def test_bad_configuration_is_refused(case: Case, spawn, ros_env, tmp_path: Path) -> None:
    args, fragments = case(tmp_path)
    text, _ = _refused(spawn, ros_env, tmp_path, args, CASES.index(case))
    assert HEADER in text, text
    lines = text.split(HEADER, 1)[1].strip("\n").splitlines()
    problems = [line.strip() for line in lines if line.startswith("  ")]
    for fragment in fragments:
        assert any(fragment in p for p in problems), f"{fragment!r} not named in:\n{text}"
    # Every bad entry on a line of its own, and nothing else reported.
    assert len(problems) == len(fragments), text
    assert "Traceback" not in text, text


@pytest.mark.ros
def test_bad_cli_value_after_good_files_leaves_no_config_folder(spawn, ros_env, tmp_path: Path) -> None:
    # The files pass, cfg.validate() refuses: the config/ just written must go again.
    gains = _write(tmp_path / "gains.yaml", _set(_gains(), "gait.cycles", 5))
    text, _ = _refused(spawn, ros_env, tmp_path, ["--gains-config", str(gains), "--cycles", "0"], 50)
    assert "bringup: refusing to start, bad parameters:" in text and "--cycles 0" in text, text


# ------------------------------------------------------------------ good files


@pytest.mark.mission
def test_good_custom_gains_are_written_and_read_by_every_loader(tmp_path: Path, monkeypatch) -> None:
    gains = _write(tmp_path / "gains.yaml", _set(_gains(), "gait.cycles", 7))
    out = tmp_path / "run"
    env, problems = prepare_config(None, gains, None, out)
    assert problems == []
    assert env == {
        config.ROBOT_ENV: str((out / "config" / "robot.yaml").resolve()),
        config.GAINS_ENV: str((out / "config" / "gains.yaml").resolve()),
        plant_config.PLANT_ENV: str((out / "config" / "plant.yaml").resolve()),
    }
    # The run folder records the configuration used: the same values as the files given.
    assert config.load_gains(env[config.GAINS_ENV]) == config.load_gains(gains)
    assert config.load_robot_params(env[config.ROBOT_ENV]) == config.load_robot_params(config.ROBOT_FILE)
    # A node process (it inherits the environment) loads the custom file with no path given ...
    probe = (
        "from bore_control.config import gains_file, load_gains; "
        "print(load_gains().gait.cycles, gains_file())"
    )
    res = subprocess.run(
        [sys.executable, "-c", probe], env={**os.environ, **env}, capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["7", env[config.GAINS_ENV]]
    # ... and so does bringup's own process (MissionConfig.resolved(), composed nodes).
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    assert config.load_gains().gait.cycles == 7
    assert config.gains_file() == Path(env[config.GAINS_ENV])
    from bore_bringup.options import MissionConfig

    assert MissionConfig().resolved()["cycles"] == 7
    assert MissionConfig(cycles=2).validate() == []


def test_good_soil_file_is_merged_into_the_effective_plant_file(tmp_path: Path) -> None:
    soil = _write(
        tmp_path / "soil.yaml",
        {
            "soil": {"youngs_modulus_composite": 1.5e6, "friction_coefficient": 0.4},
            "drilling": {"feed_force": 120.0},
        },
    )
    env, problems = prepare_config(None, None, soil, tmp_path / "run")
    assert problems == []
    merged = plant_config.load_plant_params(env[plant_config.PLANT_ENV])
    packaged = plant_config.load_plant_params(plant_config.PLANT_FILE)
    assert merged.soil.youngs_modulus_composite == 1.5e6
    assert merged.soil.friction_coefficient == 0.4
    assert merged.drilling.feed_force == 120.0
    # Everything the soil file does not name keeps plant.yaml's value; the robot file is untouched.
    assert merged.soil.restitution == packaged.soil.restitution
    assert merged.model == packaged.model
    assert merged.drilling.reference_feed_rate == packaged.drilling.reference_feed_rate
    assert config.load_robot_params(env[config.ROBOT_ENV]) == config.load_robot_params(config.ROBOT_FILE)
    assert str(soil.resolve()) in Path(env[plant_config.PLANT_ENV]).read_text().splitlines()[1]


def test_default_path_follows_the_environment(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.delenv(config.ROBOT_ENV, raising=False)
    monkeypatch.delenv(config.GAINS_ENV, raising=False)
    assert config.robot_file() == config.ROBOT_FILE and config.gains_file() == config.GAINS_FILE
    bad = _write(tmp_path / "gains.yaml", _set(_gains(), "gait.cycles", 0))
    monkeypatch.setenv(config.GAINS_ENV, str(bad))
    with pytest.raises(config.ParameterError, match=r"gait\.cycles = 0: out of range"):
        config.load_gains()
    # prepare_config with no file given checks the effective one too, and names it.
    env, problems = prepare_config(None, None, None, tmp_path / "run")
    assert env == {} and problems == [f"{bad}: gait.cycles = 0: out of range, valid range [1, 1000]"]
    assert not (tmp_path / "run").exists()
