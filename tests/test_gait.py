"""Gait state machine: the paper's activation table, transitions, interlocks, SAFE_HOLD, a property test."""

from __future__ import annotations

import pytest
from bore_control.config import load_gains, load_robot_params, profile_gains, with_overrides
from bore_control.gait import ACTIVATION_TABLE, GaitInputs, GaitState, GaitStateMachine, HoldCause
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
# The project's controller (every switch of bore_control.config.SWITCHES at its improved value)
# with the paper's constant anchoring force and stroke thresholds: the behaviour these tests pin.
GAINS = profile_gains(
    load_gains(), "load-aware", gait__anchor_target="constant", gait__stroke_end="safety_threshold"
)
G = GAINS.gait
DT = 1.0 / GAINS.control_rate
F_ANCHOR = G.anchoring_force
DPM_MAX = ROBOT.dpm.stroke_max - G.pm_safety_threshold
DPM_MIN = ROBOT.dpm.stroke_min + G.pm_safety_threshold
BPM_MAX = ROBOT.bpm.stroke_max - G.pm_safety_threshold
BPM_MIN = ROBOT.bpm.stroke_min + G.pm_safety_threshold

# The paper's Table "Activation signals": DPM, FAM, BPM, BAM.
PAPER_TABLE = {
    GaitState.DRILLING: (1, 1, 0, 1),
    GaitState.ELONGATING_BPM: (-1, -1, 1, 1),
    GaitState.LOCKING_FAM: (0, 1, 0, 1),
    GaitState.CONTRACTING_BPM: (0, 1, -1, -1),
    GaitState.LOCKING_BAM: (0, 1, 0, 1),
}


class Driver:
    """Steps a state machine tick by tick with inputs the test sets."""

    def __init__(self, gains=GAINS) -> None:
        self.sm = GaitStateMachine(ROBOT, gains)
        self.inp = GaitInputs()
        self.t = 0.0
        self.inp.fam_force[:] = [F_ANCHOR, F_ANCHOR]
        self.inp.bam_force[:] = [F_ANCHOR, F_ANCHOR]
        self.inp.dpm_position = DPM_MIN
        self.inp.bpm_position = BPM_MIN
        self.inp.drill_speed = ROBOT.drilling.drilling_speed

    def step(self, n: int = 1):
        out = None
        for _ in range(n):
            self.inp.stamps[:] = [self.t] * 5
            out = self.sm.step(self.inp, self.t)
            self.t += DT
        return out

    def run_until(self, state: GaitState, max_ticks: int = 1000) -> int:
        for k in range(max_ticks):
            if self.step().state == state:
                return k + 1
        raise AssertionError(f"never reached {state.name}, in {self.sm.state.name}")

    def to(self, state: GaitState) -> None:
        """Drive the nominal gait from IDLE to ``state``."""
        self.sm.start()
        order = [
            GaitState.ENGAGING,
            GaitState.DRILLING,
            GaitState.ELONGATING_BPM,
            GaitState.LOCKING_FAM,
            GaitState.CONTRACTING_BPM,
            GaitState.LOCKING_BAM,
        ]
        self.step()
        for s in order[1 : order.index(state) + 1]:
            if self.sm.state == s:
                continue  # entered on the same step (the paper's gait has no anchor dwell)
            self.satisfy(self.sm.state)
            self.run_until(s)

    def satisfy(self, state: GaitState) -> None:
        inp = self.inp
        if state == GaitState.DRILLING:
            inp.dpm_position = DPM_MAX
        elif state == GaitState.ELONGATING_BPM:
            inp.fam_force[:] = [0.0, 0.0]
            inp.bpm_position = BPM_MAX
            inp.dpm_position = DPM_MIN
        elif state == GaitState.LOCKING_FAM:
            inp.fam_force[:] = [F_ANCHOR, F_ANCHOR]
        elif state == GaitState.CONTRACTING_BPM:
            inp.bam_force[:] = [0.0, 0.0]
            inp.bpm_position = BPM_MIN
        elif state == GaitState.LOCKING_BAM:
            inp.bam_force[:] = [F_ANCHOR, F_ANCHOR]


def activation(out) -> tuple[int, int, int, int]:
    return (out.dpm, out.fam, out.bpm, out.bam)


