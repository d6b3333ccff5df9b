"""Fault injection core (bore_common.faults), the gait's restore, and the nodes' watchdogs and
injected faults, each node as its own process against a test harness (issue 7, parts 1 and 3)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import pytest
from bore_common.faults import (
    CommandFaults,
    DelayLine,
    FaultError,
    LinkFaults,
    SensorFreeze,
    parse_fault,
    parse_faults,
    unit_hash,
)
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_control.gait import GaitInputs, GaitState, GaitStateMachine
from bore_msgs.msg import Activation, AnchorState, GaitStatus
from test_control_nodes import Harness, start, until

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
GAINS = load_gains()
TX = ROBOT.transmission


# --------------------------------------------------------------------------- grammar


def test_parse_kill_at_time_and_in_a_phase() -> None:
    f = parse_fault("kill:bam_controller@12.5")
    assert (f.kind, f.target, f.start, f.phase) == ("kill", "bam_controller", 12.5, "")
    f = parse_fault("kill:fam_controller@CONTRACTING_BPM/1+0.5")
    assert (f.phase, f.phase_cycle, f.start) == ("CONTRACTING_BPM", 1, 0.5)
    f = parse_fault("kill:gait_state_machine@DRILLING")
    assert (f.phase, f.phase_cycle, f.start) == ("DRILLING", -1, 0.0)


def test_parse_link_and_source_faults() -> None:
    f = parse_fault("drop:/fam/command=0.1")
    assert (f.kind, f.target, f.amount, f.start, f.end) == ("drop", "/fam/command", 0.1, 0.0, math.inf)
    f = parse_fault("delay:/gait/activation=0.05@10-20")
    assert (f.amount, f.start, f.end) == (0.05, 10.0, 20.0)
    assert f.active(10.0) and f.active(19.99) and not f.active(20.0) and not f.active(9.9)
    f = parse_fault("nan:/dpm/command@3-")
    assert (f.kind, f.start, f.end) == ("nan", 3.0, math.inf)
    assert parse_fault("freeze:/bam/state@1-2").kind == "freeze"


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("explode:/fam/command", "unknown kind 'explode'"),
        ("drop:/fam/state=0.1", "drop acts on"),
        ("drop:/fam/command=1.5", "not in [0, 1]"),
        ("drop:/fam/command", "not in [0, 1]"),
        ("delay:/bam/command=0", "not in (0, 10]"),
        ("nan:/fam/state", "nan acts on"),
        ("freeze:/fam/command", "freeze acts on"),
        ("nan:/fam/command=3", "takes no value"),
        ("nan:/fam/command@5-2", "ends before it starts"),
        ("nan:/fam/command@soon", "window 'soon'"),
        ("kill:fam_controller", "kill needs NODE@WHEN"),
        ("kill:fam_controller@DIGGING", "neither a sim time"),
    ],
)
def test_bad_fault_strings_are_named_with_the_grammar(text: str, why: str) -> None:
    with pytest.raises(FaultError) as err:
        parse_fault(text)
    assert repr(text) in str(err.value) and why in str(err.value) and "expected kill:NODE@T" in str(err.value)
    faults, problems = parse_faults([text, "drop:/fam/command=0.1"])
    assert len(faults) == 1 and len(problems) == 1


# --------------------------------------------------------------------------- decisions


def test_drops_are_repeatable_and_of_the_asked_fraction() -> None:
    f = [parse_fault("drop:/bpm/command=0.1")]
    a, b = LinkFaults(f, "/bpm/command", 0.01, seed=3), LinkFaults(f, "/bpm/command", 0.01, seed=3)
    da = [a.drop(k, k * 0.01) for k in range(20000)]
    db = [b.drop(k, k * 0.01) for k in range(20000)]
    assert da == db
    assert a.dropped == sum(da)
    assert 0.09 < sum(da) / len(da) < 0.11
    other_seed = LinkFaults(f, "/bpm/command", 0.01, seed=4)
    assert [other_seed.drop(k, k * 0.01) for k in range(20000)] != da
    # another topic is not touched by this fault
    assert not any(LinkFaults(f, "/fam/command", 0.01).drop(k, k * 0.01) for k in range(1000))
    assert all(0.0 <= unit_hash(1, "/x", k) < 1.0 for k in range(1000))


def test_drop_window_and_delay_ticks() -> None:
    f = [parse_fault("drop:/fam/command=1.0@1-2"), parse_fault("delay:/fam/command=0.05@3-")]
    link = LinkFaults(f, "/fam/command", 0.01)
    assert not link.drop(50, 0.5) and link.drop(150, 1.5) and not link.drop(250, 2.5)
    assert link.delay_ticks(2.0) == 0 and link.delay_ticks(3.5) == 5


def test_delay_line_hands_out_the_newest_old_enough() -> None:
    line = DelayLine(5)
    for k in range(10):
        line.push(k, f"c{k}")
    assert line.newest_at_most(9 - 5) == "c4"
    assert line.newest_at_most(2) is None  # older than the history kept (5 + 2 items)
    line.push(7, "again")  # ticks went back (reset): newer entries are forgotten
    assert line.newest_at_most(9) == "again"


def test_nan_window_and_sensor_freeze() -> None:
    nan = CommandFaults([parse_fault("nan:/dpm/command@1-2")], "/dpm/command")
    assert [nan.corrupt(t) for t in (0.5, 1.0, 1.5, 2.0)] == [False, True, True, False]
    assert nan.injected == 2
    freeze = SensorFreeze([parse_fault("freeze:/fam/state@1-2")], "/fam/state")
    seen = []
    for k, force in enumerate((10.0, 20.0, 30.0, 40.0)):
        m = AnchorState()
        m.tick = k
        m.normal_force = [force, force]
        used = freeze.apply(m, 0.5 + 0.5 * k)
        seen.append((used.tick, used.normal_force[0]))
    assert seen == [(0, 10.0), (1, 20.0), (2, 20.0), (3, 40.0)]


# --------------------------------------------------------------------------- gait restore


@pytest.mark.parametrize("mode", ["paper", "load-aware"])
def test_restored_gait_starts_in_safe_hold_and_resumes_where_it_stopped(mode: str) -> None:
    gains = with_overrides(GAINS, gait__mode=mode)
    g = GaitStateMachine(ROBOT, gains)
    g.restore(GaitState.CONTRACTING_BPM, 2)
    assert g.state == GaitState.SAFE_HOLD and g.cycle == 2
    out = g.step(GaitInputs(fam_force=[250.0, 250.0], bam_force=[250.0, 250.0], stamps=[0.0] * 5), 0.0)
    assert (out.fam, out.bam, out.dpm, out.bpm, out.drill_on) == (1, 1, 0, 0, False)
    ok, message = g.resume()
    assert ok and g.state == GaitState.CONTRACTING_BPM and g.cycle == 2, message
    with pytest.raises(ValueError, match="not a running state"):
        GaitStateMachine(ROBOT, gains).restore(GaitState.DONE, 0)
    with pytest.raises(ValueError, match="out of range"):
        GaitStateMachine(ROBOT, gains).restore(GaitState.DRILLING, GAINS.gait.cycles)


# --------------------------------------------------------------------------- nodes


@pytest.fixture
def harness() -> Any:
    h = Harness()
    yield h
    h.close()


@pytest.mark.ros
def test_anchor_watchdog_in_sim_time_acts_on_safe_hold(spawn: Callable[..., Any], harness: Harness) -> None:
    """Real-time mode (no lockstep wait): an activation older than activation_timeout (sim s) is stale."""
    proc = start(spawn, "anchor_node", "module:=fam", "lockstep:=false", "activation_timeout:=1.0")
    harness.ready("fam")

    def first_release(k0: int) -> int:
        """States from tick k0 on until one is answered with the release (the activation arrived)."""
        for k in range(k0, k0 + 50):  # 0.5 s of sim time, < activation_timeout
            harness.anchor_state("fam", k, pos=0.012)
            cmd = harness.command("fam", k)
            assert cmd is not None, proc.output()
            if cmd.joint_velocity[0] < 0.0:  # releasing: retract to 10 mm
                return k
            time.sleep(0.1)
        raise AssertionError(f"the release activation never took effect\n{proc.output()}")

    harness.activation(0, state=Activation.STATE_ELONGATING_BPM, fam=-1)
    first_release(1)
    harness.anchor_state("fam", 200, pos=0.012)  # 2 s of sim time after the activation
    cmd = harness.command("fam", 200)
    assert cmd is not None and cmd.joint_velocity[0] > 0.0, proc.output()  # SAFE_HOLD: engage
    assert proc.wait_for_output("gait lost", 5.0)
    harness.activation(200, state=Activation.STATE_ELONGATING_BPM, fam=-1)
    first_release(201)  # the gait is back


@pytest.mark.ros
def test_injected_nan_command_and_frozen_sensor(spawn: Callable[..., Any], harness: Harness) -> None:
    proc = start(
        spawn,
        "anchor_node",
        "module:=bam",
        "lockstep:=false",
        "faults:=nan:/bam/command@0.05-0.1;freeze:/bam/state@0.15-",
    )
    harness.ready("bam")
    harness.activation(0, bam=1)
    harness.handled("bam_anchor_controller")  # the activation is in before the first state
    harness.anchor_state("bam", 1, force=0.0)
    cmd = harness.command("bam", 1)
    assert cmd is not None and all(math.isfinite(v) for v in cmd.joint_velocity), proc.output()
    harness.anchor_state("bam", 6, force=0.0)  # t = 0.06: inside the NaN window
    cmd = harness.command("bam", 6)
    assert cmd is not None and all(math.isnan(v) for v in cmd.joint_velocity)
    harness.anchor_state("bam", 16, force=0.0)  # t = 0.16: the sensor freezes at 0 N
    assert harness.command("bam", 16) is not None
    harness.anchor_state("bam", 17, force=400.0)  # above the target: a live sensor would back off
    cmd = harness.command("bam", 17)
    assert cmd is not None and cmd.motor_velocity[0] == pytest.approx(TX.anchor_motor_max_speed)


@pytest.mark.ros
def test_dropped_activation_is_not_waited_for(spawn: Callable[..., Any], harness: Harness) -> None:
    """Lockstep: the activation of tick 2 is lost (t = 0.02 s); state 3 is answered at once with 1's."""
    drop = "faults:=drop:/gait/activation=1.0@0.015-0.025"
    proc = start(spawn, "anchor_node", "module:=fam", "activation_wait:=20.0", drop)
    harness.ready("fam")
    harness.activation(0, fam=1)
    harness.handled("fam_anchor_controller")
    harness.anchor_state("fam", 0)
    assert harness.command("fam", 0) is not None, proc.output()
    harness.anchor_state("fam", 1)
    assert harness.command("fam", 1) is not None
    harness.activation(1, state=Activation.STATE_ELONGATING_BPM, fam=-1)
    harness.anchor_state("fam", 2, pos=0.012)
    assert harness.command("fam", 2) is not None
    harness.activation(2, fam=1)  # lost on the way
    harness.anchor_state("fam", 3, pos=0.012)
    cmd = harness.command("fam", 3, timeout=5.0)  # a wait for activation 2 would take activation_wait, 20 s
    assert cmd is not None
    assert cmd.joint_velocity[0] < 0.0  # activation 1 (release), not the lost 2 (engage)


