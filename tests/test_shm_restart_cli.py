"""No Fast DDS error on a ``ros2`` call while graphs on the machine restart killed nodes.

Two graphs, on domains 51 and 52 (``BORE_TEST_SHM_DOMAINS``), each a pair of controllers under a
:class:`~bore_bringup.processes.Supervisor`. In each, one controller is SIGKILLed and restarted
as bringup restarts a node: the dead one's ports are taken over by a placeholder
(:mod:`bore_bringup.port_keeper`), so the replacement gets fresh ports. Before, the supervisor held
their lock files, and every new participant on the machine, on any domain, logged ``Failed init_port
fastrtps_port70NN: open_and_lock_file failed`` once per held port.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bore_bringup.processes import NodeSpec, Supervisor, process_tree
from bore_bringup.shm import lock_owners, zombies

pytestmark = pytest.mark.ros

DOMAINS = tuple(os.environ.get("BORE_TEST_SHM_DOMAINS", "51,52").split(","))


def _controller(module: str) -> NodeSpec:
    return NodeSpec(
        f"{module}_controller",
        "bore_control",
        "anchor_controller",
        "bore_control.anchor_node",
        {"module": module},
        command=[sys.executable, "-m", "bore_control.anchor_node"],
    )


def _ros2(domain: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=domain)
    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=120, env=env, check=False)


def _wait_nodes(domain: str, names: set[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    deadline = time.monotonic() + timeout
    while True:
        listed = _ros2(domain, "node", "list")
        if names <= {n.strip("/") for n in listed.stdout.split()} or time.monotonic() > deadline:
            return listed


def _foreign_lines(stderr: str, ours: set[int]) -> tuple[list[str], list[str]]:
    """(lines of ours, lines of foreign holders): a ``Failed init_port fastrtps_portN`` line whose
    port's lock a process outside this test holds (another checkout's graph on a shared machine, with
    the lock-holding supervisor) is foreign; every other line is ours."""
    mine, foreign = [], []
    for line in stderr.splitlines():
        m = re.search(r"Failed init_port (fastrtps_port\d+)", line)
        owners = lock_owners(m.group(1)) if m else set()
        (foreign if owners and not owners & ours else mine).append(line)
    return mine, foreign


def test_ros2_calls_stay_clean_while_graphs_restart_killed_nodes(tmp_path: Path) -> None:
    graphs: list[Supervisor] = []
    try:
        for domain in DOMAINS:
            sup = Supervisor(tmp_path / f"logs{domain}", dict(os.environ, ROS_DOMAIN_ID=domain))
            graphs.append(sup)
            for module in ("fam", "bam"):
                sup.start(_controller(module))
        for domain in DOMAINS:
            listed = _wait_nodes(domain, {"fam_controller", "bam_controller"})
            assert {"fam_controller", "bam_controller"} <= {n.strip("/") for n in listed.stdout.split()}, (
                listed
            )
        for sup in graphs:
            for c in sup.children:
                c.sample_memory()  # the Fast DDS files each maps (its own and its peers')
            fam = next(c for c in sup.children if c.name == "fam_controller")
            fam.signal_group(signal.SIGKILL)
            fam.proc.wait(timeout=10)
            dead = sorted(zombies(fam.shm_files))
            siblings = {p for c in sup.children for p in process_tree(c.pid)}
            sup.restart(fam)  # as bringup restarts a node
            assert sup.held_ports, f"no zombie port of the killed controller was taken over: {dead}"
            # Each has a live owner before the replacement starts (a flock is exclusive: while it
            # lives, the replacement cannot open the port): a placeholder of the supervisor, or a
            # participant created elsewhere on the machine at that moment (the metatraffic ports
            # are shared by every domain, and another test's graph may be starting a node).
            keepers = set(sup.port_keeper.pids())
            for port in sup.held_ports:
                owners = lock_owners(port)
                if not owners:
                    # Its owner at the take-over was a participant elsewhere that has ended since
                    # (the take-over re-takes those that end before it returns): only that may leave
                    # a port without an owner.
                    then = sup.port_keeper.owners[port]
                    assert then and not then & keepers, (port, then, "no live owner")
                    assert not any(Path(f"/proc/{pid}").exists() for pid in then), (port, then)
                    print(f"{port}: its outside owner {sorted(then)} ended after the take-over")
                    continue
                assert not owners & siblings, (port, owners, "taken by a controller of the graph")
                if not owners <= keepers:
                    print(f"{port}: taken by a participant outside this test ({sorted(owners - keepers)})")
        for domain in DOMAINS:
            listed = _wait_nodes(domain, {"fam_controller", "bam_controller"})
            assert "fam_controller" in listed.stdout, listed
        for sup in graphs:
            assert all(c.poll() is None for c in sup.children)  # the replacements run
        ours = {os.getpid()} | {p for sup in graphs for c in sup.children for p in process_tree(c.pid)}
        ours |= {p for sup in graphs for p in sup.port_keeper.pids()}
        for domain in DOMAINS:
            for args in (("topic", "list"), ("node", "list")):
                result = _ros2(domain, *args)
                assert result.returncode == 0, result
                mine, foreign = _foreign_lines(result.stderr, ours)
                assert mine == [], result.stderr
                if foreign:
                    print(
                        f"ros2 {' '.join(args)}, domain {domain}: {len(foreign)} lines of ports held outside"
                    )
            assert "/fam/command" in _ros2(domain, "topic", "list").stdout
    finally:
        for sup in graphs:
            sup.stop_all()
    for sup in graphs:
        assert sup.port_keeper.kept() == 0