def test_table_matches_paper() -> None:
    for state, row in PAPER_TABLE.items():
        assert ACTIVATION_TABLE[state][:4] == row
    assert ACTIVATION_TABLE[GaitState.DRILLING][4] is True
    assert not any(ACTIVATION_TABLE[s][4] for s in GaitState if s != GaitState.DRILLING)
    for s in (GaitState.ENGAGING, GaitState.DONE, GaitState.SAFE_HOLD):
        assert ACTIVATION_TABLE[s][:4] == (0, 1, 0, 1)


def test_state_values_match_activation_msg_constants() -> None:
    """GaitState and the message's STATE_* constants name the same states with the same numbers."""
    from bore_msgs.msg import Activation

    # rosidl puts the constants on the message's metaclass, as read-only properties
    constants = {
        name.removeprefix("STATE_"): getattr(Activation, name)
        for name in dir(type(Activation))
        if name.startswith("STATE_")
    }
    assert constants == {state.name: state.value for state in GaitState}
    assert [state.value for state in GaitState] == list(range(9))


@pytest.mark.parametrize("state", list(PAPER_TABLE))
def test_each_state_issues_paper_activation(state: GaitState) -> None:
    d = Driver()
    d.to(state)
    # the anchor being released has come clear of the wall: propulsion may run
    if state == GaitState.ELONGATING_BPM:
        d.inp.fam_force[:] = [0.0, 0.0]
    if state == GaitState.CONTRACTING_BPM:
        d.inp.bam_force[:] = [0.0, 0.0]
    out = d.step()
    assert out.state == state
    assert out.propulsion_enabled and not out.interlocked
    assert activation(out) == PAPER_TABLE[state]
    assert out.drill_on == (state == GaitState.DRILLING)


def test_idle_until_start_then_engaging() -> None:
    d = Driver()
    assert d.step(50).state == GaitState.IDLE
    assert activation(d.sm.output) == (0, 0, 0, 0)
    ok, _ = d.sm.start()
    assert ok
    out = d.step()
    assert out.state in (GaitState.ENGAGING, GaitState.DRILLING)


def test_engaging_needs_both_anchors_for_the_dwell() -> None:
    d = Driver()
    d.inp.fam_force[:] = [F_ANCHOR, 100.0]
    d.sm.start()
    assert d.step(200).state == GaitState.ENGAGING
    d.inp.fam_force[:] = [F_ANCHOR, F_ANCHOR - G.force_tolerance]  # at the tolerance: anchored
    dwell_ticks = round(G.anchor_dwell / DT)
    out = d.step(dwell_ticks)
    assert out.state == GaitState.ENGAGING  # not before the dwell
    out = d.step()
    assert out.state == GaitState.DRILLING
    assert out.transition


def test_dwell_restarts_when_force_drops() -> None:
    d = Driver()
    d.sm.start()
    dwell_ticks = round(G.anchor_dwell / DT)
    d.step(dwell_ticks - 2)
    d.inp.bam_force[1] = F_ANCHOR - G.force_tolerance - 1.0
    d.step()
    d.inp.bam_force[1] = F_ANCHOR
    assert d.step(dwell_ticks).state == GaitState.ENGAGING
    assert d.step().state == GaitState.DRILLING


def test_drilling_ends_at_drilling_stroke_and_feed_rate() -> None:
    d = Driver()
    d.to(GaitState.DRILLING)
    d.inp.drill_speed = 0.5 * ROBOT.drilling.drilling_speed
    d.inp.dpm_position = DPM_MAX - 2 * G.position_tolerance
    out = d.step(10)
    assert out.state == GaitState.DRILLING
    assert out.feed_rate == pytest.approx(0.5 * G.mission_feed_rate)
    d.inp.drill_speed = 3 * ROBOT.drilling.drilling_speed
    assert d.step().feed_rate == pytest.approx(G.mission_feed_rate)
    d.inp.drill_speed = -1.0
    assert d.step().feed_rate == 0.0
    d.inp.dpm_position = DPM_MAX - G.position_tolerance
    out = d.step()
    assert out.state == GaitState.ELONGATING_BPM
    assert out.feed_rate == 0.0 and not out.drill_on


