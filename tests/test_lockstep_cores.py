"""The controllers' lockstep core (bore_control.module_controller), with time passed in: no nodes,
no sleeps. The selection rule, the lockstep wait and its timeout, the sim-time watchdog, drops,
resets, the stuck-sensor watch, and the module adapters against the control laws they wrap."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from bore_control.config import load_gains, load_robot_params
from bore_control.control_laws import AnchorControl, DrillControl, PropulsionControl
from bore_control.gait import GaitState
from bore_control.module_controller import (
    ActivationInbox,
    ActivationView,
    FrozenStateWatch,
    make_module_controller,
    safe_hold_activation,
)

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
GAINS = load_gains()
DT = 1.0 / GAINS.control_rate


def view(tick: int, **fields: object) -> ActivationView:
    base = dict(state=int(GaitState.DRILLING), cycle=0, dpm=1, fam=1, bpm=0, bam=1, drill_on=True)
    base.update(propulsion_enabled=True, feed_rate=2e-4)
    base.update(fields)
    return ActivationView(tick, **base)  # type: ignore[arg-type]


def test_state_waits_for_activation_k_minus_1_and_is_released_by_it() -> None:
    box = ActivationInbox(safe_hold_activation())
    assert not box.must_wait(0)  # tick 0 never waits (HOLD)
    box.receive(0, 0.0, view(0))
    assert not box.must_wait(1)
    assert box.must_wait(2)  # activation 1 not in yet
    assert not box.releases(0, 2) and box.releases(1, 2)
    box.receive(1, 0.01, view(1))
    assert not box.must_wait(2)
    assert box.select(2, 0.02)[0].tick == 1


def test_select_activation_rule() -> None:
    """The lockstep selection rule of the controllers' core: the latest activation of tick <= k-1."""

    def inbox(*ticks: int, lockstep: bool = True) -> ActivationInbox:
        box = ActivationInbox("SAFE", lockstep=lockstep)
        for t in ticks:
            box.receive(t, 0.01 * t, f"a{t}")
        return box

    assert inbox().select(0, 0.0) == (None, None)
    assert inbox(0).select(0, 0.0)[0] is None  # k = 0: HOLD even with activation 0 known
    assert inbox(0).select(1, 0.01)[0] == "a0"
    assert inbox(0, 1).select(1, 0.01)[0] == "a0"  # activation 1 came before state 1: tick 0 is used
    assert inbox(0, 1).select(2, 0.02)[0] == "a1"
    assert inbox(0, 1, lockstep=False).select(1, 0.01)[0] == "a1"  # real-time mode: the newest


def test_activation_of_tick_k_before_state_k_is_answered_with_k_minus_1() -> None:
    """The race of the graph, as the propulsion node runs it: activation k may arrive before the
    controller's own state k; state k is answered with activation k-1 (HOLD at k = 0), and a state
    whose activation k-1 is missing waits until it arrives."""
    box = ActivationInbox(safe_hold_activation())
    pm = make_module_controller("dpm", ROBOT, GAINS, DT)
    feed = 1.0e-4
    used: list[int | None] = []
    pending: list[int] = []

    def answer(k: int) -> float:
        activation = box.select(k, k * DT)[0]
        used.append(None if activation is None else activation.tick)
        joint, _ = pm.update(SimpleNamespace(position=0.001, velocity=0.0, actuator_force=0.0), activation)
        return joint[0]

    def on_state(k: int) -> float | None:
        if box.must_wait(k):
            pending.append(k)
            return None
        return answer(k)

    def on_activation(a: ActivationView) -> float | None:
        box.receive(a.tick, a.tick * DT, a)
        if pending and box.releases(a.tick, pending[-1]):
            return answer(pending.pop())
        return None

    on_activation(view(0, dpm=1, feed_rate=feed))
    assert on_state(0) == 0.0 and used == [None]  # k = 0: HOLD
    # activation 1 (interlock: hold) arrives before state 1: state 1 still uses activation 0
    on_activation(view(1, dpm=-1, propulsion_enabled=False, state=int(GaitState.ELONGATING_BPM)))
    assert on_state(1) == pytest.approx(feed, rel=1e-9) and used == [None, 0]
    assert on_state(2) == 0.0 and used == [None, 0, 1]  # in order: activation 1
    assert on_state(3) is None and pending == [3]  # activation 2 not in: the state waits
    released = on_activation(view(2, dpm=-1, state=int(GaitState.ELONGATING_BPM)))
    assert released is not None and used == [None, 0, 1, 2] and pending == []


