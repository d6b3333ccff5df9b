"""The load-aware gait (gains.yaml gait.mode: load-aware): anchoring force targets that follow the
axial load, stroke completion to the actuator's position limit, and the gait.mode key itself."""

from __future__ import annotations

import pytest
from bore_control.config import (
    ParameterError,
    load_gains,
    load_robot_params,
    pm_threshold,
    profile_gains,
    with_overrides,
)
from bore_control.control_laws import PropulsionControl
from bore_control.gait import GaitInputs, GaitState, GaitStateMachine
from bore_control.module_controller import ActivationView, AnchorController, safe_hold_activation

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
PAPER = load_gains()
LOAD = profile_gains(PAPER, "load-aware")
G = LOAD.gait
DT = 1.0 / LOAD.control_rate


def inputs(force: float = 250.0) -> GaitInputs:
    inp = GaitInputs()
    inp.fam_force[:] = [force, force]
    inp.bam_force[:] = [force, force]
    inp.drill_speed = ROBOT.drilling.drilling_speed
    return inp


def step(sm: GaitStateMachine, inp: GaitInputs, t: float):
    inp.stamps[:] = [t] * 5
    return sm.step(inp, t)


def test_mode_is_one_validated_key() -> None:
    assert PAPER.gait.mode == "paper"  # the default stays the paper's gait
    with pytest.raises(ParameterError, match=r"gait\.mode = 'fast': expected one of paper, load-aware"):
        with_overrides(PAPER, gait__mode="fast")


def test_force_floor_must_count_as_anchored_and_engaged() -> None:
    floor = G.holding_force + G.engage_hysteresis + G.force_tolerance
    with pytest.raises(ParameterError, match="load_aware_force_min"):
        with_overrides(LOAD, gait__load_aware_force_min=floor - 1.0)
    with pytest.raises(ParameterError, match="load_aware_force_max"):
        with_overrides(LOAD, gait__load_aware_force_max=G.load_aware_force_min - 1.0)


def test_force_ceiling_within_the_pad_force_limit() -> None:
    over = with_overrides(LOAD, gait__load_aware_force_max=ROBOT.transmission.anchor_max_force + 1.0)
    with pytest.raises(ParameterError, match="anchor_max_force"):
        GaitStateMachine(ROBOT, over)


def test_target_is_margin_times_load_over_mu_within_limits() -> None:
    sm = GaitStateMachine(ROBOT, LOAD)
    inp = inputs()
    mu, margin = G.load_aware_friction, G.load_aware_margin
    load = 2.0 * mu * 300.0 / margin  # the load that needs 300 N per pad
    inp.bpm_force = -load  # the sign of an actuator force does not matter, its size does
    assert sm.load_aware_target(inp) == pytest.approx(300.0)
    inp.bpm_force, inp.feed_force = 0.0, load  # the feed force counts the same
    assert sm.load_aware_target(inp) == pytest.approx(300.0)
    inp.feed_force = 0.0
    assert sm.load_aware_target(inp) == G.load_aware_force_min
    inp.dpm_force = 1e5
    assert sm.load_aware_target(inp) == G.load_aware_force_max


def test_paper_gait_sends_no_target() -> None:
    sm = GaitStateMachine(ROBOT, PAPER)
    sm.start()
    inp = inputs()
    inp.feed_force = 600.0
    out = step(sm, inp, 0.0)
    assert (out.fam_force, out.bam_force) == (0.0, 0.0)


def test_targets_rise_at_once_and_fall_with_the_time_constant() -> None:
    sm = GaitStateMachine(ROBOT, LOAD)
    sm.start()
    inp = inputs(400.0)
    inp.feed_force = 2.0 * G.load_aware_friction * 350.0 / G.load_aware_margin
    t = 0.0
    out = step(sm, inp, t)
    # ENGAGING, then DRILLING: the FAM shares the feed force with the BAM, the BAM carries it alone next.
    assert out.bam_force == pytest.approx(350.0)
    assert out.fam_force == pytest.approx(max(175.0, G.load_aware_force_min))
    inp.feed_force = 0.0
    for _ in range(int(round(G.load_aware_force_fall_tau / DT))):
        t += DT
        out = step(sm, inp, t)
    # One time constant later: about 63 % of the way down to the floor.
    expected = G.load_aware_force_min + (350.0 - G.load_aware_force_min) * 0.3679
    assert out.bam_force == pytest.approx(expected, rel=0.02)


def test_both_anchors_at_the_full_target_outside_drilling() -> None:
    sm = GaitStateMachine(ROBOT, LOAD)
    sm.start()
    inp = inputs(400.0)
    inp.dpm_force = 2.0 * G.load_aware_friction * 380.0 / G.load_aware_margin
    sm.pause()  # SAFE_HOLD: nothing is shared
    out = step(sm, inp, 0.0)
    assert out.fam_force == pytest.approx(380.0) and out.bam_force == pytest.approx(380.0)


