"""Fuzz of the nodes' inputs (issue 16), on the pure cores each node hands its messages to, plus one
live controller: extreme and non-finite values, wrong array sizes and joint names, stale, repeated
and out-of-order ticks, strings of every kind. No core raises, nothing unsafe comes out (the
anchorage interlock, the speed limits, finite values), and every rejected input is counted.

Deterministic: hypothesis runs derandomized with a bounded number of examples.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from bore_common.faults import parse_faults
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_control.gait import MODULES, RUNNING_STATES, GaitInputs, GaitState, GaitStateMachine
from bore_control.module_controller import ActivationInbox, ActivationView, make_module_controller
from bore_control.tick_sync import TickSynchroniser
from bore_description.urdf import JOINT_NAMES
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROBOT = load_robot_params()
GAINS = load_gains()
DT = 1.0 / GAINS.control_rate
pytestmark = pytest.mark.unit

FUZZ = settings(
    max_examples=40, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
BIG_FLOAT = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False)
NAME = st.one_of(st.sampled_from(JOINT_NAMES), st.text(max_size=20))


@pytest.mark.mission
@FUZZ
@given(
    module=st.one_of(st.sampled_from(MODULES), st.text(max_size=8)),
    names=st.lists(NAME, max_size=4),
    values=st.lists(ANY_FLOAT, max_size=4),
)
def test_simulator_command_check_rejects_or_bounds_every_command(module, names, values) -> None:
    """What the simulator does with a /<module>/command: rejected (counted, hold applied) or finite
    and within each joint's speed limit; never an exception."""
    from bore_sim.world import MODULE_JOINTS, check_command, joint_speed_limits

    limits = joint_speed_limits(ROBOT)
    check = check_command(module, names, values, limits)
    if check.rejected:
        assert check.velocities is None and check.reason
        return
    assert module in MODULE_JOINTS and sorted(names) == sorted(MODULE_JOINTS[module])
    assert len(check.velocities) == len(MODULE_JOINTS[module])
    for joint, v in zip(MODULE_JOINTS[module], check.velocities, strict=True):
        assert math.isfinite(v) and abs(v) <= limits[joint] * (1 + 1e-12)
    assert all(math.isfinite(v) for v in values)


@FUZZ
@given(
    repeat=st.integers(0, 4),
    ops=st.lists(
        st.tuples(st.sampled_from(MODULES), st.integers(-2, 3), st.one_of(st.none(), BIG_FLOAT)),
        max_size=60,
    ),
)
def test_lockstep_barrier_under_any_arrival_order(repeat, ops) -> None:
    """Commands of any tick, duplicated, lost, late: each stepped tick gives every module either its
    hold command, a command it sent itself, or (at most ``repeat`` ticks in a row) its last one."""
    from bore_sim.lockstep_barrier import COMPLETE, LockstepBarrier

    hold = {m: (0.0,) for m in MODULES}
    b = LockstepBarrier(MODULES, hold, repeat)
    world_tick, sent = 0, {m: {(0.0,)} for m in MODULES}
    in_row = {m: 0 for m in MODULES}
    last = {m: None for m in MODULES}
    answered: dict[str, tuple | None] = {}

    repeated = 0  # missing commands the model replaced by the module's last one

    def step() -> None:
        nonlocal world_tick, repeated
        out = b.take()
        assert set(out) == set(MODULES)
        for m in MODULES:
            assert out[m] in sent[m]
            if answered.get(m) is not None:
                in_row[m], last[m] = 0, answered[m]
            elif last[m] is not None and in_row[m] < repeat:
                in_row[m] += 1
                repeated += 1
                assert out[m] == last[m]
            else:
                assert out[m] == hold[m]
        answered.clear()
        world_tick += 1

    for module, dtick, value in ops:
        ok, _back = b.accepts(module, world_tick + dtick - 1, world_tick)
        if ok:
            velocities = None if value is None else (value,)
            answered[module] = velocities
            if velocities is not None:
                sent[module].add(velocities)
            if b.answer(module, velocities)[0] == COMPLETE:
                step()
    b.time_out()
    step()
    assert b.repeated == repeated  # the barrier's count of repeated commands is the model's


