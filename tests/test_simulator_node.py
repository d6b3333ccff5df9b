"""Simulator node: lockstep determinism across processes, timeouts, bad-command handling."""

from __future__ import annotations

import math
import sys
import time

import pytest
import rclpy
from bore_common.qos import STATE_QOS  # noqa: E402
from bore_control.config import load_gains  # noqa: E402
from bore_msgs.msg import DrillState, SimStatus, VelocityCommand  # noqa: E402
from bore_sim.world import MODULE_JOINTS  # noqa: E402
from conftest import ros_init  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

pytestmark = pytest.mark.ros


@pytest.fixture
def ros():
    # Another test module of the same pytest process may hold the default context already.
    started_here = not rclpy.ok()
    if started_here:
        ros_init()
    yield
    if started_here:
        rclpy.try_shutdown()


def _record_joint_states(spawn, ticks: int, timeout: float = 120.0) -> list[tuple]:
    """/joint_states of a simulator process answered by the responder, from tick 0: the simulator
    waits for /sim/start, called once this recorder has discovered its /joint_states publisher."""
    from std_srvs.srv import Trigger

    node = rclpy.create_node("joint_recorder")
    stream: list[tuple] = []
    node.create_subscription(
        JointState,
        "/joint_states",
        lambda m: stream.append(
            (
                m.header.stamp.sec,
                m.header.stamp.nanosec,
                tuple(m.name),
                tuple(m.position),
                tuple(m.velocity),
                tuple(m.effort),
            )
        ),
        STATE_QOS,
    )
    start = node.create_client(Trigger, "/sim/start")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    sim = spawn(
        sys.executable,
        "-m",
        "bore_sim.simulator_node",
        "--ros-args",
        "-p",
        "max_sim_time:=1.0",
        "-p",
        "command_timeout:=5.0",
        "-p",
        "autostart:=false",
        name="simulator",
    )
    responder = spawn(sys.executable, "-m", "bore_tools.sim_bench", "responder", name="responder")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not (
        node.count_publishers("/joint_states") > 0 and start.service_is_ready()
    ):
        executor.spin_once(timeout_sec=0.1)
    future = start.call_async(Trigger.Request())
    while len(stream) < ticks and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert future.done() and future.result().success
    executor.shutdown()
    node.destroy_node()
    assert sim.wait(timeout=60) == 0, sim.output()
    responder.stop()
    return stream


def test_lockstep_determinism_across_processes(spawn, ros) -> None:
    runs = [_record_joint_states(spawn, round(load_gains().control_rate) + 1) for _ in range(2)]  # 1 s
    a, b = runs
    # Both recorders were matched before tick 0; compare what both got (same stamps).
    common = sorted({s[:2] for s in a} & {s[:2] for s in b})
    assert len(common) >= round(load_gains().control_rate) // 2
    da = {s[:2]: s for s in a}
    db = {s[:2]: s for s in b}
    assert [da[k] for k in common] == [db[k] for k in common]
    assert len(a[-1][3]) == 7


def test_timeout_and_bad_commands_in_process(ros) -> None:
    from bore_sim.simulator_node import SimulatorNode

    sim = SimulatorNode(
        parameter_overrides=[
            Parameter("wait_for_controllers", value=False),
            Parameter("command_timeout", value=0.3),
            Parameter("first_command_timeout", value=0.3),  # nobody ever answers tick 0
        ]
    )
    node = rclpy.create_node("commander")
    statuses: list[SimStatus] = []
    drill_ticks: list[int] = []
    node.create_subscription(SimStatus, "/sim/status", statuses.append, STATE_QOS)
    pubs = {m: node.create_publisher(VelocityCommand, f"/{m}/command", STATE_QOS) for m in MODULE_JOINTS}
    executor = SingleThreadedExecutor()
    executor.add_node(sim)
    executor.add_node(node)

    def answer(state: DrillState) -> None:
        drill_ticks.append(state.tick)
        if state.tick != 1:
            return  # tick 0: nobody answers -> timeout
        for m, names in MODULE_JOINTS.items():
            v = [0.0] * len(names)
            if m == "fam":
                v[0] = math.nan  # rejected
            if m == "dpm":
                v[0] = 10.0  # beyond the motor speed: clamped
            pubs[m].publish(
                VelocityCommand(tick=state.tick, module=m, joint_names=list(names), joint_velocity=v)
            )

    node.create_subscription(DrillState, "/ehm/state", answer, STATE_QOS)
    deadline = time.monotonic() + 30.0
    while (not statuses or statuses[-1].tick < 2) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    last = statuses[-1]
    assert last.tick >= 2
    assert last.command_timeouts == 1  # tick 0 only: tick 1 was answered by all five
    assert last.rejected_commands == 1 and last.clamped_commands == 1
    assert any(s.timed_out_modules for s in statuses)
    js = sim.world.joint_states()
    assert all(math.isfinite(q) for q in js.position)
    executor.shutdown()
    sim.world.close()
    sim.destroy_node()
    node.destroy_node()


