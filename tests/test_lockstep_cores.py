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