@FUZZ
@given(
    ops=st.lists(
        st.tuples(st.sampled_from(("receive", "lost", "select", "timeout")), st.integers(-1, 40), BIG_FLOAT),
        max_size=80,
    )
)
def test_activation_inbox_never_answers_with_a_future_activation(ops) -> None:
    """Activations stale, repeated, out of order or lost: a state of tick k is answered with HOLD,
    SAFE_HOLD or an activation of tick <= k-1; never an exception."""
    safe = ActivationView(-1, int(GaitState.SAFE_HOLD), 0, 0, 1, 0, 1, False, False, 0.0)
    inbox = ActivationInbox(safe)
    for op, tick, stamp in ops:
        if op == "receive":
            inbox.receive(tick, stamp, SimpleNamespace(tick=tick))
        elif op == "lost":
            inbox.arrived_lost(tick)
        elif op == "timeout":
            inbox.wait_timed_out()
        else:
            inbox.must_wait(tick)
            act, _event = inbox.select(tick, stamp)
            assert act is None or act is safe or act.tick < tick


@FUZZ
@given(arrivals=st.lists(st.tuples(st.integers(0, 4), st.integers(0, 25)), max_size=80))
def test_tick_synchroniser_steps_each_tick_once_in_order(arrivals) -> None:
    """Module states in any order, repeated, stale: the gait steps strictly increasing ticks."""
    stepped: list[int] = []
    stamps = [-math.inf] * 5

    def apply(row):
        for i, m in enumerate(row):
            if m is not None:
                stamps[i] = max(stamps[i], m)

    sync = TickSynchroniser(stamps, apply, lambda tick, now, state: stepped.append(tick), stale_limit=0.05)
    for index, tick in arrivals:
        sync.arrive(index, tick, tick * DT, tick * DT)
    assert stepped == sorted(set(stepped))


def _state(module: str, values: list[float]):
    v = (values * 4)[:4] if values else [0.0] * 4
    if module in ("fam", "bam"):
        return SimpleNamespace(pad_position=[v[0], v[1]], normal_force=[v[2], v[3]])
    if module == "ehm":
        return SimpleNamespace(speed=v[0], motor_torque=v[1], cutting_torque=v[2], feed_force=v[3])
    return SimpleNamespace(position=v[0], velocity=v[1], actuator_force=v[2])


@pytest.mark.mission
@FUZZ
@given(
    module=st.sampled_from(MODULES),
    steps=st.lists(
        st.tuples(
            st.lists(ANY_FLOAT, min_size=1, max_size=4),
            st.sampled_from(list(GaitState)),
            st.integers(-1, 1),
            st.booleans(),
            st.floats(min_value=0.0, max_value=1e3),
        ),
        min_size=1,
        max_size=25,
    ),
)
def test_controllers_send_finite_commands_within_the_motor_speed(module, steps) -> None:
    """Any finite state (extreme values too), any valid activation: the command is finite and within
    the motor's speed; a non-finite state is recognised (the node drops it, counts it, holds)."""
    t = ROBOT.transmission
    top = {"fam": t.anchor_motor_max_speed, "bam": t.anchor_motor_max_speed, "ehm": t.drill_motor_max_speed}
    c = make_module_controller(module, ROBOT, GAINS, DT)
    for values, state, act, drill_on, feed in steps:
        msg = _state(module, values)
        if not c.state_finite(msg):
            assert any(not math.isfinite(v) for v in (values * 4)[:4])
            continue
        activation = ActivationView(0, int(state), 0, act, act, act, act, drill_on, drill_on, feed)
        joint, motor = c.update(msg, activation)
        limit = top.get(module, t.propulsion_motor_max_speed)
        assert all(math.isfinite(v) for v in joint + motor)
        assert all(abs(v) <= limit * (1 + 1e-9) for v in motor)