def _all_states(harness: Harness, k: int) -> None:
    """The five module states of tick ``k``, both anchors holding."""
    harness.drill_state(k, 0.0)
    harness.prop_state("dpm", k, 0.0)
    harness.prop_state("bpm", k, 0.0)
    harness.anchor_state("fam", k, force=250.0)
    harness.anchor_state("bam", k, force=250.0)


@pytest.mark.ros
@pytest.mark.parametrize("mode", ["paper", "load-aware"])
def test_restarted_gait_resumes_in_its_state(spawn: Callable[..., Any], harness: Harness, mode: str) -> None:
    # A node parameter sets one entry: the profile's name and the switch of its anchoring targets.
    target = "load_aware" if mode == "load-aware" else "constant"
    proc = start(
        spawn,
        "gait_node",
        "resume_state:=ELONGATING_BPM",
        "resume_cycle:=1",
        "cycles:=3",
        f"mode:={mode}",
        f"anchor_target:={target}",
    )
    assert until(lambda: harness.statuses), proc.output()
    st = harness.statuses[-1]
    assert (st.state_name, st.resume_state_name, st.cycle) == ("SAFE_HOLD", "ELONGATING_BPM", 1)
    for m in ("fam", "bam"):
        harness.wait_subscribed(harness.pubs[m])

    def tick(k: int) -> None:
        _all_states(harness, k)

    tick(0)
    assert until(lambda: [a for a in harness.activations if a.tick == 0]), proc.output()
    assert harness.activations[-1].state == Activation.STATE_SAFE_HOLD
    assert harness.call("/gait/resume").success
    tick(1)
    assert until(lambda: [a for a in harness.activations if a.tick == 1])
    assert harness.activations[-1].state == Activation.STATE_ELONGATING_BPM
    assert harness.activations[-1].cycle == 1
    # The load-aware gait sends its anchoring force targets (the paper's none: the controllers' own).
    targets = (harness.activations[-1].fam_force, harness.activations[-1].bam_force)
    floor = GAINS.gait.load_aware_force_min
    assert targets == ((floor, floor) if mode == "load-aware" else (0.0, 0.0))


