"""What the command lines answer: bringup's --node-command and --help, every executable's --help,
and the project's ``ros2`` against ros2cli (interface show of services and actions)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

NODE_NAMES = (
    "simulator",
    "gait_state_machine",
    "ehm_controller",
    "dpm_controller",
    "fam_controller",
    "bpm_controller",
    "bam_controller",
)


@pytest.mark.unit
def test_node_command_with_an_unknown_node_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from bore_bringup.bringup import main

    out = tmp_path / "run"
    code = main(["--node-command", "fam_controler=python3 my_fam.py", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "unknown node 'fam_controler', valid: " + ", ".join(NODE_NAMES) in err
    assert not out.exists()  # nothing started, nothing written
    assert main(["--node-command", "fam_controller=", "--out", str(out)]) == 2
    assert "expected NODE=COMMAND" in capsys.readouterr().err
    code = main(["--composed", "--node-command", "fam_controller=python3 x.py", "--out", str(out)])
    assert code == 2 and "needs the nodes in processes" in capsys.readouterr().err


@pytest.mark.unit
def test_bringup_help_lists_the_nodes_and_the_appended_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    from bore_bringup.bringup import main

    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "NODE is one of " + ", ".join(NODE_NAMES) in text.replace("\n", " ").replace("  ", " ")
    assert "--ros-args -r __node:=NODE -p NAME:=VALUE" in text
    assert "docs/own_controller.md" in text


@pytest.mark.unit
def test_node_records_name_the_command_that_ran() -> None:
    from bore_bringup.processes import NodeSpec
    from bore_bringup.report import Report

    class Child:
        def __init__(self, name: str, command: list[str], instance: int) -> None:
            self.name, self.command, self.instance = name, command, instance

    class Supervisor:
        children = [Child("fam_controller", ["python3", "mine.py", "--ros-args"], 1)]
        retired = [Child("fam_controller", ["python3", "mine.py", "--ros-args", "-p", "x:=1"], 0)]

    class Mission:
        supervisor = Supervisor()
        specs = [
            NodeSpec(
                "fam_controller", "bore_control", "anchor_controller", "m", {"module": "fam"}, command=["x"]
            ),
            NodeSpec("bam_controller", "bore_control", "anchor_controller", "m", {"module": "bam"}),
        ]

    records = Report(Mission())._node_records()  # type: ignore[arg-type]
    assert records["fam_controller"]["executable"] == "--node-command"
    assert records["fam_controller"]["commands"] == [
        ["python3", "mine.py", "--ros-args", "-p", "x:=1"],
        ["python3", "mine.py", "--ros-args"],
    ]
    assert records["bam_controller"] == {
        "executable": "bore_control/anchor_controller",
        "parameters": {"module": "bam"},
        "commands": [],
    }


EXECUTABLES = [
    ("bore_control", "anchor_controller", "kp: double, default"),
    ("bore_control", "propulsion_controller", "pm_safety_threshold: double"),
    ("bore_control", "drill_controller", "command_filter_tau: double"),
    ("bore_control", "gait_state_machine", "drilling_time_limit: double"),
    ("bore_control", "config_check", "gains_file: string"),
    ("bore_control", "bore_estimator", "gyro_noise_density: double"),
    ("bore_control", "bore_plan", "plan_file: string"),
    ("bore_sim", "simulator", "physics_rate"),
    ("bore_bringup", "bringup", "--node-command"),
    ("bore_tools", "bench", "usage:"),
    ("bore_sim", "lockstep_floor", "usage:"),
    ("bore_tools", "module_sim", "usage:"),
    ("bore_tools", "dynamics_bench", "usage:"),
    ("bore_tools", "sim_bench", "usage:"),
    ("bore_tools", "sweep", "usage:"),
    ("bore_description", "generate_urdf", "usage:"),
]


@pytest.mark.ros
@pytest.mark.parametrize(("package", "executable", "shown"), EXECUTABLES)
def test_every_executable_answers_help(package: str, executable: str, shown: str) -> None:
    """``ros2 run <pkg> <exe> --help`` prints its parameters and exits 0; a node is not started."""
    result = subprocess.run(
        ["ros2", "run", package, executable, "--help"],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ),
        check=False,
    )
    assert result.returncode == 0, result
    assert shown in result.stdout, result.stdout
    assert " ready" not in result.stdout + result.stderr  # the nodes log "... ready" once started


# ---------------------------------------------------------------------------- ros2cli parity


def _ros2(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["ros2", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env or dict(os.environ),
        check=False,
    )


@pytest.mark.ros
def test_interface_show_of_a_service_expands_nested_types() -> None:
    """ros2interface's layout: each part of the service as a message, nested types one tab deeper
    without their comments, the parts separated by ---."""
    result = _ros2("interface", "show", "simulation_interfaces/srv/StepSimulation")
    assert result.returncode == 0, result
    lines = result.stdout.splitlines()
    assert lines[1:] == [
        "uint64 steps 1",
        "---",
        "Result result",
        "\tuint8 FEATURE_UNSUPPORTED = 0",
        "\tuint8 OK = 1",
        "\tuint8 NOT_FOUND = 2",
        "\tuint8 INCORRECT_STATE = 3",
        "\tuint8 OPERATION_FAILED = 4",
        "\tuint8 result",
        "\tstring error_message",
    ], result.stdout
    assert lines[0].startswith("#")
    bare = _ros2("interface", "show", "std_srvs/srv/Trigger", "--no-comments")
    assert bare.stdout.splitlines() == ["---", "bool success", "string message"], bare


@pytest.mark.ros
def test_interface_show_of_an_action(tmp_path: Path) -> None:
    """An action's three parts (goal, result, feedback), nested types expanded in each."""
    prefix = tmp_path / "prefix"
    share = prefix / "share" / "demo_actions"
    (share / "action").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "demo_actions").write_text("")
    (share / "action" / "Bore.action").write_text(
        "# goal\nfloat64 depth  # m\n---\nbuiltin_interfaces/Duration took\n---\nfloat64 done\n"
    )
    env = dict(os.environ, AMENT_PREFIX_PATH=f"{prefix}{os.pathsep}{os.environ.get('AMENT_PREFIX_PATH', '')}")
    result = _ros2("interface", "show", "demo_actions/action/Bore", env=env)
    assert result.returncode == 0, result
    assert result.stdout.splitlines() == [
        "# goal",
        "float64 depth  # m",
        "---",
        "builtin_interfaces/Duration took",
        "\tint32 sec",
        "\tuint32 nanosec",
        "---",
        "float64 done",
    ], result.stdout
    assert _ros2("interface", "package", "demo_actions", env=env).stdout.split() == [
        "demo_actions/action/Bore"
    ]
