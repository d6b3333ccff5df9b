"""The `ros2` command line (the project's shim on a PyPI-wheel install, the real ros2cli elsewhere):
`ros2 run` of the packages' entry points, topic echo/list/info/hz, node list, interface show, services,
and ros2cli's error messages. Waits are polls with deadlines; every process is stopped at teardown."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
HELPER = Path(__file__).with_name("cli_helper.py")
ROS2 = shutil.which("ros2") or "ros2"


def ros2(*args: str, env: dict[str, str], timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([ROS2, *args], env=env, capture_output=True, text=True, timeout=timeout)


def poll(check: Callable[[], bool], timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if check():
            return True
        time.sleep(0.1)
    return False


def yaml_docs(text: str) -> list[dict]:
    """ros2 topic echo output: YAML documents each followed by a '---' line."""
    return [yaml.safe_load(doc) for doc in text.split("\n---\n") if doc.strip() and doc.strip() != "---"]


def _start_config_check(spawn):
    proc = spawn(ROS2, "run", "bore_control", "config_check", name="config_check")
    assert proc.wait_for_output("parameters valid", timeout=60), proc.output()
    return proc


@pytest.fixture(scope="module")
def config_check(module_spawn):
    """One config_check node for the tests that only read its graph and topic."""
    return _start_config_check(module_spawn)


@pytest.fixture
def own_config_check(spawn):
    """A config_check node of the test's own (the test stops it)."""
    return _start_config_check(spawn)


@pytest.fixture(scope="module")
def helper(module_spawn):
    """One helper process for the tests that only read what it publishes and serves."""
    proc = module_spawn(sys.executable, str(HELPER), name="cli_helper")
    assert proc.wait_for_output("cli_helper ready", timeout=60), proc.output()
    return proc


def test_ros2_on_path_is_real_or_shim() -> None:
    assert shutil.which("ros2"), "env.sh must put a ros2 command on PATH"
    real = subprocess.run([sys.executable, "-c", "import ros2cli"], capture_output=True).returncode == 0
    text = Path(ROS2).read_text(errors="replace")
    assert ("bore_ros2" in text) != real, (
        "the shim must be installed exactly when no real ros2cli is importable"
    )


def test_run_config_check_and_echo_latched_summary(config_check, ros_env) -> None:
    # The node published once, before this subscriber existed: only a transient-local subscription gets it.
    out = ros2("topic", "echo", "/bore/config", "--once", "--full-length", env=ros_env)
    assert out.returncode == 0, out.stderr
    docs = yaml_docs(out.stdout)
    assert len(docs) == 1 and set(docs[0]) == {"data"}
    summary = yaml.safe_load(docs[0]["data"])
    assert {"robot_file", "gains_file", "robot", "gains"} <= set(summary)
    assert out.stdout.rstrip().endswith("---")