@pytest.mark.ros
def test_restarted_gait_resumes_by_itself_once_its_inputs_are_fresh(
    spawn: Callable[..., Any], harness: Harness
) -> None:
    restart = ("resume_state:=ELONGATING_BPM", "resume_cycle:=1", "resume_when_fresh:=true")
    proc = start(spawn, "gait_node", *restart, "cycles:=3")
    assert until(lambda: harness.statuses), proc.output()
    assert harness.statuses[-1].state_name == "SAFE_HOLD"
    for m in ("fam", "bam"):
        harness.wait_subscribed(harness.pubs[m])

    def tick(k: int) -> None:
        _all_states(harness, k)

    tick(0)  # all inputs fresh at its first tick: it resumes, in force from the next tick, no request
    assert until(lambda: [a for a in harness.activations if a.tick == 0]), proc.output()
    assert harness.activations[-1].state == Activation.STATE_SAFE_HOLD
    tick(1)
    assert until(lambda: [a for a in harness.activations if a.tick == 1]), proc.output()
    assert harness.activations[-1].state == Activation.STATE_ELONGATING_BPM
    assert harness.activations[-1].cycle == 1
    assert proc.wait_for_output("restarted, inputs fresh", 5.0)


@pytest.mark.ros
def test_gait_wall_watchdog_enters_safe_hold(spawn: Callable[..., Any], harness: Harness) -> None:
    proc = start(spawn, "gait_node", "autostart:=true", "input_wall_timeout:=0.5")
    assert until(lambda: harness.statuses and harness.statuses[-1].running), proc.output()
    # no state yet: the simulator has not started, that is not a fault. The node's watchdog (every
    # 0.25 s) is due again and again over 1.5 s; the round trip makes sure it had its turns.
    time.sleep(1.5)
    harness.handled("gait_state_machine")
    assert harness.statuses[-1].state_name == "ENGAGING", proc.output()
    for m in ("fam", "bam"):
        harness.wait_subscribed(harness.pubs[m])
    for tick in (0, 1):  # before tick 1 the longer first_tick_wall_timeout applies (discovery)
        harness.drill_state(tick, 0.0)
        harness.prop_state("dpm", tick, 0.0)
        harness.prop_state("bpm", tick, 0.0)
        harness.anchor_state("fam", tick)
        harness.anchor_state("bam", tick)
        assert until(lambda t=tick: [a for a in harness.activations if a.tick == t]), proc.output()
    # then nothing for 0.5 s of wall time: the simulator is gone
    assert until(lambda: harness.statuses[-1].state_name == "SAFE_HOLD", 10.0), proc.output()
    assert "no module state" in harness.statuses[-1].reason
    assert harness.statuses[-1].resume_state_name == "ENGAGING"


