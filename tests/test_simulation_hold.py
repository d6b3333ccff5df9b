"""The gait's wall-time input watchdog holds while the simulator says it is paused
(/sim/simulation_state, latched), and watches again once it plays or its publisher is gone."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest
import rclpy  # noqa: E402, F401  (pinned: a missing rclpy is an error)
from bore_common.node_common import SIMULATION_STATE_TOPIC  # noqa: E402
from bore_common.qos import LATCHED_QOS  # noqa: E402
from simulation_interfaces.msg import SimulationState  # noqa: E402
from test_control_nodes import Harness, start, until  # noqa: E402

pytestmark = pytest.mark.ros


@pytest.fixture
def harness() -> Any:
    h = Harness()
    yield h
    h.close()


def _ticks(harness: Harness, proc: Any, ticks: range) -> None:
    for k in ticks:
        harness.drill_state(k, 0.0)
        harness.prop_state("dpm", k, 0.0)
        harness.prop_state("bpm", k, 0.0)
        harness.anchor_state("fam", k, force=250.0)
        harness.anchor_state("bam", k, force=250.0)
        assert until(lambda t=k: [a for a in harness.activations if a.tick == t]), proc.output()


def test_gait_watchdog_holds_while_paused(spawn: Callable[..., Any], harness: Harness) -> None:
    proc = start(spawn, "gait_node", "autostart:=true", "input_wall_timeout:=0.5")
    sim_state = harness.node.create_publisher(SimulationState, SIMULATION_STATE_TOPIC, LATCHED_QOS)
    for m in ("ehm", "dpm", "fam", "bpm", "bam"):
        harness.wait_subscribed(harness.pubs[m])
    harness.wait_subscribed(sim_state)
    assert until(lambda: harness.statuses and harness.statuses[-1].running), proc.output()
    _ticks(harness, proc, range(0, 3))
    running = harness.statuses[-1].state_name
    sim_state.publish(SimulationState(state=SimulationState.STATE_PAUSED))
    # Paused: no state for 4 x input_wall_timeout (its watchdog looks every 0.25 s). The round trip
    # to the node's own services after the wait makes sure its timers had their turns meanwhile.
    time.sleep(2.0)
    harness.handled("gait_state_machine")
    assert harness.statuses[-1].state_name == running != "SAFE_HOLD", harness.statuses[-1].reason
    # Playing again: the steps go on; then a silence is a lost simulator again.
    sim_state.publish(SimulationState(state=SimulationState.STATE_PLAYING))
    _ticks(harness, proc, range(3, 5))
    assert harness.statuses[-1].state_name != "SAFE_HOLD"
    assert until(lambda: harness.statuses[-1].state_name == "SAFE_HOLD", 10.0), proc.output()
    assert "no module state" in harness.statuses[-1].reason