def test_echo_with_type_and_field(config_check, ros_env) -> None:
    out = ros2(
        "topic", "echo", "/bore/config", "std_msgs/msg/String", "--once", "--field", "data", env=ros_env
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("robot_file: ")
    # A selected string field is printed raw and whole (ros2cli truncates only inside YAML messages).
    assert out.stdout.endswith("control_rate: 100.0\n\n---\n") and len(out.stdout) > 200


def test_topic_list_node_list_and_info(config_check, ros_env) -> None:
    listing: dict[str, str] = {}

    def listed() -> bool:
        listing["plain"] = ros2("topic", "list", env=ros_env).stdout
        return "/bore/config" in listing["plain"].splitlines()

    assert poll(listed, 60), listing
    typed = ros2("topic", "list", "-t", env=ros_env).stdout.splitlines()
    assert "/bore/config [std_msgs/msg/String]" in typed
    assert poll(lambda: "/config_check" in ros2("node", "list", env=ros_env).stdout.splitlines(), 60)
    verbose: dict[str, object] = {}

    def named() -> bool:
        verbose["info"] = ros2("topic", "info", "/bore/config", "-v", env=ros_env)
        return "Node name: config_check" in verbose["info"].stdout

    assert poll(named, 60), verbose
    info = verbose["info"]
    assert info.returncode == 0, info.stderr
    assert info.stdout.startswith("Type: std_msgs/msg/String\n")
    assert "Publisher count: 1" in info.stdout
    assert "Durability: TRANSIENT_LOCAL" in info.stdout and "Node name: config_check" in info.stdout


def test_echo_nested_message_yaml(helper, ros_env) -> None:
    out = ros2("topic", "echo", "/cli_test/anchor", "--once", env=ros_env)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert text.startswith("header:\n  stamp:\n    sec: 3\n    nanosec: 500\n  frame_id: fam_link\ntick: ")
    assert "module: fam\npad_position:\n- 0.016\n- 0.0165\n" in text
    assert "slipping:\n- false\n- true\n" in text
    doc = yaml_docs(text)[0]
    assert doc["normal_force"] == [250.0, 249.5] and doc["axial_position"] == 0.5
    # The topic is being published: no "not published yet" warning (it was printed when the type was
    # found before the publisher had been discovered).
    assert "does not appear to be published yet" not in out.stdout + out.stderr


@pytest.mark.parametrize(
    ("field", "printed"),
    [
        # ros2cli prints a non-message field with str(): a fixed-size array is a numpy array.
        ("normal_force", "[250.  249.5]"),
        ("pad_position", "[0.016  0.0165]"),
        ("slipping", "[False, True]"),  # bool[2]: rclpy holds a list, not numpy
        ("module", "fam"),
        ("header.stamp.sec", "3"),
    ],
)
def test_echo_field_prints_like_ros2cli(helper, ros_env, field: str, printed: str) -> None:
    out = ros2("topic", "echo", "/cli_test/anchor", "--once", "--field", field, env=ros_env)
    assert out.returncode == 0, out.stderr
    assert out.stdout == f"{printed}\n---\n", out.stdout
    assert "does not appear to be published yet" not in out.stdout + out.stderr


def test_echo_field_with_csv_is_raw_too(helper, ros_env) -> None:
    out = ros2("topic", "echo", "/cli_test/anchor", "--once", "--csv", "--field", "normal_force", env=ros_env)
    assert out.returncode == 0, out.stderr
    assert out.stdout == "[250.  249.5]\n---\n", out.stdout


def test_echo_field_of_a_nested_message_is_yaml(helper, ros_env) -> None:
    out = ros2("topic", "echo", "/cli_test/anchor", "--once", "--field", "header.stamp", env=ros_env)
    assert out.returncode == 0, out.stderr
    assert yaml_docs(out.stdout)[0] == {"sec": 3, "nanosec": 500}


def test_topic_hz(spawn, helper) -> None:
    hz = spawn(ROS2, "topic", "hz", "/cli_test/anchor", name="hz")
    assert hz.wait_for_output("average rate:", timeout=60), hz.output()
    hz.signal(signal.SIGINT)
    assert hz.wait(timeout=20) == 0
    assert "Traceback" not in hz.output()


def test_service_list_and_call(helper, ros_env) -> None:
    assert poll(lambda: "/cli_test/trigger" in ros2("service", "list", env=ros_env).stdout.splitlines(), 60)
    out = ros2("service", "call", "/cli_test/trigger", "std_srvs/srv/Trigger", env=ros_env)
    assert out.returncode == 0, out.stderr
    assert "requester: making request:" in out.stdout and "response:" in out.stdout
    assert "success=True" in out.stdout and "message='triggered'" in out.stdout


def test_run_forwards_ros_args_and_fails_on_bad_file(ros_env, tmp_path) -> None:
    bad = tmp_path / "robot.yaml"
    bad.write_text("geometry: {drill_diameter: -1}\n")
    out = ros2("run", "bore_control", "config_check", "--ros-args", "-p", f"robot_file:={bad}", env=ros_env)
    assert out.returncode != 0
    assert "invalid parameters" in out.stderr + out.stdout


def test_run_stops_cleanly_on_sigint(own_config_check) -> None:
    own_config_check.signal(signal.SIGINT)
    assert own_config_check.wait(timeout=20) == 0
    assert "Traceback" not in own_config_check.output()


def test_echo_unpublished_topic_with_type_waits_until_sigint(spawn) -> None:
    echo = spawn(ROS2, "topic", "echo", "/cli_test/nobody", "std_msgs/msg/String", name="echo_wait")
    assert echo.wait_for_output(
        "WARNING: topic [/cli_test/nobody] does not appear to be published yet", 60
    ), echo.output()
    assert echo.proc.poll() is None, "echo must keep waiting for a publisher"
    echo.signal(signal.SIGINT)
    assert echo.wait(timeout=20) == 0
    assert "Traceback" not in echo.output()


def test_echo_unpublished_topic_without_type_fails(ros_env) -> None:
    out = ros2("topic", "echo", "/cli_test/nobody", "--spin-time", "0.5", env=ros_env)
    assert out.returncode != 0
    assert "does not appear to be published yet" in out.stdout + out.stderr
    assert "Could not determine the type for the passed topic" in out.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("run", "no_such_package", "x"), "Package 'no_such_package' not found"),
        (("run", "bore_control", "no_such_executable"), "No executable found"),
        (("topic", "echo", "/x", "bore_msgs/msg/NoSuchType"), "The passed message type is invalid"),
        (("topic", "echo", "/x", "no_such_pkg/msg/String"), "The passed message type is invalid"),
        (("interface", "show", "no_such_pkg/msg/X"), "Unknown package 'no_such_pkg'"),
        (("interface", "show", "bore_msgs/msg/NoSuchType"), "Could not find the interface"),
    ],
)
def test_errors_exit_non_zero_with_ros2cli_message(ros_env, args: tuple[str, ...], message: str) -> None:
    out = ros2(*args, env=ros_env)
    assert out.returncode != 0
    assert message in out.stderr