@pytest.mark.ros
def test_gait_recovers_from_a_module_that_lagged(spawn: Callable[..., Any], harness: Harness) -> None:
    """A module whose states stopped for longer than stale_timeout puts the gait in SAFE_HOLD (cause
    STALE_INPUT); once they come again, even each one just after the others' (the gait then steps
    without waiting for it), its inputs are fresh again and the gait resumes by itself (a restarted
    gait hit this)."""
    proc = start(spawn, "gait_node", "autostart:=true")
    for m in ("ehm", "dpm", "fam", "bpm", "bam"):
        harness.wait_subscribed(harness.pubs[m])
    assert until(lambda: harness.statuses and harness.statuses[-1].running), proc.output()

    def tick(k: int, with_dpm: bool = True) -> None:
        harness.drill_state(k, 0.0)
        harness.prop_state("bpm", k, 0.0)
        harness.anchor_state("fam", k, force=250.0)
        harness.anchor_state("bam", k, force=250.0)
        if with_dpm:
            harness.prop_state("dpm", k, 0.0)  # last: it arrives after the others

    tick(0)
    stale_ticks = round(GAINS.gait.stale_timeout * GAINS.control_rate) + 10
    for k in range(1, stale_ticks):
        tick(k, with_dpm=False)
    assert until(lambda: harness.statuses[-1].state_name == "SAFE_HOLD", 10.0), proc.output()
    assert "stale input: /dpm/state" in harness.statuses[-1].reason
    assert harness.statuses[-1].hold_cause == GaitStatus.HOLD_STALE_INPUT
    for k in range(stale_ticks, stale_ticks + 20):
        tick(k)
        time.sleep(0.01)
    assert until(lambda: harness.activations and harness.activations[-1].tick == stale_ticks + 19)
    assert harness.activations[-1].state != Activation.STATE_SAFE_HOLD
    assert until(lambda: harness.statuses[-1].hold_cause == GaitStatus.HOLD_NONE), harness.statuses[-1]
    resp = harness.call("/gait/resume")  # nothing left to lift
    assert not resp.success and resp.message.startswith("not in SAFE_HOLD"), resp.message