@FUZZ
@given(
    start=st.sampled_from(sorted(RUNNING_STATES)),
    forces=st.lists(
        st.tuples(BIG_FLOAT, BIG_FLOAT, BIG_FLOAT, BIG_FLOAT, BIG_FLOAT, BIG_FLOAT, BIG_FLOAT),
        min_size=1,
        max_size=40,
    ),
)
def test_gait_never_releases_the_only_engaged_anchor(start, forces) -> None:
    """Any sequence of finite inputs in any running state: with the anchorage interlock
    (``gait.interlock: anchorage``; the paper's table alone, ``none``, releases on the state
    alone) an anchor is released only while the other one has both pads at or above the holding
    force, and never both at once."""
    gait = GaitStateMachine(ROBOT, with_overrides(GAINS, gait__interlock="anchorage"))
    gait.restore(start, 0)
    gait.resume()
    holding = GAINS.gait.holding_force
    inputs = GaitInputs()
    for k, (f0, f1, b0, b1, dpm, bpm, drill) in enumerate(forces):
        now = k * DT
        inputs.fam_force[:] = [f0, f1]
        inputs.bam_force[:] = [b0, b1]
        inputs.dpm_position, inputs.bpm_position, inputs.drill_speed = dpm, bpm, drill
        inputs.stamps[:] = [now] * 5
        out = gait.step(inputs, now)
        assert not (out.fam < 0 and out.bam < 0)
        if out.fam < 0:
            assert min(b0, b1) >= holding
        if out.bam < 0:
            assert min(f0, f1) >= holding
        assert math.isfinite(out.feed_rate) and out.feed_rate >= 0.0


@FUZZ
@given(texts=st.lists(st.text(max_size=40), max_size=5))
def test_fault_strings_of_any_kind_are_parsed_or_named(texts) -> None:
    """Strings of every kind as --fault / the nodes' faults parameter: parsed, or named in a problem."""
    faults, problems = parse_faults(texts)
    assert len(faults) + len(problems) >= len([t for t in texts if t.strip()]) - len(problems)


@FUZZ
@given(
    state=st.integers(0, 255),
    fields=st.tuples(*[st.integers(-128, 127)] * 4),
    feed=ANY_FLOAT,
)
def test_activation_check_refuses_what_a_control_law_cannot_take(state, fields, feed) -> None:
    """An activation the controllers accept never makes a control law raise (the node drops and counts
    the others: ``dropped_activations`` in its /diagnostics)."""
    from bore_common.node_common import activation_problem

    dpm, fam, bpm, bam = fields
    msg = SimpleNamespace(state=state, dpm=dpm, fam=fam, bpm=bpm, bam=bam, feed_rate=feed)
    if activation_problem(msg):
        return
    view = ActivationView(0, state, 0, *fields, True, True, feed)
    for module in MODULES:
        c = make_module_controller(module, ROBOT, GAINS, DT)
        joint, motor = c.update(_state(module, [0.001, 0.0, 100.0, 100.0]), view)
        assert all(math.isfinite(v) for v in joint + motor)