def test_simulation_interfaces_step_pause_play_reset(ros) -> None:
    """StepSimulation of N ticks advances /clock by exactly N x dt; a paused simulator stays put and
    still answers; play, reset and the features (simulation_interfaces, in-process graph)."""
    from bore_common.node_common import make_executor
    from bore_sim.simulator_node import CLOCK_QOS, SimulatorNode
    from bore_tools.sim_bench import make_responder
    from rosgraph_msgs.msg import Clock
    from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
    from simulation_interfaces.srv import (
        GetSimulationState,
        GetSimulatorFeatures,
        ResetSimulation,
        SetSimulationState,
        StepSimulation,
    )

    sim = SimulatorNode(
        parameter_overrides=[Parameter("autostart", value=False), Parameter("command_timeout", value=5.0)]
    )
    responder = make_responder()
    node = rclpy.create_node("sim_client")
    clocks: list[int] = []
    node.create_subscription(
        Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), CLOCK_QOS
    )
    clients = {
        name: node.create_client(srv, f"/sim/{name}")
        for name, srv in (
            ("step_simulation", StepSimulation),
            ("get_simulation_state", GetSimulationState),
            ("set_simulation_state", SetSimulationState),
            ("reset_simulation", ResetSimulation),
            ("get_simulator_features", GetSimulatorFeatures),
        )
    }
    executor = make_executor()
    for n in (sim, responder, node):
        executor.add_node(n)
    dt_ns = round(1e9 / load_gains().control_rate)

    def spin_until(check, timeout: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if check():
                return True
            executor.spin_once(timeout_sec=0.02)
        return check()

    def call(name: str, request):
        future = clients[name].call_async(request)
        assert spin_until(future.done), name
        return future.result()

    def spin_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)

    try:
        assert spin_until(lambda: all(c.service_is_ready() for c in clients.values()))
        state = call("get_simulation_state", GetSimulationState.Request())
        assert state.state.state == SimulationState.STATE_STOPPED
        features = call("get_simulator_features", GetSimulatorFeatures.Request()).features.features
        for f in ("STEP_SIMULATION_SINGLE", "STEP_SIMULATION_MULTIPLE", "SIMULATION_STATE_PAUSE"):
            assert getattr(SimulatorFeatures, f) in features
        # Stopped -> paused: tick 0 is published once the responder is there, and nothing moves.
        paused = SetSimulationState.Request(state=SimulationState(state=SimulationState.STATE_PAUSED))
        assert call("set_simulation_state", paused).result.result == Result.OK
        assert spin_until(lambda: sim.started and 0 in clocks)
        spin_for(0.5)
        assert sim.world.tick == 0 and max(clocks) == 0
        got = call("get_simulation_state", GetSimulationState.Request()).state.state
        assert got == SimulationState.STATE_PAUSED
        for n in (7, 1, 12):
            before = sim.world.tick
            assert call("step_simulation", StepSimulation.Request(steps=n)).result.result == Result.OK
            assert sim.world.tick == before + n
            target = (before + n) * dt_ns
            assert spin_until(lambda t=target: max(clocks) == t, timeout=5.0), (clocks[-3:], target)
            spin_for(0.3)  # paused again: stays put
            assert sim.world.tick == before + n and max(clocks) == (before + n) * dt_ns
        assert sim.timeouts == 0
        # Playing: it runs; a step then fails (the simulation must be paused).
        playing = SetSimulationState.Request(state=SimulationState(state=SimulationState.STATE_PLAYING))
        assert call("set_simulation_state", playing).result.result == Result.OK
        assert spin_until(lambda: sim.world.tick >= 40)
        step = call("step_simulation", StepSimulation.Request(steps=3))
        assert step.result.result == Result.OPERATION_FAILED
        assert call("reset_simulation", ResetSimulation.Request()).result.result == Result.OK
        assert sim.world.tick <= 1  # reset to tick 0, then playing on
    finally:
        executor.shutdown()
        sim.world.close()
        for n in (sim, responder, node):
            n.destroy_node()


