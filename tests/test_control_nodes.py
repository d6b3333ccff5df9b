"""The control nodes, each in its own process: lockstep answers, activation, services, bad parameters."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
import rclpy
from bore_common.qos import LATCHED_QOS, STATE_QOS  # noqa: E402
from bore_control.config import load_gains, load_robot_params  # noqa: E402
from bore_msgs.msg import Activation, AnchorState, DrillState, GaitStatus, PropulsionState, VelocityCommand  # noqa: E402
from conftest import ros_init  # noqa: E402
from rcl_interfaces.srv import GetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
GAINS = load_gains()
TX = ROBOT.transmission
DEADLINE = 20.0


def until(cond: Callable[[], Any], timeout: float = DEADLINE) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = cond()
        if value:
            return value
        time.sleep(0.02)
    return cond()


class Harness:
    """A test-side node in a background executor: publishes states and activations, records replies."""

    def __init__(self) -> None:
        if not rclpy.ok():
            ros_init()
        self.node = rclpy.create_node(f"test_harness_{id(self)}")
        self.commands: dict[str, list[VelocityCommand]] = {m: [] for m in ("ehm", "dpm", "fam", "bpm", "bam")}
        self.activations: list[Activation] = []
        self.statuses: list[GaitStatus] = []
        self.param_clients: dict[str, Any] = {}
        self.pubs: dict[str, Any] = {}
        for module, kind in (
            ("ehm", DrillState),
            ("dpm", PropulsionState),
            ("fam", AnchorState),
            ("bpm", PropulsionState),
            ("bam", AnchorState),
        ):
            self.pubs[module] = self.node.create_publisher(kind, f"/{module}/state", STATE_QOS)
            self.node.create_subscription(
                VelocityCommand,
                f"/{module}/command",
                lambda m, mod=module: self.commands[mod].append(m),
                STATE_QOS,
            )
        self.act_pub = self.node.create_publisher(Activation, "/gait/activation", LATCHED_QOS)
        self.node.create_subscription(Activation, "/gait/activation", self.activations.append, LATCHED_QOS)
        self.node.create_subscription(GaitStatus, "/gait/status", self.statuses.append, LATCHED_QOS)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.thread.join(timeout=5)

    def wait_subscribed(self, topic_pub: Any, timeout: float = DEADLINE) -> None:
        assert until(lambda: topic_pub.get_subscription_count() > 0, timeout), "node never subscribed"

    def wait_publisher(self, topic: str, timeout: float = DEADLINE) -> None:
        assert until(lambda: self.node.count_publishers(topic) > 0, timeout), f"nobody publishes {topic}"

    def ready(self, module: str) -> None:
        """The controller of ``module`` is matched both ways: state and activation in, command out."""
        self.wait_subscribed(self.pubs[module])
        self.wait_subscribed(self.act_pub)
        self.wait_publisher(f"/{module}/command")

    @staticmethod
    def stamp(msg: Any, tick: int) -> Any:
        t = tick * 0.01
        msg.header.stamp.sec = int(t)
        msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
        msg.tick = tick
        return msg

    def anchor_state(self, module: str, tick: int, force: float = 0.0, pos: float = 0.0) -> None:
        m = self.stamp(AnchorState(), tick)
        m.module = module
        m.normal_force = [force, force]
        m.pad_position = [pos, pos]
        self.pubs[module].publish(m)

    def prop_state(self, module: str, tick: int, pos: float) -> None:
        m = self.stamp(PropulsionState(), tick)
        m.module = module
        m.position = pos
        self.pubs[module].publish(m)

    def drill_state(self, tick: int, speed: float) -> None:
        m = self.stamp(DrillState(), tick)
        m.speed = speed
        self.pubs["ehm"].publish(m)

    def activation(self, tick: int, state: int = Activation.STATE_DRILLING, **fields: Any) -> None:
        m = self.stamp(Activation(), tick)
        m.state = state
        for k, v in fields.items():
            setattr(m, k, v)
        self.act_pub.publish(m)

    def command(self, module: str, tick: int, timeout: float = DEADLINE) -> VelocityCommand | None:
        def find() -> VelocityCommand | None:
            for c in self.commands[module]:
                if c.tick == tick:
                    return c
            return None

        return until(find, timeout)

    def handled(self, node: str) -> None:
        """Round trip a parameter request to ``node``: once it is answered, the node has handled what
        this harness published before it. The project's executor dispatches ready timers and
        subscriptions before it takes a request, so a negative check made after this has given the
        node its chance, however loaded the machine is."""
        client = self.param_clients.get(node)
        if client is None:  # kept: the next round trip need not discover the service again
            client = self.param_clients[node] = self.node.create_client(
                GetParameters, f"/{node}/get_parameters"
            )
        assert client.wait_for_service(timeout_sec=DEADLINE), f"/{node}/get_parameters"
        future = client.call_async(GetParameters.Request(names=[]))
        assert until(future.done), f"/{node}/get_parameters: no answer"

    def call(self, name: str) -> Trigger.Response:
        client = self.node.create_client(Trigger, name)
        assert client.wait_for_service(timeout_sec=DEADLINE)
        future = client.call_async(Trigger.Request())
        assert until(future.done)
        return future.result()


@pytest.fixture
def harness() -> Any:
    h = Harness()
    yield h
    h.close()


def start(spawn: Callable[..., Any], module: str, *params: str) -> Any:
    args = [sys.executable, "-m", f"bore_control.{module}", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return spawn(*args, name=module)


@pytest.mark.ros
def test_anchor_controller_lockstep(spawn: Callable[..., Any], harness: Harness) -> None:
    # activation_wait is long against the round trips of the test under load, short against DEADLINE
    proc = start(spawn, "anchor_node", "module:=fam", "activation_wait:=2.0", "lost_activation_wait:=2.0")
    harness.ready("fam")
    harness.activation(0, fam=1)
    harness.handled("fam_anchor_controller")  # activation 0 is in before state 0
    harness.anchor_state("fam", 0, force=0.0, pos=0.0)
    cmd = harness.command("fam", 0)
    assert cmd is not None, proc.output()
    assert list(cmd.joint_names) == ["fam_pad_right_joint", "fam_pad_left_joint"]
    assert cmd.module == "fam"
    # tick 0 has no activation of tick <= -1: HOLD, even though activation 0 is already in
    assert list(cmd.joint_velocity) == [0.0, 0.0]
    harness.anchor_state("fam", 1, force=0.0, pos=0.0)
    cmd = harness.command("fam", 1)  # tick 1 uses activation 0
    assert cmd is not None, proc.output()
    # not in contact: the force error drives the pads out at the motor's speed
    assert list(cmd.motor_velocity) == pytest.approx([TX.anchor_motor_max_speed] * 2)
    assert list(cmd.joint_velocity) == pytest.approx([TX.anchor_motor_max_speed * TX.anchor_ratio] * 2)

    # tick 2 needs the activation of tick >= 1: the state waits for it. At 12 mm the two activations
    # differ in sign: 0 (engage, no contact) drives out, 1 (release to the 10 mm retract target) in.
    harness.anchor_state("fam", 2, force=0.0, pos=0.012)
    harness.handled("fam_anchor_controller")  # state 2 is in: a node that did not wait has answered
    assert harness.command("fam", 2, timeout=0.0) is None
    harness.activation(1, state=Activation.STATE_ELONGATING_BPM, fam=-1)
    cmd = harness.command("fam", 2)
    assert cmd is not None and cmd.joint_velocity[0] < 0.0  # activation 1, which state 2 waited for

    # with no activation of tick >= 2 the node answers tick 3 after activation_wait: the gait is lost,
    # and the anchor acts on SAFE_HOLD (engage), not on the last activation (release: retract to 10 mm)
    harness.anchor_state("fam", 3, pos=0.012)
    cmd = harness.command("fam", 3, timeout=5.0)
    assert cmd is not None and cmd.joint_velocity[0] > 0.0  # engaging: out toward the wall
    # the node logs the timed-out wait before it answers: the answer came after activation_wait
    assert "no activation of tick >= 2" in proc.output(), proc.output()
    assert proc.wait_for_output("acting on SAFE_HOLD", 5.0)
    # the gait is taken as lost: the next tick waits only lost_activation_wait (the world runs on
    # slowly while the gait restarts), then is answered on SAFE_HOLD, without a counted timeout
    harness.anchor_state("fam", 4, pos=0.012)
    harness.handled("fam_anchor_controller")
    assert harness.command("fam", 4, timeout=0.0) is None
    cmd = harness.command("fam", 4)
    assert cmd is not None and cmd.joint_velocity[0] > 0.0
    # the gait is back: its activation releases the waiting state at once
    harness.anchor_state("fam", 5, pos=0.012)
    harness.handled("fam_anchor_controller")
    assert harness.command("fam", 5, timeout=0.0) is None
    harness.activation(4, state=Activation.STATE_ELONGATING_BPM, fam=-1)
    cmd = harness.command("fam", 5, timeout=1.5)
    assert cmd is not None and cmd.joint_velocity[0] < 0.0  # activation 4 (release), not SAFE_HOLD
    assert proc.wait_for_output("gait back", 5.0)


@pytest.mark.ros
def test_anchor_controller_drops_nan_state(spawn: Callable[..., Any], harness: Harness) -> None:
    proc = start(spawn, "anchor_node", "module:=bam")
    harness.ready("bam")
    harness.activation(0, bam=1)
    harness.anchor_state("bam", 0, force=float("nan"))
    cmd = harness.command("bam", 0)
    assert cmd is not None and list(cmd.joint_velocity) == [0.0, 0.0]
    assert proc.wait_for_output("NaN or inf", 5.0)


@pytest.mark.ros
def test_propulsion_controller_feed_rate_and_interlock(spawn: Callable[..., Any], harness: Harness) -> None:
    start(spawn, "propulsion_node", "module:=dpm")
    harness.ready("dpm")
    feed = 1.0e-4
    harness.activation(0, dpm=1, propulsion_enabled=True, feed_rate=feed)
    harness.handled("dpm_propulsion_controller")
    harness.prop_state("dpm", 0, 0.001)
    cmd = harness.command("dpm", 0)
    assert cmd is not None and list(cmd.joint_names) == ["dpm_joint"]
    assert cmd.joint_velocity[0] == 0.0  # tick 0: HOLD (no activation of tick <= -1)
    harness.prop_state("dpm", 1, 0.001)
    cmd = harness.command("dpm", 1)  # activation 0
    assert cmd is not None and cmd.joint_velocity[0] == pytest.approx(feed, rel=1e-9)
    harness.activation(1, state=Activation.STATE_ELONGATING_BPM, dpm=-1, propulsion_enabled=False)
    harness.prop_state("dpm", 2, 0.019)
    cmd = harness.command("dpm", 2)  # waits for activation 1
    assert cmd is not None and cmd.joint_velocity[0] == 0.0  # interlock: hold
    # ELONGATING_BPM: the DPM contracts at most at feed_rate, the speed the gait measures on the BPM
    # (x_DPM + x_BPM held); with the BPM at its top speed, the DPM's top speed
    top = TX.propulsion_motor_max_speed * TX.propulsion_ratio
    harness.activation(
        2, state=Activation.STATE_ELONGATING_BPM, dpm=-1, propulsion_enabled=True, feed_rate=top
    )
    harness.prop_state("dpm", 3, 0.019)
    cmd = harness.command("dpm", 3)
    assert cmd is not None
    assert cmd.joint_velocity[0] == pytest.approx(-top)
    harness.activation(
        3, state=Activation.STATE_ELONGATING_BPM, dpm=-1, propulsion_enabled=True, feed_rate=0.0
    )
    harness.prop_state("dpm", 4, 0.019)
    cmd = harness.command("dpm", 4)
    assert cmd is not None and cmd.joint_velocity[0] == 0.0  # the BPM stands: so does the DPM


@pytest.mark.ros
def test_drill_controller_spins_up(spawn: Callable[..., Any], harness: Harness) -> None:
    start(spawn, "drill_node")
    harness.ready("ehm")
    harness.activation(0, drill_on=True)
    harness.handled("drill_controller")
    harness.drill_state(0, 0.0)
    cmd = harness.command("ehm", 0)
    assert cmd is not None and list(cmd.joint_names) == ["drill_joint"]
    assert cmd.joint_velocity[0] == 0.0  # tick 0: HOLD
    harness.drill_state(1, 0.0)
    cmd = harness.command("ehm", 1)  # activation 0: drill on
    assert cmd is not None
    assert 0.0 < cmd.joint_velocity[0] < ROBOT.drilling.drilling_speed  # through the 0.2 s command lag


@pytest.mark.ros
def test_gait_node_steps_on_complete_ticks(spawn: Callable[..., Any], harness: Harness) -> None:
    # The improved profile's anchor dwell, so tick 0 is still ENGAGING (the paper's gait has none).
    dwell_s = 0.2
    proc = start(spawn, "gait_node", "autostart:=true", "cycles:=2", f"anchor_dwell:={dwell_s}")
    for pub in harness.pubs.values():
        harness.wait_subscribed(pub)
    harness.wait_publisher("/gait/activation")
    f = GAINS.gait.anchoring_force
    thr = GAINS.gait.pm_safety_threshold

    def tick(k: int, modules: tuple[str, ...] = ("ehm", "dpm", "fam", "bpm", "bam")) -> None:
        for m in modules:
            if m == "ehm":
                harness.drill_state(k, ROBOT.drilling.drilling_speed)
            elif m in ("fam", "bam"):
                harness.anchor_state(m, k, force=f, pos=0.016)
            else:
                harness.prop_state(m, k, ROBOT.dpm.stroke_min + thr)

    tick(0, ("ehm", "dpm", "fam", "bpm"))
    harness.handled("gait_state_machine")
    assert not [a for a in harness.activations if a.tick == 0], "stepped before all five states"
    tick(0, ("bam",))
    assert until(lambda: [a for a in harness.activations if a.tick == 0]), proc.output()
    act0 = next(a for a in harness.activations if a.tick == 0)
    assert act0.state == Activation.STATE_ENGAGING and (act0.fam, act0.bam, act0.dpm, act0.bpm) == (
        1,
        1,
        0,
        0,
    )
    dwell = round(dwell_s * GAINS.control_rate)
    for k in range(1, dwell + 3):
        tick(k)
    last = dwell + 2
    assert until(lambda: [a for a in harness.activations if a.tick == last]), proc.output()
    act = harness.activations[-1]
    assert act.state == Activation.STATE_DRILLING
    assert (act.dpm, act.fam, act.bpm, act.bam, act.drill_on) == (1, 1, 0, 1, True)
    assert act.feed_rate == pytest.approx(GAINS.gait.mission_feed_rate)
    assert until(lambda: any(s.state_name == "DRILLING" for s in harness.statuses))
    assert harness.statuses[-1].cycles_target == 2

    resp = harness.call("/gait/pause")
    assert resp.success
    assert until(lambda: harness.activations[-1].state == Activation.STATE_SAFE_HOLD)
    tick(last + 1)
    assert until(lambda: harness.activations[-1].tick == last + 1)
    assert harness.activations[-1].state == Activation.STATE_SAFE_HOLD
    assert not harness.call("/gait/start").success
    assert harness.call("/gait/resume").success
    tick(last + 2)
    assert until(lambda: harness.activations[-1].tick == last + 2)
    assert harness.activations[-1].state == Activation.STATE_DRILLING

    # a NaN state is dropped and counted
    harness.anchor_state("fam", last + 3, force=float("nan"))
    tick(last + 3, ("ehm", "dpm", "bpm", "bam"))
    assert until(lambda: harness.activations[-1].tick == last + 3)
    assert proc.wait_for_output("NaN or inf", 5.0)


@pytest.mark.parametrize(
    ("module", "params", "expect"),
    [
        ("anchor_node", ["module:=xyz"], ["module", "xyz", "fam", "bam"]),
        ("anchor_node", ["module:=fam", "kp:=-1.0"], ["kp", "-1.0", "[0, 1e+06]"]),
        ("propulsion_node", ["module:=bpm", "ki:=abc"], ["ki", "abc"]),
        ("drill_node", ["reference_filter_tau:=-0.2"], ["reference_filter_tau", "-0.2"]),
        ("drill_node", ["command_filter_tau:=11.0"], ["command_filter_tau", "11.0", "[0, 10]"]),
        ("gait_node", ["cycles:=0"], ["cycles", "0", "[1, 1000]"]),
        ("gait_node", ["anchoring_force:=10.0"], ["release_force"]),
    ],
)
@pytest.mark.ros
def test_bad_parameters_exit_nonzero(
    spawn: Callable[..., Any], module: str, params: list[str], expect: list[str]
) -> None:
    proc = start(spawn, module, *params)
    rc = proc.wait(timeout=DEADLINE)
    out = proc.output()
    assert rc != 0, out
    for text in expect:
        assert text in out, out
