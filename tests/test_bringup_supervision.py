"""Process supervision of the bringup against dummy processes (no ROS graph)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from bore_bringup.processes import (
    NodeSpec,
    Supervisor,
    format_parameter,
    process_tree,
    resolve_executable,
    ros_arguments,
)

pytestmark = pytest.mark.unit

# A process that starts a grandchild in its own process group and sleeps.
PARENT = textwrap.dedent(
    """
    import subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(300)"])
    print(child.pid, flush=True)
    time.sleep(300)
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_gone(pids: list[int], timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(_alive(p) for p in pids):
            return True
        time.sleep(0.05)
    return False


def test_parameters_formatting() -> None:
    assert format_parameter(True) == "true"
    assert format_parameter(250.0) == "250.0"
    assert format_parameter(2e-4) == "0.0002"
    assert format_parameter(1e-10) == "1e-10"
    assert format_parameter(3) == "3"
    assert ros_arguments("fam_controller", {"module": "fam", "lockstep": False}) == [
        "--ros-args",
        "-r",
        "__node:=fam_controller",
        "-p",
        "module:=fam",
        "-p",
        "lockstep:=false",
    ]


def test_resolve_executable_falls_back_to_module() -> None:
    cmd = resolve_executable("no_such_package_xyz", "exe", "bore_bringup.bringup")
    assert cmd[0] == sys.executable and "from bore_bringup.bringup import main" in cmd[-1]


def test_resolve_executable_uses_installed_script() -> None:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix("bore_control"))
    except PackageNotFoundError:
        return  # not installed in this environment
    exe = prefix / "lib" / "bore_control" / "anchor_controller"
    if exe.exists():
        assert resolve_executable("bore_control", "anchor_controller", "bore_control.anchor_node") == [
            str(exe)
        ]


@pytest.mark.mission
def test_stop_all_kills_groups_and_grandchildren(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path / "logs")
    children = [
        sup.start(NodeSpec(f"n{i}", "x", "x", "x", command=[sys.executable, "-c", PARENT])) for i in range(3)
    ]
    grandchildren = []
    for c in children:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not c.stdout_path.read_text().strip():
            time.sleep(0.05)
        grandchildren.append(int(c.stdout_path.read_text().split()[0]))
    sup.sample_memory()
    assert sup.peak_rss_kb() > 0
    pids = sup.pids() + grandchildren
    assert all(_alive(p) for p in pids)
    codes = sup.stop_all(grace=2.0)
    assert set(codes) == {"n0", "n1", "n2"}
    assert _wait_gone(pids)


@pytest.mark.mission
def test_dead_child_reported_with_exit_code_and_stderr(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path / "logs")
    sup.start(
        NodeSpec("sleeper", "x", "x", "x", command=[sys.executable, "-c", "import time; time.sleep(60)"])
    )
    sup.start(
        NodeSpec(
            "crasher",
            "x",
            "x",
            "x",
            command=[
                sys.executable,
                "-c",
                "import sys; print('boom: bad thing', file=sys.stderr); sys.exit(7)",
            ],
        )
    )
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not sup.dead():
        time.sleep(0.05)
    dead = sup.dead()
    assert [(c.name, code) for c, code in dead] == [("crasher", 7)]
    assert "boom: bad thing" in dead[0][0].stderr_tail()
    sup.stop_all(grace=1.0)
    assert not sup.alive()


@pytest.mark.mission
def test_children_die_with_a_killed_supervisor(tmp_path: Path) -> None:
    """PR_SET_PDEATHSIG: even SIGKILL of the supervising process leaves no node behind."""
    script = textwrap.dedent(
        f"""
        import sys, time
        from bore_bringup.processes import NodeSpec, Supervisor
        sup = Supervisor({str(tmp_path / "logs")!r})
        sleep = [sys.executable, "-c", "import time; time.sleep(300)"]
        c = sup.start(NodeSpec("sleeper", "x", "x", "x", command=sleep))
        print(c.pid, flush=True)
        time.sleep(300)
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        child = int(proc.stdout.readline())
        assert _alive(child) and child in process_tree(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        assert _wait_gone([child])
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