def test_services_without_controllers_and_under_a_gait(ros) -> None:
    """On a simulator without controllers a step answers at once and says why; a reset is refused
    while a gait publishes activations (its mission and the controllers' ticks would not go back);
    /sim/simulation_state (latched) follows pause and play."""
    from bore_common.node_common import SIMULATION_STATE_TOPIC, make_executor
    from bore_common.qos import ACTIVATION_QOS, LATCHED_QOS
    from bore_msgs.msg import Activation
    from bore_sim.simulator_node import SimulatorNode
    from bore_tools.sim_bench import make_responder
    from simulation_interfaces.msg import Result, SimulationState
    from simulation_interfaces.srv import ResetSimulation, SetSimulationState, StepSimulation
    from std_srvs.srv import Trigger

    sim = SimulatorNode(
        parameter_overrides=[Parameter("autostart", value=False), Parameter("command_timeout", value=5.0)]
    )
    node = rclpy.create_node("sim_client_alone")
    announced: list[int] = []
    node.create_subscription(
        SimulationState, SIMULATION_STATE_TOPIC, lambda m: announced.append(m.state), LATCHED_QOS
    )
    step = node.create_client(StepSimulation, "/sim/step_simulation")
    set_state = node.create_client(SetSimulationState, "/sim/set_simulation_state")
    reset = node.create_client(ResetSimulation, "/sim/reset_simulation")
    trigger_reset = node.create_client(Trigger, "/sim/reset")
    executor = make_executor()
    for n in (sim, node):
        executor.add_node(n)
    responder = None

    def spin_until(check, timeout: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not check():
            executor.spin_once(timeout_sec=0.02)
        return check()

    def call(client, request):
        assert spin_until(client.service_is_ready)
        future = client.call_async(request)
        assert spin_until(future.done), client.srv_name
        return future.result()

    def state(s: int) -> SetSimulationState.Request:
        return SetSimulationState.Request(state=SimulationState(state=s))

    try:
        # No controller: the step is refused at once (it would wait for commands that never come).
        alone = call(step, StepSimulation.Request(steps=100))
        assert alone.result.result == Result.OPERATION_FAILED
        assert "no controller is connected" in alone.result.error_message
        assert sim.world.tick == 0 and not sim.started
        # With the responder the graph is complete: pause, then steps go through.
        responder = make_responder()
        executor.add_node(responder)
        assert call(set_state, state(SimulationState.STATE_PAUSED)).result.result == Result.OK
        assert spin_until(lambda: sim.started)
        assert spin_until(lambda: announced and announced[-1] == SimulationState.STATE_PAUSED)
        assert call(step, StepSimulation.Request(steps=5)).result.result == Result.OK
        assert sim.world.tick == 5
        assert call(set_state, state(SimulationState.STATE_PLAYING)).result.result == Result.OK
        assert spin_until(lambda: announced[-1] == SimulationState.STATE_PLAYING)
        # A gait on the graph: every kind of reset is refused with the reason, nothing is reset.
        gait = node.create_publisher(Activation, "/gait/activation", ACTIVATION_QOS)
        assert spin_until(lambda: sim.count_publishers("/gait/activation") > 0)
        tick = sim.world.tick
        refused = call(reset, ResetSimulation.Request())
        assert refused.result.result == Result.OPERATION_FAILED
        assert "a gait is running on this graph" in refused.result.error_message
        assert not call(trigger_reset, Trigger.Request()).success
        stop = call(set_state, state(SimulationState.STATE_STOPPED))
        assert (
            stop.result.result == Result.OPERATION_FAILED and "a gait is running" in stop.result.error_message
        )
        assert sim.world.tick >= tick
        node.destroy_publisher(gait)
        assert spin_until(lambda: sim.count_publishers("/gait/activation") == 0)
        assert call(reset, ResetSimulation.Request()).result.result == Result.OK
        assert sim.world.tick <= 1
    finally:
        executor.shutdown()
        sim.world.close()
        for n in (sim, node, responder):
            if n is not None:
                n.destroy_node()


def test_a_jam_stops_the_stepping_and_names_the_contact(ros) -> None:
    """``stop_on_jam`` (bringup --steer): a hull pressed on the wall harder than the PMs can drag it
    ends the stepping at that tick with the in-process loop's reason in /sim/status.stopped_reason; the
    node stays up (bringup reads the reason and stops the mission, exit 6)."""
    from bore_sim.mission.steer import jam_reason
    from bore_sim.simulator_node import SimulatorNode

    sim = SimulatorNode(
        parameter_overrides=[
            Parameter("wait_for_controllers", value=False),
            Parameter("command_timeout", value=0.05),
            Parameter("first_command_timeout", value=0.05),  # nobody answers: a tick per timeout
            Parameter("stop_on_jam", value=True),
        ]
    )
    # the world reports a hull contact from tick 3 on (the contact law is the world's tests')
    sim.world.hull_contacts = lambda: {"fam_link": 2.0e4} if sim.world.tick >= 3 else {}
    node = rclpy.create_node("jam_watcher")
    statuses: list[SimStatus] = []
    node.create_subscription(SimStatus, "/sim/status", statuses.append, STATE_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(sim)
    executor.add_node(node)
    deadline = time.monotonic() + 60.0
    while not (statuses and statuses[-1].stopped_reason) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert statuses and statuses[-1].stopped_reason, "no stop"
    stop = statuses[-1]
    assert stop.tick == 3 and not any(s.stopped_reason for s in statuses[:-1])
    assert stop.stopped_reason == jam_reason(
        sim.world, sim.world.robot, sim.world.plant.soil.body_friction_coefficient
    )
    assert stop.stopped_reason.startswith("jam: fam_link hull on the bore wall with 20000 N")
    for _ in range(20):  # a timeout would have stepped by now: nothing is waited for any more
        executor.spin_once(timeout_sec=0.05)
    assert sim.world.tick == 3 and statuses[-1].tick == 3 and not sim.done.done()
    executor.shutdown()
    sim.world.close()
    sim.destroy_node()
    node.destroy_node()