def test_interface_show_prints_msg_file_with_nested_types(ros_env) -> None:
    import bore_msgs

    out = ros2("interface", "show", "bore_msgs/msg/AnchorState", env=ros_env)
    assert out.returncode == 0, out.stderr
    share = Path(bore_msgs.__file__).resolve().parents[4] / "share" / "bore_msgs" / "msg"
    source = (share / "AnchorState.msg").read_text().splitlines()
    shown = out.stdout.splitlines()
    assert [ln for ln in shown if not ln.startswith("\t")] == [ln.rstrip() for ln in source]
    assert "\tbuiltin_interfaces/Time stamp" in shown and "\t\tint32 sec" in shown


def test_bore_tools_module_sim_help(ros_env) -> None:
    prefix = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    assert any((Path(p) / "lib" / "bore_tools" / "module_sim").exists() for p in prefix), (
        "bore_tools's module_sim entry point is not installed (run scripts/setup.sh)"
    )
    out = ros2("run", "bore_tools", "module_sim", "--help", env=ros_env)
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()


GRAPH_NODES = {
    # node name: (ros2 run arguments, a parameter and its value as `ros2 param get` prints it)
    "simulator": (
        ("bore_sim", "simulator", "-p", "autostart:=false"),
        "clock_mode",
        "String value is: lockstep",
    ),
    "gait_state_machine": (("bore_control", "gait_state_machine"), "autostart", "Boolean value is: False"),
    "fam_controller": (
        ("bore_control", "anchor_controller", "-p", "module:=fam"),
        "module",
        "String value is: fam",
    ),
    "bam_controller": (
        ("bore_control", "anchor_controller", "-p", "module:=bam"),
        "frozen_state_ticks",
        "Integer value is: 25",
    ),
    "dpm_controller": (
        ("bore_control", "propulsion_controller", "-p", "module:=dpm"),
        "module",
        "String value is: dpm",
    ),
    "bpm_controller": (
        ("bore_control", "propulsion_controller", "-p", "module:=bpm"),
        "activation_timeout",
        "Double value is: 0.25",
    ),
    "ehm_controller": (("bore_control", "drill_controller"), "lockstep", "Boolean value is: True"),
}


def test_param_list_and_get_on_every_node_of_the_graph(spawn, ros_env) -> None:
    """`ros2 param list` and `ros2 param get` answer for every node of the graph (parameter services on)."""
    for name, (run_args, _param, _printed) in GRAPH_NODES.items():
        pkg, exe, *params = run_args
        spawn(ROS2, "run", pkg, exe, "--ros-args", "-r", f"__node:={name}", *params, name=name)
    expected = {f"/{n}" for n in GRAPH_NODES}

    def listed() -> dict[str, list[str]]:
        out = ros2("param", "list", "--spin-time", "2", env=ros_env)
        nodes: dict[str, list[str]] = {}
        current = None
        for line in out.stdout.splitlines():
            if not line.startswith(" ") and line.endswith(":"):
                current = line[:-1]
                nodes[current] = []
            elif current is not None and line.strip():
                nodes[current].append(line.strip())
        return nodes

    nodes: dict[str, list[str]] = {}
    assert poll(lambda: expected <= set(nodes.update(listed()) or nodes), timeout=60), nodes
    for name, (_run, param, printed) in GRAPH_NODES.items():
        assert param in nodes[f"/{name}"], (name, nodes[f"/{name}"])
        assert "use_sim_time" in nodes[f"/{name}"]
        out = ros2("param", "get", f"/{name}", param, env=ros_env)
        assert out.returncode == 0, (name, out.stderr)
        assert out.stdout.strip() == printed, (name, out.stdout)
    out = ros2("param", "get", "/simulator", "no_such_parameter", env=ros_env)
    assert out.returncode == 1 and "Parameter not set" in out.stderr
    dump = yaml.safe_load(ros2("param", "dump", "/fam_controller", env=ros_env).stdout)
    assert dump["/fam_controller"]["ros__parameters"]["module"] == "fam"


def test_echo_joint_states_of_a_simulator_started_alone(spawn, ros_env) -> None:
    """A lockstep simulator with no controllers shows tick 0 (the robot as it stands) at once."""
    sim = spawn(ROS2, "run", "bore_sim", "simulator", name="simulator")
    assert sim.wait_for_output("simulator ready", timeout=60), sim.output()
    out = ros2("topic", "echo", "/joint_states", "--once", env=ros_env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "does not appear to be published yet" not in out.stdout + out.stderr
    msg = yaml_docs(out.stdout)[0]
    assert msg["header"]["stamp"] == {"sec": 0, "nanosec": 0}
    assert len(msg["name"]) == len(msg["position"]) == 7
    assert "fam_pad_right_joint" in msg["name"]
    description = ros2(
        "topic", "echo", "/robot_description", "--once", "--field", "data", "--full-length", env=ros_env
    )
    assert description.returncode == 0 and "bore_propagator" in description.stdout