@pytest.mark.ros
def test_frozen_state_is_detected_and_the_anchor_holds(spawn: Callable[..., Any], harness: Harness) -> None:
    """A state repeated bit for bit while the pads are driven is a stuck sensor: hold until it changes."""
    proc = start(spawn, "anchor_node", "module:=fam", "lockstep:=false", "frozen_state_ticks:=10")
    harness.ready("fam")
    harness.activation(0, fam=1)
    k = 1
    while True:  # a live, moving reading until the engage activation takes effect
        harness.anchor_state("fam", k, force=0.0, pos=0.005 + 1e-5 * k)
        cmd = harness.command("fam", k)
        assert cmd is not None and k < 50, proc.output()
        k += 1
        if cmd.motor_velocity[0] == pytest.approx(TX.anchor_motor_max_speed):
            break
        time.sleep(0.1)
    start_tick = k
    for k in range(start_tick, start_tick + 10):  # then the same reading (no contact), pads driven out
        harness.anchor_state("fam", k, force=0.0, pos=0.012)
        cmd = harness.command("fam", k)
        assert cmd is not None and cmd.motor_velocity[0] == pytest.approx(TX.anchor_motor_max_speed)
    k = start_tick + 10
    harness.anchor_state("fam", k, force=0.0, pos=0.012)
    cmd = harness.command("fam", k)
    assert cmd is not None and list(cmd.joint_velocity) == [0.0, 0.0], proc.output()
    assert proc.wait_for_output("sensor frozen", 5.0)
    harness.anchor_state("fam", k + 1, force=0.0, pos=0.012)  # still frozen: still holding
    cmd = harness.command("fam", k + 1)
    assert cmd is not None and list(cmd.joint_velocity) == [0.0, 0.0]
    harness.anchor_state("fam", k + 2, force=0.0, pos=0.0121)  # it moves again: control resumes
    cmd = harness.command("fam", k + 2)
    assert cmd is not None and cmd.motor_velocity[0] > 0.0


def test_outage_ends_where_the_mission_goes_on_again() -> None:
    """From a kill to bringup's restarted tick, or earlier where the state in force leaves the SAFE_HOLD
    that followed the kill (a restarted gait resumes itself)."""
    from types import SimpleNamespace

    from bore_sim.mission.faultcheck import outages, resumed_tick

    hold, drill = int(GaitState.SAFE_HOLD), int(GaitState.DRILLING)
    tick = list(range(100, 140))
    state = [drill] * 5 + [hold] * 3 + [drill] * 32  # killed at 102, SAFE_HOLD 105-107, resumed at 108
    rec = SimpleNamespace(tick=tick, state=state)
    assert resumed_tick(rec, 102, 130, hold) == 108
    assert resumed_tick(rec, 102, 106, hold) == 106  # bringup's tick when it comes first
    assert resumed_tick(rec, 110, 130, hold) == 130  # no SAFE_HOLD after the kill: bringup's tick
    events = [
        {"event": "killed", "node": "gait_state_machine", "tick": 102},
        {"event": "died", "node": "gait_state_machine", "tick": 103},
        {"event": "restarted", "node": "gait_state_machine", "tick": 130},
        {"event": "killed", "node": "fam_controller", "tick": 131},
        {"event": "restarted", "node": "fam_controller", "tick": 135},
        # killed from outside (no kill fault): bringup saw it die at 136
        {"event": "died", "node": "bam_controller", "tick": 136},
        {"event": "restarted", "node": "bam_controller", "tick": 139},
    ]
    assert outages(rec, events, 0.01, hold) == [
        {"node": "gait_state_machine", "kill": "injected", "outage_sim_s": 0.06},
        {"node": "fam_controller", "kill": "injected", "outage_sim_s": 0.04},
        {"node": "bam_controller", "kill": "outside", "outage_sim_s": 0.03},
    ]


