"""Live parameters: a gain set on a running node is in force from its next tick, checked as the file is.

The pure half (:func:`bore_control.retune.retune`: the changed parameters into a running core, its
state kept) and the node half (a running controller process, set through the project's ``ros2 param
set``; its refusals and read-only parameters), and the summary's list of the changes from a bag.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_control.gait import GaitInputs, GaitState, GaitStateMachine
from bore_control.module_controller import AnchorController, DrillController
from bore_control.retune import retune

ROBOT = load_robot_params()
GAINS = load_gains()
DT = 1.0 / GAINS.control_rate


def _anchor_state(force: float, pos: float = 0.012) -> SimpleNamespace:
    return SimpleNamespace(pad_position=[pos, pos], normal_force=[force, force])


def _engage() -> SimpleNamespace:
    return SimpleNamespace(state=int(GaitState.ENGAGING), fam=1, bam=1, fam_force=0.0, bam_force=0.0)


@pytest.mark.unit
@pytest.mark.parametrize("law", ["per_pad", "common_differential"])
def test_retune_changes_the_gain_and_keeps_the_integral(law: str) -> None:
    """Under either anchor law (the paper's per-pad PIDs, the default, and the common/differential
    one) a live kp reaches every PID of the law in use and keeps its integral."""
    gains = with_overrides(GAINS, anchor__law=law)

    def pids(c: AnchorController) -> list:
        return c.law.pad_pids if law == "per_pad" else [c.law.pid]

    running = AnchorController(ROBOT, gains, "fam", DT)
    for force in (200.0, 220.0, 240.0):
        running.update(_anchor_state(force), _engage())
    integrals = [pid.integral for pid in pids(running)]
    assert all(i != 0.0 for i in integrals)
    new = with_overrides(gains, anchor__kp=8.0)
    changed = retune(
        running, AnchorController(ROBOT, gains, "fam", DT), AnchorController(ROBOT, new, "fam", DT)
    )
    assert all(pid.kp == 8.0 for pid in pids(running)), changed
    assert all(path.endswith(".kp") for path in changed), changed  # nothing else differs
    assert [pid.integral for pid in pids(running)] == integrals  # the state is the running core's
    # the next tick: exactly what the same controller gives with kp changed between the ticks
    reference = AnchorController(ROBOT, gains, "fam", DT)
    for force in (200.0, 220.0, 240.0):
        reference.update(_anchor_state(force), _engage())
    for pid in pids(reference):
        pid.kp = 8.0
        pid.parameters_changed()
    assert running.update(_anchor_state(245.0), _engage()) == reference.update(
        _anchor_state(245.0), _engage()
    )


@pytest.mark.unit
def test_retune_recomputes_cached_coefficients() -> None:
    """The drill's command lag caches its gain per dt: a new time constant must reach it."""
    running = DrillController(ROBOT, GAINS, DT)
    on = SimpleNamespace(drill_on=True)
    running.update(SimpleNamespace(speed=0.0), on)
    new = with_overrides(GAINS, drill__command_filter_tau=0.05)
    retune(running, DrillController(ROBOT, GAINS, DT), DrillController(ROBOT, new, DT))
    fresh = DrillController(ROBOT, new, DT)
    fresh.update(SimpleNamespace(speed=0.0), on)
    fresh.law.motor_velocity = running.law.motor_velocity  # same starting command
    fresh.law.pid.reset(measurement=0.0)
    running.law.pid.reset(measurement=0.0)
    assert running.update(SimpleNamespace(speed=1.0), on) == fresh.update(SimpleNamespace(speed=1.0), on)


@pytest.mark.unit
def test_retune_gait_keeps_its_state() -> None:
    running = GaitStateMachine(ROBOT, GAINS)
    running.start()
    inputs = GaitInputs()
    inputs.stamps = [0.0] * 5
    running.step(inputs, 0.0)
    state, entered = running.state, running.entered_at
    new_gait = dataclasses.replace(GAINS.gait, cycles=5, drilling_time_limit=500.0)
    new = with_overrides(GAINS, gait__cycles=5, gait__drilling_time_limit=500.0)
    assert new.gait == new_gait
    changed = retune(running, GaitStateMachine(ROBOT, GAINS), GaitStateMachine(ROBOT, new))
    assert running.cycles == 5 and running.time_limits[GaitState.DRILLING] == 500.0
    assert {"cycles", "time_limits", "params"} <= set(changed)
    assert (running.state, running.entered_at) == (state, entered)