def test_elongating_waits_for_fam_clear_then_both_pms() -> None:
    d = Driver()
    d.to(GaitState.ELONGATING_BPM)
    d.inp.fam_force[:] = [F_ANCHOR, 3.0]
    out = d.step()
    assert out.state == GaitState.ELONGATING_BPM
    assert not out.propulsion_enabled and out.fam == -1  # releasing, PMs wait
    d.inp.fam_force[:] = [G.release_force - 0.1, 0.0]
    assert d.step().propulsion_enabled
    d.inp.bpm_position = BPM_MAX
    d.inp.dpm_position = DPM_MIN + 2 * G.position_tolerance
    assert d.step(5).state == GaitState.ELONGATING_BPM  # DPM not yet contracted
    d.inp.dpm_position = DPM_MIN
    assert d.step().state == GaitState.LOCKING_FAM


def test_lock_fam_then_contract_then_lock_bam_counts_cycle() -> None:
    d = Driver()
    d.to(GaitState.LOCKING_FAM)
    d.inp.fam_force[:] = [0.0, 0.0]
    assert d.step(100).state == GaitState.LOCKING_FAM
    d.satisfy(GaitState.LOCKING_FAM)
    d.run_until(GaitState.CONTRACTING_BPM)
    d.inp.bam_force[:] = [0.0, 0.0]
    d.inp.bpm_position = BPM_MIN + 2 * G.position_tolerance
    out = d.step(10)
    assert out.state == GaitState.CONTRACTING_BPM and out.propulsion_enabled
    d.inp.bpm_position = BPM_MIN
    assert d.step().state == GaitState.LOCKING_BAM
    assert d.sm.cycle == 0
    d.satisfy(GaitState.LOCKING_BAM)
    d.run_until(GaitState.DRILLING)
    assert d.sm.cycle == 1


def test_done_after_cycles() -> None:
    d = Driver(with_overrides(GAINS, gait__cycles=2))
    d.to(GaitState.DRILLING)
    for cycle in range(2):
        for s in (
            GaitState.ELONGATING_BPM,
            GaitState.LOCKING_FAM,
            GaitState.CONTRACTING_BPM,
            GaitState.LOCKING_BAM,
        ):
            d.satisfy(d.sm.state)
            d.run_until(s)
        d.satisfy(GaitState.LOCKING_BAM)
        d.run_until(GaitState.DRILLING if cycle == 0 else GaitState.DONE)
        if cycle == 0:
            d.inp.dpm_position = DPM_MIN
    out = d.step()
    assert out.state == GaitState.DONE and out.cycle == 2
    assert activation(out) == (0, 1, 0, 1) and not out.drill_on and not d.sm.running
    assert d.step(100).state == GaitState.DONE


def test_safe_hold_on_request_and_resume_to_previous_state() -> None:
    d = Driver()
    d.to(GaitState.ELONGATING_BPM)
    ok, _ = d.sm.pause()
    assert ok
    out = d.step(200)
    assert out.state == GaitState.SAFE_HOLD
    assert activation(out) == (0, 1, 0, 1) and not out.drill_on and out.feed_rate == 0.0
    assert d.sm.start()[0] is False
    ok, _ = d.sm.resume()
    assert ok
    assert d.step().state == GaitState.ELONGATING_BPM


def test_safe_hold_on_stale_input_resumes_itself_when_fresh() -> None:
    d = Driver()
    d.to(GaitState.DRILLING)
    # the FAM's state stops arriving: its stamp stays behind
    t_fam = d.t
    for _ in range(round(G.stale_timeout / DT) + 2):
        d.inp.stamps[:] = [d.t] * 5
        d.inp.stamps[2] = t_fam
        out = d.sm.step(d.inp, d.t)
        d.t += DT
    assert out.state == GaitState.SAFE_HOLD and "fam" in d.sm.reason
    assert d.sm.hold_cause == HoldCause.STALE_INPUT
    assert d.sm.resume()[0] is False  # still stale
    out = d.step()  # fresh again: the gait resumes by itself (tests/test_stale_hold.py: bounded)
    assert out.state == GaitState.DRILLING and d.sm.hold_cause == HoldCause.NONE


def test_not_stale_within_timeout() -> None:
    d = Driver()
    d.to(GaitState.DRILLING)
    t0 = d.t
    for _ in range(round(G.stale_timeout / DT) - 1):
        d.inp.stamps[:] = [d.t] * 5
        d.inp.stamps[0] = t0
        out = d.sm.step(d.inp, d.t)
        d.t += DT
    assert out.state == GaitState.DRILLING