def test_a_restarted_gait_that_never_held_resumes_at_its_first_activation() -> None:
    """A restarted gait whose inputs are fresh at its first tick resumes at once and publishes no
    SAFE_HOLD: the mission goes on where its first activation after the killed gait's last is in force."""
    from types import SimpleNamespace

    from bore_sim.mission.faultcheck import resumed_tick

    hold, drill = int(GaitState.SAFE_HOLD), int(GaitState.DRILLING)
    tick = list(range(100, 140))
    recorded = [True] * 40
    recorded[103 - 100 : 118 - 100] = [False] * 15  # killed after its activation of 102, back at 118
    rec = SimpleNamespace(tick=tick, state=[drill] * 40, activation_recorded=recorded)
    assert resumed_tick(rec, 101, 130, hold, gait_killed=True) == 119
    assert resumed_tick(rec, 101, 130, hold) == 130  # a controller's kill: bringup's tick
    assert resumed_tick(rec, 101, 110, hold, gait_killed=True) == 110  # not back before bringup's tick
    del rec.activation_recorded  # a record without the mask: bringup's tick
    assert resumed_tick(rec, 101, 130, hold, gait_killed=True) == 130


def test_commands_the_simulator_had_but_the_bag_has_not_are_counted(tmp_path: Any) -> None:
    """``unrecorded_commands``: a tick whose command the simulator waited for and got, but which the
    bag lacks, counts for its module; a tick in which the module timed out does not."""
    import numpy as np
    from bore_sim.mission.bagio import make_typestore
    from bore_sim.mission.faultcheck import fault_invariants, unrecorded_commands
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = make_typestore()
    T = store.types
    modules = ("ehm", "dpm", "fam", "bpm", "bam")
    lost = range(20, 26)  # the DPM timed out in the waits of ticks 20-25 (it was dead)
    unrecorded = {("dpm", 26), ("dpm", 27), ("fam", 9)}  # the sim had these; the bag lost them

    def header(k: int) -> Any:
        return T["std_msgs/msg/Header"](
            T["builtin_interfaces/msg/Time"](k // 100, (k % 100) * 10_000_000), ""
        )

    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        status = writer.add_connection("/sim/status", "bore_msgs/msg/SimStatus", typestore=store)
        cmd = {
            m: writer.add_connection(f"/{m}/command", "bore_msgs/msg/VelocityCommand", typestore=store)
            for m in modules
        }
        for k in range(40):
            late = ["dpm"] if k - 1 in lost else []
            st = T["bore_msgs/msg/SimStatus"](header(k), k, 0, 0, 0, 0, 0, late, 1.0, [], 0, 0, "")
            writer.write(status, k, bytes(store.serialize_cdr(st, "bore_msgs/msg/SimStatus")))
            for m in modules:
                if (m == "dpm" and k in lost) or (m, k) in unrecorded:
                    continue
                c = T["bore_msgs/msg/VelocityCommand"](header(k), k, m, ["j"], np.zeros(1), np.zeros(1))
                writer.write(cmd[m], k, bytes(store.serialize_cdr(c, "bore_msgs/msg/VelocityCommand")))
    rec = type("Rec", (), {"n": 40, "tick": np.arange(40)})()
    inv = fault_invariants(bag, rec)
    # the last tick's commands (39) have no status after them: the wait of 39 is not in the bag
    assert inv["unrecorded_commands"] == {"ehm": 0, "dpm": 2, "fam": 1, "bpm": 0, "bam": 0}
    # tick 6's commands are not recorded: every module that did not time out in its wait counts
    assert unrecorded_commands({5: set(), 6: {"bam"}}, {m: {5} for m in modules}) == dict(
        ehm=1, dpm=1, fam=1, bpm=1, bam=0
    )