@pytest.mark.unit
def test_parameter_changes_from_a_bag(tmp_path: Path) -> None:
    """summary.json's parameter_changes: the changed (not the declared) parameters, with their tick."""
    from bore_sim.mission.bagio import make_typestore, parameter_changes
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = make_typestore()
    Event = store.types["rcl_interfaces/msg/ParameterEvent"]
    Param = store.types["rcl_interfaces/msg/Parameter"]
    Value = store.types["rcl_interfaces/msg/ParameterValue"]
    Time = store.types["builtin_interfaces/msg/Time"]

    def value(double: float) -> Any:
        import numpy as np

        return Value(
            type=3,
            bool_value=False,
            integer_value=0,
            double_value=double,
            string_value="",
            byte_array_value=np.array([], dtype=np.uint8),
            bool_array_value=np.array([], dtype=bool),
            integer_array_value=np.array([], dtype=np.int64),
            double_array_value=np.array([], dtype=np.float64),
            string_array_value=[],
        )

    def event(new: list, changed: list) -> Any:
        return Event(
            stamp=Time(sec=0, nanosec=0),
            node="/fam_controller",
            new_parameters=new,
            changed_parameters=changed,
            deleted_parameters=[],
        )

    bag = tmp_path / "bag"
    with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/parameter_events", "rcl_interfaces/msg/ParameterEvent", typestore=store)
        w.write(conn, 0, store.serialize_cdr(event([Param(name="kp", value=value(4.0))], []), conn.msgtype))
        ns = int(round(123 * DT * 1e9))
        w.write(conn, ns, store.serialize_cdr(event([], [Param(name="kp", value=value(8.0))]), conn.msgtype))
    assert parameter_changes(bag, DT) == [
        {"tick": 123, "time_s": round(123 * DT, 6), "node": "/fam_controller", "name": "kp", "value": 8.0}
    ]


# ---------------------------------------------------------------------------- a running controller


def _ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["ros2", *args], capture_output=True, text=True, timeout=120, env=dict(os.environ), check=False
    )


@pytest.mark.ros
def test_kp_set_on_a_running_controller_changes_its_loop(spawn: Callable[..., Any]) -> None:
    from test_control_nodes import Harness

    harness = Harness()
    try:
        node = "fam_anchor_controller"
        proc = spawn(
            sys.executable,
            "-m",
            "bore_control.anchor_node",
            "--ros-args",
            "-p",
            "module:=fam",
            "-p",
            "activation_wait:=5.0",
            name="anchor_node",
        )
        harness.ready("fam")
        forces = (240.0, 245.0, 247.0, 247.0)
        reference = AnchorController(ROBOT, GAINS, "fam", DT)
        act = SimpleNamespace(state=int(GaitState.ENGAGING), fam=1, fam_force=0.0)

        def tick(k: int) -> list[float]:
            harness.activation(k - 1, state=int(GaitState.ENGAGING), fam=1) if k >= 1 else None
            harness.handled(node)
            harness.anchor_state("fam", k, force=forces[k], pos=0.012)
            cmd = harness.command("fam", k)
            assert cmd is not None, proc.output()
            return list(cmd.motor_velocity)

        harness.activation(0, state=int(GaitState.ENGAGING), fam=1)
        assert tick(0) == [0.0, 0.0]  # tick 0: HOLD
        reference.update(_anchor_state(forces[0]), None)
        for k in (1, 2):
            assert tick(k) == pytest.approx(reference.update(_anchor_state(forces[k]), act)[1], abs=1e-12)

        result = _ros2("param", "set", f"/{node}", "kp", "8.0")
        assert result.returncode == 0 and result.stdout.strip() == "Set parameter successful", result
        assert proc.wait_for_output("in force from the next tick", 10.0), proc.output()
        old = AnchorController(ROBOT, GAINS, "fam", DT)  # the same run without the change
        for k in range(3):
            old.update(_anchor_state(forces[k]), act if k else None)
        # every PID of the law in use (the default paper profile: one per pad)
        for pid in (*reference.law.pad_pids, reference.law.pid):
            pid.kp = 8.0
            pid.parameters_changed()
        expected = reference.update(_anchor_state(forces[3]), act)[1]
        got = tick(3)
        assert got == pytest.approx(expected, abs=1e-12)
        assert got != pytest.approx(old.update(_anchor_state(forces[3]), act)[1], abs=1e-6)
        assert _ros2("param", "get", f"/{node}", "kp").stdout.strip() == "Double value is: 8.0"

        # refused with the file's rule (a cross check with the gait's entries), as ros2cli answers it
        refused = _ros2("param", "set", f"/{node}", "anchoring_force", "100.0")
        assert refused.returncode == 0, refused
        # (the last line: other graphs on the machine may add Fast DDS lines before it)
        answer = refused.stderr.strip().splitlines()[-1]
        assert answer.startswith("Setting parameter failed: "), refused
        assert "gait.anchoring_force = 100.0: must be at least gait.holding_force" in answer, refused
        assert _ros2("param", "get", f"/{node}", "anchoring_force").stdout.strip() == (
            f"Double value is: {GAINS.gait.anchoring_force}"
        )
        # start-up parameters are read-only
        ro = _ros2("param", "set", f"/{node}", "control_rate", "50.0")
        assert ro.returncode == 0 and "read-only" in ro.stderr, ro
        assert "Read only: true" in _ros2("param", "describe", f"/{node}", "control_rate").stdout
        assert "Read only" not in _ros2("param", "describe", f"/{node}", "kp").stdout
    finally:
        harness.close()