def test_interlock_never_release_last_engaged_anchor() -> None:
    d = Driver()
    d.to(GaitState.ELONGATING_BPM)
    d.inp.fam_force[:] = [0.0, 0.0]  # FAM released and clear
    d.inp.bam_force[:] = [G.holding_force - 1.0, F_ANCHOR]  # BAM lost grip on one pad
    out = d.step()
    assert out.fam == 1 and out.bam == 1 and not out.propulsion_enabled and out.interlocked
    d.inp.bam_force[:] = [F_ANCHOR, F_ANCHOR]
    out = d.step()
    assert out.fam == -1 and out.propulsion_enabled


def test_interlock_contracting_needs_fam_engaged_and_bam_clear() -> None:
    d = Driver()
    d.to(GaitState.CONTRACTING_BPM)
    d.inp.bam_force[:] = [10.0, 0.0]  # BAM pads still touching
    out = d.step()
    assert out.bam == -1 and not out.propulsion_enabled
    d.inp.bam_force[:] = [0.0, 0.0]
    d.inp.fam_force[:] = [F_ANCHOR, 0.0]  # FAM slipped off
    out = d.step()
    assert out.bam == 1 and not out.propulsion_enabled


# ------------------------------------------------------------------ property test

force = st.one_of(st.floats(0.0, 400.0), st.sampled_from([0.0, G.release_force, G.holding_force, F_ANCHOR]))
position = st.one_of(st.floats(0.0, 0.02), st.sampled_from([DPM_MIN, DPM_MAX, BPM_MIN, BPM_MAX]))
event = st.fixed_dictionaries(
    {
        "fam": st.tuples(force, force),
        "bam": st.tuples(force, force),
        "dpm": position,
        "bpm": position,
        "speed": st.floats(-1.0, 10.0),
        "stale": st.sampled_from([None, 0, 1, 2, 3, 4]),
        "request": st.sampled_from([None, None, None, "start", "pause", "resume"]),
        "repeat": st.integers(1, 30),
    }
)


def engaged(forces: tuple[float, float]) -> bool:
    """An anchor is engaged when both its pads carry at least the holding force."""
    return forces[0] >= G.holding_force and forces[1] >= G.holding_force


def clear(forces: tuple[float, float]) -> bool:
    return forces[0] < G.release_force and forces[1] < G.release_force


@pytest.mark.mission
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(event, min_size=1, max_size=60))
def test_property_never_releases_last_engaged_anchor(events: list[dict]) -> None:
    sm = GaitStateMachine(ROBOT, GAINS)
    inp = GaitInputs()
    t = 0.0
    last_stamp = [0.0] * 5
    for ev in events:
        req = ev["request"]
        if req == "start":
            sm.start()
        elif req == "pause":
            sm.pause()
        elif req == "resume":
            sm.resume()
        for _ in range(ev["repeat"]):
            inp.fam_force[:] = ev["fam"]
            inp.bam_force[:] = ev["bam"]
            inp.dpm_position = ev["dpm"]
            inp.bpm_position = ev["bpm"]
            inp.drill_speed = ev["speed"]
            for i in range(5):
                if ev["stale"] != i:
                    last_stamp[i] = t
            inp.stamps[:] = last_stamp
            out = sm.step(inp, t)
            t += DT
            # 1. never both anchors released
            assert not (out.fam == -1 and out.bam == -1)
            # 2. an anchor is released only while the other one is engaged and kept engaging
            if out.fam == -1:
                assert engaged(ev["bam"]) and out.bam == 1
            if out.bam == -1:
                assert engaged(ev["fam"]) and out.fam == 1
            # 3. no PM moves a module whose pads still grip
            if out.fam == -1 and out.propulsion_enabled:
                assert clear(ev["fam"])
            if out.bam == -1 and out.propulsion_enabled:
                assert clear(ev["bam"])
            # 4. SAFE_HOLD, DONE: anchors engaging, PMs and drill stopped
            if out.state in (GaitState.SAFE_HOLD, GaitState.DONE):
                assert activation(out) == (0, 1, 0, 1) and not out.drill_on and out.feed_rate == 0.0
            # 5. the drill turns and the DPM feeds only in DRILLING
            assert out.drill_on == (out.state == GaitState.DRILLING)
            # 6. the DPM's speed limit: the (load-aware) feed in DRILLING, following the BPM in
            #    ELONGATING_BPM (x_DPM + x_BPM held), else none
            assert out.feed_rate >= 0.0
            if out.state == GaitState.DRILLING:
                assert out.feed_rate <= G.mission_feed_rate
            elif out.state != GaitState.ELONGATING_BPM:
                assert out.feed_rate == 0.0
