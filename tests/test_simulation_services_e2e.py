"""The simulation_interfaces services on a running graph (bringup, every node its own process).

The quick 1-cycle mission (bringup_missions.QUICK_CYCLE) is paused while drilling, left paused for
longer than the gait's wall-time input watchdog, stepped, refused a reset, and played on to DONE.
The pause holds the whole graph: no tick is made, the gait stays in its state (its watchdog does not
fire), and the step advances the graph by exactly N ticks with the controllers in the loop. Lockstep
makes the run the same computation as an undisturbed one: its summary equals the in-process loop's."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest
import rclpy  # noqa: E402
from bore_bringup.summary import comparable  # noqa: E402
from bore_common.qos import CLOCK_QOS, LATCHED_QOS, STATE_QOS  # noqa: E402
from bore_common.timeouts import INPUT_WALL_TIMEOUT  # noqa: E402
from bore_msgs.msg import GaitStatus, VelocityCommand  # noqa: E402
from bringup_missions import QUICK_CYCLE  # noqa: E402
from conftest import ros_init  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from simulation_interfaces.msg import Result, SimulationState  # noqa: E402
from simulation_interfaces.srv import ResetSimulation, SetSimulationState, StepSimulation  # noqa: E402

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]

STEPS = 50


@pytest.fixture
def ros():
    started_here = not rclpy.ok()
    if started_here:
        ros_init()
    yield
    if started_here:
        rclpy.try_shutdown()


def test_pause_step_play_and_reset_on_a_graph(
    ros, spawn, tmp_path: Path, inprocess_quick_summary: dict
) -> None:
    import json

    from rclpy.executors import SingleThreadedExecutor

    out = tmp_path / "run"
    bringup = spawn(
        sys.executable, "-m", "bore_bringup.bringup", "--out", str(out), *QUICK_CYCLE,
        "--no-plots", "--no-video", "--quiet", "--max-wall-time", "1500", name="bringup",
    )  # fmt: skip
    node = rclpy.create_node("services_client")
    status: list[GaitStatus] = []
    clock: list[int] = []
    dpm_ticks: list[int] = []
    node.create_subscription(GaitStatus, "/gait/status", status.append, LATCHED_QOS)
    node.create_subscription(
        Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec), CLOCK_QOS
    )
    node.create_subscription(VelocityCommand, "/dpm/command", lambda m: dpm_ticks.append(m.tick), STATE_QOS)
    set_state = node.create_client(SetSimulationState, "/sim/set_simulation_state")
    step = node.create_client(StepSimulation, "/sim/step_simulation")
    reset = node.create_client(ResetSimulation, "/sim/reset_simulation")
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin_until(check, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not check():
            assert bringup.proc.poll() is None, bringup.output()
            executor.spin_once(timeout_sec=0.05)
        return check()

    def call(client, request, timeout: float = 60.0):
        assert spin_until(client.service_is_ready, 120.0), client.srv_name
        future = client.call_async(request)
        assert spin_until(future.done, timeout), client.srv_name
        return future.result()

    def state(s: int) -> SetSimulationState.Request:
        return SetSimulationState.Request(state=SimulationState(state=s))

    try:
        assert spin_until(lambda: bool(status) and status[-1].state_name == "DRILLING", 900.0), (
            bringup.output()
        )
        assert call(set_state, state(SimulationState.STATE_PAUSED)).result.result == Result.OK
        # The pause holds between two ticks: the last clock is that of the tick whose commands are in.
        assert spin_until(
            lambda: bool(dpm_ticks) and bool(clock) and max(dpm_ticks) * 10**7 == max(clock), 30.0
        )
        held_clock, held_tick, held_state = max(clock), max(dpm_ticks), status[-1].state_name
        # Longer than the gait's wall-time input watchdog (the silence it would take for a lost simulator).
        end = time.monotonic() + INPUT_WALL_TIMEOUT + 1.5
        spin_until(lambda: time.monotonic() > end, INPUT_WALL_TIMEOUT + 5.0)
        assert max(clock) == held_clock and max(dpm_ticks) == held_tick
        assert status[-1].state_name == held_state == "DRILLING", status[-1].reason

        stepped = call(step, StepSimulation.Request(steps=STEPS))
        assert stepped.result.result == Result.OK, stepped.result.error_message
        assert spin_until(lambda: max(dpm_ticks) == held_tick + STEPS, 30.0)
        assert max(clock) == held_clock + STEPS * 10**7  # exactly N ticks of 10 ms
        # The controllers answered every stepped tick.
        assert set(range(held_tick, held_tick + STEPS + 1)) <= set(dpm_ticks)
        assert status[-1].state_name != "SAFE_HOLD", status[-1].reason

        refused = call(reset, ResetSimulation.Request())
        assert refused.result.result == Result.OPERATION_FAILED
        assert "a gait is running on this graph" in refused.result.error_message
        assert max(clock) == held_clock + STEPS * 10**7  # nothing was reset

        assert call(set_state, state(SimulationState.STATE_PLAYING)).result.result == Result.OK
        assert spin_until(lambda: bringup.proc.poll() is not None or status[-1].state_name == "DONE", 900.0)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert bringup.wait(timeout=300) == 0, bringup.output()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reached_done"] and summary["cycles_completed"] == 1
    assert comparable(summary) == comparable(inprocess_quick_summary)
