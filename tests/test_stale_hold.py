"""The gait owns its holds: a stale input holds it (cause STALE_INPUT) and it resumes by itself once
the inputs are fresh, within a bounded policy (gains.yaml gait.stale_resume_max per
stale_resume_window, stale_hold_limit per hold) that does not restart the held state's time limit;
beyond it the hold is final (STALE_LIMIT), /gait/resume refuses final holds, and every hold and
resume is logged with its time and cause."""

from __future__ import annotations

import dataclasses
import math

import pytest
from bore_control.config import load_gains, load_robot_params
from bore_control.gait import (
    FINAL_HOLDS,
    GaitInputs,
    GaitState,
    GaitStateMachine,
    HoldCause,
    is_final_hold,
)

pytestmark = pytest.mark.unit

DT = 0.01


def _gait(**gait_changes: float) -> tuple[GaitStateMachine, GaitInputs]:
    gains = load_gains()
    gains = dataclasses.replace(gains, gait=dataclasses.replace(gains.gait, **gait_changes))
    gait = GaitStateMachine(load_robot_params(), gains)
    inputs = GaitInputs()
    # Anchors short of anchored: the gait stays in ENGAGING (its time limit is what must not reset).
    inputs.fam_force[:] = [100.0, 100.0]
    inputs.bam_force[:] = [100.0, 100.0]
    assert gait.start()[0]
    return gait, inputs


def _step(gait: GaitStateMachine, inputs: GaitInputs, tick: int, stale: bool) -> None:
    now = tick * DT
    fresh = now if not stale else now - 1.0  # one module 1 s behind: stale (stale_timeout 0.5 s)
    inputs.stamps[:] = [now] * 5
    inputs.stamps[2] = fresh
    gait.step(inputs, now)


def test_msg_constants_equal_the_core_enum() -> None:
    from bore_msgs.msg import GaitStatus

    for cause in HoldCause:
        assert getattr(GaitStatus, f"HOLD_{cause.name}") == int(cause)
    assert {HoldCause.TIME_LIMIT, HoldCause.STALE_LIMIT} == set(FINAL_HOLDS)


def test_a_stale_input_holds_and_the_gait_resumes_itself_when_fresh() -> None:
    gait, inputs = _gait()
    _step(gait, inputs, 0, stale=False)
    assert gait.state == GaitState.ENGAGING
    _step(gait, inputs, 1, stale=True)
    assert gait.state == GaitState.SAFE_HOLD and gait.hold_cause == HoldCause.STALE_INPUT
    assert gait.resume()[0] is False  # refused while stale
    _step(gait, inputs, 2, stale=True)
    assert gait.state == GaitState.SAFE_HOLD
    _step(gait, inputs, 3, stale=False)
    assert gait.state == GaitState.ENGAGING and gait.hold_cause == HoldCause.NONE
    events = [(round(t / DT), e, c) for t, e, c, _ in gait.hold_log]
    assert events == [(1, "hold", HoldCause.STALE_INPUT), (3, "resume", HoldCause.STALE_INPUT)]


def test_a_resume_does_not_restart_the_state_time_limit() -> None:
    """ENGAGING's limit of 2 s counts from its first entry, through every stale hold and resume."""
    gait, inputs = _gait(engaging_time_limit=2.0, stale_resume_max=1000)
    stopped_at = None
    for tick in range(0, 400):
        _step(gait, inputs, tick, stale=tick % 20 == 10)  # stale one tick in 20
        if is_final_hold(gait.state, gait.hold_cause):
            stopped_at = tick
            break
    assert stopped_at is not None and gait.hold_cause == HoldCause.TIME_LIMIT
    assert stopped_at * DT == pytest.approx(2.0, abs=2 * DT)
    assert gait.resume()[0] is False  # a final hold is not lifted on request


def test_a_flapping_input_ends_in_a_bounded_stop() -> None:
    """Stale every other tick: the gait resumes stale_resume_max times, then the hold is final with the
    cause named, long before any state's time limit."""
    gait, inputs = _gait(stale_resume_max=5, stale_resume_window=60.0)
    final_tick = None
    for tick in range(0, 10_000):
        _step(gait, inputs, tick, stale=tick % 2 == 1)
        if is_final_hold(gait.state, gait.hold_cause):
            final_tick = tick
            break
    assert final_tick is not None and final_tick < 20
    assert gait.hold_cause == HoldCause.STALE_LIMIT
    assert "6 stale holds within 60 s" in gait.stop_reason and "stale_resume_max = 5" in gait.stop_reason
    resumes = [e for e in gait.hold_log if e[1] == "resume"]
    assert len(resumes) == 5
    for tick in range(final_tick + 1, final_tick + 50):  # fresh inputs do not lift it
        _step(gait, inputs, tick, stale=False)
    assert gait.state == GaitState.SAFE_HOLD and gait.resume()[0] is False


def test_a_hold_that_stays_stale_past_its_limit_is_final() -> None:
    gait, inputs = _gait(stale_hold_limit=0.5)
    _step(gait, inputs, 0, stale=False)
    tick = 1
    while not is_final_hold(gait.state, gait.hold_cause):
        _step(gait, inputs, tick, stale=True)
        tick += 1
        assert tick < 1000
    assert gait.hold_cause == HoldCause.STALE_LIMIT
    assert (tick - 2) * DT == pytest.approx(0.5, abs=2 * DT)  # held at tick 1, final 0.5 s later
    assert "stale for more than 0.5 s" in gait.stop_reason


def test_requested_and_restarted_holds_are_lifted_on_request() -> None:
    gait, inputs = _gait()
    _step(gait, inputs, 0, stale=False)
    assert gait.pause()[0] and gait.hold_cause == HoldCause.REQUESTED
    _step(gait, inputs, 1, stale=False)
    assert gait.state == GaitState.SAFE_HOLD  # a requested hold is not resumed by the gait itself
    assert gait.resume()[0] and gait.state == GaitState.ENGAGING
    robot, gains = load_robot_params(), load_gains()
    restarted = GaitStateMachine(robot, gains)
    restarted.restore(GaitState.DRILLING, 0)
    assert restarted.hold_cause == HoldCause.RESTARTED
    inputs.stamps[:] = [0.0] * 5
    restarted.step(inputs, 0.0)
    assert restarted.resume()[0] and restarted.state == GaitState.DRILLING
    assert not math.isnan(restarted.time_in_state())