def test_wait_timeout_means_the_gait_is_lost_until_an_activation_arrives() -> None:
    safe = safe_hold_activation()
    box = ActivationInbox(safe)
    box.receive(0, 0.0, view(0))
    assert box.must_wait(5)
    box.wait_timed_out()
    assert box.activation_timeouts == 1 and box.gait_lost
    assert not box.must_wait(6)  # no second wait while lost
    assert box.select(5, 0.05) == (safe, "lost")
    assert box.select(6, 0.06) == (safe, None)  # logged once
    assert box.safe_hold_ticks == 2
    box.receive(6, 0.06, view(6))
    assert not box.gait_lost and box.select(7, 0.07)[0].tick == 6


def test_a_lost_gait_gets_the_short_per_tick_wait_until_it_is_back() -> None:
    box = ActivationInbox(safe_hold_activation())
    box.receive(0, 0.0, view(0))
    assert not box.lost_wait(5)  # connected: the long wait (must_wait), not this one
    box.wait_timed_out()
    assert box.lost_wait(6) and not box.must_wait(6)
    assert not box.lost_wait(0)  # tick 0 never waits
    box.receive(6, 0.06, view(6))  # the gait is back
    assert not box.lost_wait(7) and not box.must_wait(7)
    realtime = ActivationInbox(safe_hold_activation(), lockstep=False)
    realtime.receive(0, 0.0, view(0))
    realtime.wait_timed_out()
    assert not realtime.lost_wait(5)  # the simulator's real-time mode never waits


def test_an_activation_too_old_in_sim_time_switches_to_safe_hold() -> None:
    safe = safe_hold_activation()
    box = ActivationInbox(safe, activation_timeout=0.25)
    box.receive(10, 0.10, view(10))
    assert box.select(11, 0.11)[0].tick == 10
    assert box.select(36, 0.35)[0].tick == 10  # 0.25 s old: still in time
    activation, event = box.select(37, 0.36)
    assert activation is safe and event == "lost"
    assert safe.state == int(GaitState.SAFE_HOLD) and safe.fam == safe.bam == 1
    assert safe.dpm == safe.bpm == 0 and not safe.drill_on and not safe.propulsion_enabled


def test_dropped_activation_counts_as_arrived_and_older_ones_are_ignored() -> None:
    box = ActivationInbox(safe_hold_activation())
    box.receive(3, 0.03, view(3))
    box.arrived_lost(4)
    assert not box.must_wait(5)
    assert box.select(5, 0.05)[0].tick == 3  # the content of 4 is gone
    assert not box.receive(2, 0.02, view(2))
    box.receive(5, 0.05, view(5, dpm=0))
    box.receive(5, 0.05, view(5, dpm=-1))  # a republish of the same tick replaces the newest
    assert box.select(6, 0.06)[0].dpm == -1
    assert box.select(5, 0.05)[0].tick == 3  # ...and the one before it stays


def test_reset_forgets_and_real_time_mode_takes_the_newest() -> None:
    box = ActivationInbox(safe_hold_activation())
    box.receive(7, 0.07, view(7))
    box.reset()
    assert box.newest_tick == -1 and box.select(1, 0.01)[0] is None
    rt = ActivationInbox(safe_hold_activation(), lockstep=False)
    rt.receive(4, 0.04, view(4))
    assert not rt.must_wait(9) and rt.select(4, 0.04)[0].tick == 4
    with pytest.raises(ValueError, match="activation_timeout"):
        ActivationInbox(None, activation_timeout=0.0)


def test_frozen_state_watch() -> None:
    watch = FrozenStateWatch(3)
    assert watch.check((1.0, 2.0), moving=True) == (False, None)
    for _ in range(2):
        assert watch.check((1.0, 2.0), moving=True) == (False, None)
    assert watch.check((1.0, 2.0), moving=True) == (True, "frozen")
    assert watch.check((1.0, 2.0), moving=False) == (True, None)  # stays frozen until it changes
    assert watch.check((1.0, 2.5), moving=True) == (False, "resumed")
    assert watch.detections == 1
    idle = FrozenStateWatch(3)
    assert all(not idle.check((0.0,), moving=False)[0] for _ in range(10))  # not moving: a still sensor
    off = FrozenStateWatch(0)
    assert all(not off.check((0.0,), moving=True)[0] for _ in range(10))