def test_anchored_test_follows_the_target() -> None:
    sm = GaitStateMachine(ROBOT, LOAD)
    sm.start()
    inp = inputs(G.load_aware_force_min)
    inp.feed_force = 2.0 * G.load_aware_friction * 320.0 / G.load_aware_margin
    t = 0.0
    for _ in range(100):  # pads at the floor, the target at 320 N: never anchored
        out = step(sm, inp, t)
        t += DT
    assert out.state == GaitState.ENGAGING
    inp.fam_force[:] = [320.0, 320.0]
    inp.bam_force[:] = [320.0, 320.0]
    for _ in range(int(G.anchor_dwell / DT) + 3):
        out = step(sm, inp, t)
        t += DT
    assert out.state == GaitState.DRILLING


def test_slip_of_a_gripping_anchor_lowers_the_assumed_friction() -> None:
    sm = GaitStateMachine(ROBOT, LOAD)
    sm.start()
    inp = inputs(300.0)
    inp.feed_force = 150.0
    t = 0.0
    before = step(sm, inp, t).bam_force
    n = G.load_aware_slip_ticks
    # Short slips (the load moving over) teach nothing; two that last n ticks lower mu twice.
    pattern = [True] * (n - 1) + [False] + [True] * n + [False] + [True] * (n + 5) + [False]
    for slipping in pattern:
        t += DT
        inp.bam_slipping = slipping
        step(sm, inp, t)
    assert sm.friction == pytest.approx(G.load_aware_friction * G.load_aware_slip_fraction**2)
    assert sm.output.bam_force > before
    inp.bam_slipping = True
    for _ in range(50):
        for slipping in [True] * n + [False]:
            t += DT
            inp.bam_slipping = slipping
            step(sm, inp, t)
    assert sm.friction == pytest.approx(G.load_aware_friction_min)  # never below the floor of mu
    sm2 = GaitStateMachine(ROBOT, LOAD)
    sm2.start()
    inp2 = inputs(0.0)  # released pads (not engaged) that slide are not the grip failing
    inp2.fam_slipping = inp2.bam_slipping = True
    step(sm2, inp2, 0.0)
    assert sm2.friction == G.load_aware_friction


def test_strokes_end_at_the_actuator_position_limit() -> None:
    assert pm_threshold(PAPER.gait) == PAPER.gait.pm_safety_threshold
    assert pm_threshold(G) == G.load_aware_stroke_margin
    # Within 0.2 mm of the limits: the margin plus the gait's "at target" tolerance.
    assert G.load_aware_stroke_margin + G.position_tolerance <= 2e-4 + 1e-12
    sm = GaitStateMachine(ROBOT, LOAD)
    law = PropulsionControl(ROBOT, LOAD, "bpm")
    assert sm.bpm_max == law.max_target == ROBOT.bpm.stroke_max - G.load_aware_stroke_margin
    assert sm.dpm_min == ROBOT.dpm.stroke_min + G.load_aware_stroke_margin
    # The position loop drives the stroke there and not past the limit.
    x = ROBOT.bpm.stroke_min
    for _ in range(300):
        x += law.update(1, True, x, DT) * DT
        assert x <= ROBOT.bpm.stroke_max
    assert abs(x - law.max_target) < G.position_tolerance


def test_anchor_controller_takes_the_gaits_target() -> None:
    c = AnchorController(ROBOT, LOAD, "bam", DT, anchoring_force=250.0)

    class State:
        pad_position = (0.015, 0.015)
        normal_force = (250.0, 250.0)

    act = ActivationView(1, int(GaitState.DRILLING), 0, 1, 1, 0, 1, True, True, 0.0, 0.0, 330.0)
    c.update(State(), act)
    assert c.law.anchoring_force == 330.0
    assert c.law.common_motor > 0.0  # below its target: the pads press on
    act.bam_force = 0.0  # no target (the paper's gait): the controller's own
    c.update(State(), act)
    assert c.law.anchoring_force == 250.0
    act.bam_force = 1e6  # never beyond the pads' force limit
    c.update(State(), act)
    assert c.law.anchoring_force == ROBOT.transmission.anchor_max_force
    act.bam_force = 330.0
    c.update(State(), act)
    # The gait lost: its SAFE_HOLD fallback carries no target, the last one is kept (no force step).
    c.update(State(), safe_hold_activation())
    assert c.law.anchoring_force == 330.0
    paper = AnchorController(ROBOT, PAPER, "bam", DT, anchoring_force=250.0)
    paper.update(State(), safe_hold_activation())
    assert paper.law.anchoring_force == 250.0  # the paper's gait: its own anchoring force