@pytest.mark.ros
@settings(max_examples=1, derandomize=True, deadline=None, database=None, phases=[Phase.generate])
@given(
    generated_acts=st.lists(
        st.tuples(st.integers(0, 12), st.tuples(*[st.integers(-3, 3)] * 4), ANY_FLOAT), max_size=10
    ),
    generated_states=st.lists(st.tuples(st.integers(0, 8), ANY_FLOAT, ANY_FLOAT), max_size=10),
)
def test_live_controller_survives_generated_messages_and_counts_rejections(
    generated_acts, generated_states
) -> None:
    """A live anchor controller (in this process, over DDS) fed hypothesis-generated activations and
    states: it never raises, every command it sends is finite and within the motor's speed, and the
    counters on its /diagnostics equal the rejected messages it was sent."""
    import rclpy
    from bore_common.node_common import activation_problem
    from bore_common.qos import ACTIVATION_QOS, LATCHED_QOS, STATE_QOS
    from bore_control.anchor_node import AnchorControllerNode
    from bore_msgs.msg import Activation, AnchorState, VelocityCommand
    from conftest import ros_init
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    started_here = not rclpy.ok()
    if started_here:
        ros_init()
    # the generated messages, and one of each kind for sure: good and bad activations, NaN states
    acts = [(2, (1, 1, 0, 1), 1e-4), *generated_acts, (9, (1, 1, 0, 1), 1e-4), (2, (5, 1, 0, 1), 0.0)]
    states = [(0, 10.0, 0.01), *generated_states, (3, math.nan, 0.01), (5, 1e300, 0.02), (4, 1.0, 0.0)]
    node = AnchorControllerNode(
        parameter_overrides=[
            Parameter("module", value="fam"),
            Parameter("activation_wait", value=0.05),
            Parameter("first_activation_wait", value=0.05),
        ]
    )
    h = rclpy.create_node("fuzz_harness")
    commands: list[VelocityCommand] = []
    diags: list[DiagnosticArray] = []
    h.create_subscription(VelocityCommand, "/fam/command", commands.append, STATE_QOS)
    h.create_subscription(DiagnosticArray, "/diagnostics", diags.append, LATCHED_QOS)
    act_pub = h.create_publisher(Activation, "/gait/activation", ACTIVATION_QOS)
    state_pub = h.create_publisher(AnchorState, "/fam/state", STATE_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(h)

    def spin_until(cond, timeout: float = 10.0) -> bool:
        import time

        deadline = time.monotonic() + timeout
        while not cond() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.02)  # a callback that raises fails the test here
        return cond()

    try:
        assert spin_until(lambda: act_pub.get_subscription_count() and state_pub.get_subscription_count())
        bad_acts = 0
        for i, x in enumerate(acts):
            a = _act_ns(x)
            msg = Activation(tick=i, state=a.state, dpm=a.dpm, fam=a.fam, bpm=a.bpm, bam=a.bam)
            msg.feed_rate = a.feed_rate
            bad = bool(activation_problem(a))
            bad_acts += bad
            act_pub.publish(msg)
            assert spin_until(
                lambda n=bad_acts, t=(-1 if bad else i): (
                    node.dropped_activations == n and node.inbox.newest_tick >= t
                )
            )
        bad_states = stale = 0
        newest = -1
        for tick, force, pos in states:
            m = AnchorState(module="fam\x7f\u00e9\U0001f600", tick=tick)  # strings of any kind
            m.normal_force, m.pad_position = [force, 1.0], [pos, 0.0]
            finite = math.isfinite(force + pos)
            before = node.dropped_states + node.stale_states + node.commands_sent
            state_pub.publish(m)
            if not finite:
                bad_states += 1
            elif tick < newest and tick != 0:
                stale += 1
            else:
                newest = tick
            assert spin_until(
                lambda b=before: node.dropped_states + node.stale_states + node.commands_sent > b
            )
        counts = (node.dropped_activations, node.dropped_states, node.stale_states)
        assert counts == (bad_acts, bad_states, stale)
        want = {"dropped_states": bad_states, "stale_states": stale, "dropped_activations": bad_acts}
        want = {k: str(v) for k, v in want.items()}
        assert spin_until(lambda: diags and {kv.key: kv.value for kv in diags[-1].status[0].values} == want)
        top = ROBOT.transmission.anchor_motor_max_speed
        assert commands and all(
            all(math.isfinite(v) and abs(v) <= top * (1 + 1e-9) for v in c.motor_velocity) for c in commands
        )
    finally:
        ex.shutdown()
        node.destroy_node()
        h.destroy_node()
        if started_here:
            rclpy.try_shutdown()


def _act_ns(x):
    state, (dpm, fam, bpm, bam), feed = x
    return SimpleNamespace(state=state, dpm=dpm, fam=fam, bpm=bpm, bam=bam, feed_rate=feed)