def test_module_controllers_equal_the_laws_they_wrap() -> None:
    anchor = make_module_controller("fam", ROBOT, GAINS, DT)
    law = AnchorControl(ROBOT, GAINS, "fam")
    pm = make_module_controller("dpm", ROBOT, GAINS, DT)
    pm_law = PropulsionControl(ROBOT, GAINS, "dpm")
    drill = make_module_controller("ehm", ROBOT, GAINS, DT)
    drill_law = DrillControl(ROBOT, GAINS)
    for k in range(20):
        a = None if k == 0 else view(k - 1, fam=1 if k < 12 else -1)
        st = SimpleNamespace(pad_position=[0.016, 0.0161], normal_force=[200.0 + k, 190.0 + 2 * k])
        joint, motor = anchor.update(st, a)
        law.update(0 if a is None else a.fam, [0.016, 0.0161], [200.0 + k, 190.0 + 2 * k], DT)
        assert joint == law.joint_velocity and motor == law.motor_velocity
        ps = SimpleNamespace(position=0.001 * k, velocity=0.0, actuator_force=0.0)
        joint, _ = pm.update(ps, a)
        if a is None:
            pm_law.update(0, False, ps.position, DT)
        else:
            pm_law.update(a.dpm, True, ps.position, DT, a.feed_rate)  # DRILLING: feed-limited
        assert joint == [pm_law.joint_velocity]
        ds = SimpleNamespace(speed=0.1 * k)
        joint, _ = drill.update(ds, a)
        drill_law.update(a is not None, ds.speed, DT)
        assert joint == [drill_law.joint_velocity]
    assert anchor.joint_names == ("fam_pad_right_joint", "fam_pad_left_joint")
    assert anchor.hold() == ([0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="module = 'xyz'"):
        make_module_controller("xyz", ROBOT, GAINS, DT)


class GaitRecorder:
    """The two callbacks of TickSynchroniser: applied rows (stamps updated) and steps."""

    def __init__(self) -> None:
        self.stamps = [float("-inf")] * 5
        self.applied: list[list] = []
        self.steps: list[tuple[int, float, object]] = []

    def apply(self, row: list) -> None:
        self.applied.append(list(row))
        for i, state in enumerate(row):
            if state is not None:
                self.stamps[i] = state[1]  # the test's states are (name, stamp)

    def step(self, tick: int, now: float, state: object) -> None:
        self.steps.append((tick, now, state))


def synchroniser(stale_limit: float = 0.5):
    from bore_control.tick_sync import TickSynchroniser

    rec = GaitRecorder()
    return TickSynchroniser(rec.stamps, rec.apply, rec.step, stale_limit=stale_limit), rec


def send(sync, index: int, tick: int) -> None:
    t = 0.01 * tick
    sync.arrive(index, tick, t, (f"m{index}k{tick}", t))


def test_gait_steps_once_per_complete_tick_even_when_a_newer_state_overtakes() -> None:
    sync, rec = synchroniser()
    assert not sync.started
    for i in range(5):
        send(sync, i, 0)
    assert [s[0] for s in rec.steps] == [0] and sync.last_tick == 0
    for i in range(4):
        send(sync, i, 1)
    send(sync, 0, 2)  # tick 2 of module 0 overtakes module 4's tick 1
    assert [s[0] for s in rec.steps] == [0]
    send(sync, 4, 1)
    assert [s[0] for s in rec.steps] == [0, 1]
    assert rec.applied[-1][0] == ("m0k1", 0.01)  # step 1 saw module 0's tick-1 state, not tick 2
    for i in range(1, 5):
        send(sync, i, 2)
    assert [s[0] for s in rec.steps] == [0, 1, 2] and rec.steps[-1][1] == pytest.approx(0.02)


def test_a_lagging_module_does_not_hold_the_gait_beyond_the_stale_limit() -> None:
    sync, rec = synchroniser(stale_limit=0.05)
    for i in range(5):
        send(sync, i, 0)
    for k in range(1, 12):  # module 4 is silent from tick 1 on
        for i in range(4):
            send(sync, i, k)
    # steps wait while module 4's newest (tick 0) is within 0.05 s, then go on without it
    stepped = [s[0] for s in rec.steps]
    assert stepped[0] == 0 and stepped[-1] == 11 and 6 in stepped and 5 not in stepped
    assert rec.stamps[4] == 0.0  # its values (and stamp) stay those of tick 0: the core goes stale
    # its late state of an already-stepped tick is still applied: newer than what the inputs hold
    send(sync, 4, 3)
    assert rec.stamps[4] == pytest.approx(0.03) and [s[0] for s in rec.steps][-1] == 11
    send(sync, 4, 2)  # older than what it holds: not applied
    assert rec.stamps[4] == pytest.approx(0.03)


def test_a_tick_lost_by_one_module_is_decided_by_its_newer_state() -> None:
    sync, rec = synchroniser()
    for i in range(5):
        send(sync, i, 0)
    for i in range(4):
        send(sync, i, 1)
    send(sync, 4, 2)  # module 4's tick 1 never comes
    assert [s[0] for s in rec.steps] == [0, 1]
    for i in range(4):
        send(sync, i, 2)
    assert [s[0] for s in rec.steps] == [0, 1, 2]


def barrier():
    from bore_sim.lockstep_barrier import LockstepBarrier

    modules = ("ehm", "dpm", "fam", "bpm", "bam")
    return LockstepBarrier(modules, {m: (0.0,) for m in modules}), modules


def test_barrier_completes_when_every_module_answered_its_tick() -> None:
    from bore_sim.lockstep_barrier import COMPLETE, FULL, WAITING

    b, modules = barrier()
    assert b.accepts("ehm", 4, 5) == (False, False)  # stale
    assert b.accepts("ehm", 6, 5) == (False, False)  # early
    for i, m in enumerate(modules):
        assert b.accepts(m, 5, 5) == (True, False)
        outcome, back = b.answer(m, (float(i),))
        assert outcome == (COMPLETE if i == 4 else WAITING) and not back
    assert b.accepts("ehm", 5, 5) == (False, False)  # duplicate
    assert b.take() == {m: (float(i),) for i, m in enumerate(modules)}
    assert b.answers == {} and b.wait_kind() == FULL


def test_a_module_that_misses_the_wait_is_lost_until_it_answers_in_time() -> None:
    from bore_sim.lockstep_barrier import COMPLETE, FULL, LOST_ONLY

    b, modules = barrier()
    for m in modules[:-1]:
        b.answer(m, (1.0,))
    missing, newly = b.time_out()
    assert missing == ["bam"] == newly and b.lost == {"bam"}
    assert b.take()["bam"] == (0.0,)  # its hold command
    # next tick: only the lost module is missing -> the short wait
    outcome = [b.answer(m, (1.0,))[0] for m in modules[:-1]][-1]
    assert outcome == LOST_ONLY
    missing, newly = b.time_out()
    assert missing == ["bam"] and newly == []  # already lost: no second warning
    b.take()
    # it shows it is alive one tick behind: waited for in full again
    assert b.accepts("bam", 6, 7) == (False, True) and b.lost == set()
    for m in modules:
        outcome, _ = b.answer(m, None)  # lost on the way: the hold command
    assert outcome == COMPLETE and b.take()["fam"] == (0.0,)
    b.answer("ehm", (1.0,))
    b.time_out()
    assert b.lost == set(modules[1:])
    b.take()
    assert b.wait_kind() == FULL  # the drill's controller still answers: wait for it in full
    b.time_out()
    assert b.lost == set(modules) and b.wait_kind() == LOST_ONLY  # nobody to wait for in full
    b.reset()
    assert b.lost == set() and b.answers == {}


def test_frozen_drill_state_is_detected_and_held() -> None:
    """The drill's stuck-sensor watch (issue 16): the same reading 25 ticks in a row while the bit is
    commanded to turn holds the drill until the reading changes."""
    from bore_control.module_controller import FROZEN_STATE_TICKS

    drill = make_module_controller("ehm", ROBOT, GAINS, DT)
    watch = FrozenStateWatch(FROZEN_STATE_TICKS)
    frozen_state = SimpleNamespace(speed=3.0, motor_torque=0.4, cutting_torque=0.1, feed_force=20.0)
    on = view(0, drill_on=True)
    _, motor = drill.update(frozen_state, on)
    held_at = None
    for k in range(1, 3 * FROZEN_STATE_TICKS):
        frozen, _event = watch.check(drill.state_signature(frozen_state), any(abs(v) > 1e-9 for v in motor))
        if frozen:
            held_at = held_at or k
            _, motor = drill.hold()
        else:
            _, motor = drill.update(frozen_state, on)
    assert held_at == FROZEN_STATE_TICKS + 1 and motor == [0.0]
    live = SimpleNamespace(speed=3.1, motor_torque=0.41, cutting_torque=0.1, feed_force=20.5)
    assert watch.check(drill.state_signature(live), False) == (False, "resumed")
