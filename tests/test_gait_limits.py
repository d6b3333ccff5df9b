"""Issue 12, the gait's part: state time limits (SAFE_HOLD with a named reason), hysteresis of the
engaged/clear tests, configurations refused before anything starts. Pure core, time injected."""

from __future__ import annotations

import pytest
from bore_control.config import (
    ParameterError,
    load_gains,
    load_robot_params,
    mission_problems,
    profile_gains,
    with_overrides,
)
from bore_control.gait import GaitState, GaitStateMachine, is_time_limit_stop

from tests.test_gait import BPM_MIN, DPM_MAX, DT, F_ANCHOR, Driver

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
# The project's controller (every switch of bore_control.config.SWITCHES at its improved value)
# with the paper's constant anchoring force and stroke thresholds: the behaviour these tests pin.
GAINS = profile_gains(
    load_gains(), "load-aware", gait__anchor_target="constant", gait__stroke_end="safety_threshold"
)
G = GAINS.gait

LIMIT_OF = {
    GaitState.ENGAGING: "engaging_time_limit",
    GaitState.DRILLING: "drilling_time_limit",
    GaitState.ELONGATING_BPM: "elongating_bpm_time_limit",
    GaitState.LOCKING_FAM: "locking_fam_time_limit",
    GaitState.CONTRACTING_BPM: "contracting_bpm_time_limit",
    GaitState.LOCKING_BAM: "locking_bam_time_limit",
}


def _hold_until_stop(d: Driver, state: GaitState) -> float:
    """Step with the state's exit condition false until SAFE_HOLD; returns the time spent."""
    t0 = d.t
    limit = getattr(G, LIMIT_OF[state])
    for _ in range(round(limit / DT) + 5):
        out = d.step()
        if out.state == GaitState.SAFE_HOLD:
            return d.t - DT - t0
        assert out.state == state
    raise AssertionError(f"{state.name} never timed out")


@pytest.mark.mission
@pytest.mark.parametrize(
    ("state", "fragments"),
    [
        (GaitState.ENGAGING, ["ENGAGING: FAM and BAM pads not all >= 237.5 N", "FAM 150.0/150.0 N"]),
        (GaitState.DRILLING, ["DRILLING: DPM not at its drilling stroke 19 mm", "(at 10.00 mm"]),
        (GaitState.ELONGATING_BPM, ["ELONGATING_BPM: BPM not at 19 mm and DPM not at 1 mm", "FAM not clear"]),
        (
            GaitState.LOCKING_FAM,
            ["LOCKING_FAM: FAM pads not both >= 237.5 N for 0.2 s", "(held 150.2/149.8 N)"],
        ),
        (GaitState.CONTRACTING_BPM, ["CONTRACTING_BPM: BPM not at 1 mm", "FAM not engaged"]),
        (GaitState.LOCKING_BAM, ["LOCKING_BAM: BAM pads not both >= 237.5 N", "(held 150.0/150.0 N)"]),
    ],
)
def test_every_state_times_out_into_safe_hold_naming_the_condition(
    state: GaitState, fragments: list[str]
) -> None:
    d = Driver()
    if state == GaitState.ENGAGING:
        d.inp.fam_force[:] = [150.0, 150.0]
        d.sm.start()
    else:
        d.to(state)
    inp = d.inp
    if state == GaitState.DRILLING:
        inp.dpm_position = 0.010
    elif state == GaitState.ELONGATING_BPM:
        inp.fam_force[:] = [30.0, 2.0]  # the FAM never comes clear: the interlock holds the PMs
    elif state == GaitState.LOCKING_FAM:
        inp.fam_force[:] = [150.2, 149.8]
    elif state == GaitState.CONTRACTING_BPM:
        inp.fam_force[:] = [F_ANCHOR, 150.0]  # the FAM lost its grip: the BAM may not be released
        inp.bpm_position = 0.010
    elif state == GaitState.LOCKING_BAM:
        inp.bam_force[:] = [150.0, 150.0]
    spent = _hold_until_stop(d, state)
    limit = getattr(G, LIMIT_OF[state])
    assert limit < spent + 1e-6 <= limit + 2 * DT, (spent, limit)
    reason = d.sm.reason
    assert d.sm.stop_reason == reason and is_time_limit_stop(d.sm.state, reason)
    assert f"within the time limit of {limit:g} s" in reason, reason
    for fragment in fragments:
        assert fragment in reason, reason
    assert d.sm.resume_state == state
    # SAFE_HOLD: both anchors engaging, nothing moves.
    out = d.step()
    assert (out.dpm, out.fam, out.bpm, out.bam) == (0, 1, 0, 1) and not out.propulsion_enabled
    # A time limit is a final hold: /gait/resume refuses it, the mission stops (exit 6).
    ok, message = d.sm.resume()
    assert not ok and "final hold (TIME_LIMIT)" in message and d.sm.state == GaitState.SAFE_HOLD


def test_time_limit_is_a_parameter_and_pause_is_not_a_stop() -> None:
    d = Driver(with_overrides(GAINS, gait__drilling_time_limit=120.0, gait__mission_feed_rate=2e-4))
    d.to(GaitState.DRILLING)
    d.inp.dpm_position = 0.005
    d.step(round(119.0 / DT))
    assert d.sm.state == GaitState.DRILLING
    d.sm.pause()
    assert not is_time_limit_stop(d.sm.state, d.sm.reason)  # a requested pause: bringup resumes it
    assert d.sm.resume()[0]
    # The limit runs on from the state's first entry: a resume does not restart it.
    d.step(round(2.0 / DT))
    assert is_time_limit_stop(d.sm.state, d.sm.reason)
    assert "within the time limit of 120 s" in d.sm.reason


def test_default_limits_leave_the_nominal_gait_alone() -> None:
    # A nominal gait at the default speeds takes far less than every limit (default mission, per
    # cycle: DRILLING ~91 s, the others a few seconds).
    d = Driver()
    d.to(GaitState.LOCKING_BAM)
    assert d.sm.state == GaitState.LOCKING_BAM and not d.sm.stop_reason
    for name in LIMIT_OF.values():
        assert getattr(G, name) >= 30.0
    assert G.drilling_time_limit > 2 * (DPM_MAX - BPM_MIN) / G.mission_feed_rate


# ------------------------------------------------------------------ hysteresis


def test_engaged_needs_the_hysteresis_to_become_and_the_holding_force_to_stay() -> None:
    d = Driver()
    d.to(GaitState.ELONGATING_BPM)
    d.inp.fam_force[:] = [0.0, 0.0]
    assert G.engage_hysteresis > 0
    below = G.holding_force + G.engage_hysteresis - 0.5
    # Dropped below the holding force: not engaged; the FAM is engaged instead of released.
    d.inp.bam_force[:] = [G.holding_force - 0.1, F_ANCHOR]
    out = d.step()
    assert out.fam == 1 and out.interlocked and not d.sm.engaged["bam"]
    # Back above the holding force but not above the hysteresis band: still not engaged.
    d.inp.bam_force[:] = [below, F_ANCHOR]
    out = d.step()
    assert out.fam == 1 and out.interlocked and not out.propulsion_enabled
    # Above holding + hysteresis: engaged, the FAM released again.
    d.inp.bam_force[:] = [G.holding_force + G.engage_hysteresis, F_ANCHOR]
    out = d.step()
    assert out.fam == -1 and out.propulsion_enabled
    # Inside the band now: stays engaged (no chatter of the release).
    d.inp.bam_force[:] = [below, G.holding_force]
    out = d.step()
    assert out.fam == -1 and out.propulsion_enabled and d.sm.engaged["bam"]


def test_clear_needs_the_hysteresis_to_become_and_the_release_force_to_stay() -> None:
    # Off by default (the retracted pads leave the wall; 1 N moved the default mission by a tick).
    d = Driver(with_overrides(GAINS, gait__clear_hysteresis=1.0))
    d.to(GaitState.ELONGATING_BPM)
    hysteresis = d.sm.params.clear_hysteresis
    inside = G.release_force - hysteresis + 0.2
    d.inp.fam_force[:] = [inside, 0.0]  # below release_force, not below release - hysteresis
    out = d.step()
    assert out.fam == -1 and not out.propulsion_enabled
    d.inp.fam_force[:] = [G.release_force - hysteresis - 0.1, 0.0]
    out = d.step()
    assert out.propulsion_enabled
    d.inp.fam_force[:] = [inside, 0.0]  # brushing the wall inside the band: stays clear
    out = d.step()
    assert out.propulsion_enabled
    d.inp.fam_force[:] = [G.release_force, 0.0]  # at the release force: gripping again
    out = d.step()
    assert not out.propulsion_enabled


# ------------------------------------------------------------------ refused configurations


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        (
            {"gait__anchoring_force": 150.0},
            "gait.anchoring_force = 150.0: must be at least gait.holding_force + gait.engage_hysteresis"
            " = 200 + 5 = 205 N",
        ),
        ({"gait__anchoring_force": 204.0}, "gait.anchoring_force = 204.0: must be at least"),
        ({"gait__clear_hysteresis": 5.0}, "gait.clear_hysteresis = 5.0: must be below gait.release_force"),
        (
            {"gait__release_force": 210.0, "gait__anchoring_force": 400.0},
            "gait.release_force = 210.0: must be below gait.holding_force = 200.0",
        ),
        (
            {"gait__locking_fam_time_limit": 0.2},
            "gait.locking_fam_time_limit = 0.2: must exceed gait.anchor_dwell",
        ),
        ({"gait__engaging_time_limit": 0.1}, "gait.engaging_time_limit = 0.1: must exceed gait.anchor_dwell"),
    ],
)
def test_gains_that_can_never_complete_are_refused(changes: dict, fragment: str) -> None:
    with pytest.raises(ParameterError) as exc:
        with_overrides(GAINS, **changes)
    assert any(fragment in p for p in exc.value.problems), exc.value.problems


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        (
            {"gait__mission_feed_rate": 1e-5},
            "gait.drilling_time_limit = 600.0: shorter than the 1790 s the state needs at least "
            "(the DPM's 18 mm at gait.mission_feed_rate = 1e-05 m/s)",
        ),
        (
            {"gait__elongating_bpm_time_limit": 1.0},
            "gait.elongating_bpm_time_limit = 1.0: shorter than the 1.875 s",
        ),
        ({"gait__contracting_bpm_time_limit": 1.5}, "gait.contracting_bpm_time_limit = 1.5: shorter than"),
    ],
)
def test_time_limits_below_what_the_state_needs_are_refused(changes: dict, fragment: str) -> None:
    gains = with_overrides(GAINS, **changes)  # each file alone is fine
    problems = mission_problems(ROBOT, gains)
    assert any(fragment in p for p in problems), problems
    with pytest.raises(ParameterError, match="shorter than"):
        GaitStateMachine(ROBOT, gains)  # every runner builds the core: none starts


def test_default_configuration_has_no_problem() -> None:
    assert mission_problems(ROBOT, GAINS) == []
    # The acceptance range: feed 1e-4 .. 1e-3 m/s, anchoring force 205 .. 400 N are accepted.
    for feed in (1e-4, 1e-3):
        assert mission_problems(ROBOT, with_overrides(GAINS, gait__mission_feed_rate=feed)) == []
    for force in (210.0, 400.0):
        with_overrides(GAINS, gait__anchoring_force=force)


def test_anchoring_force_above_the_lead_screw_limit_is_refused() -> None:
    gains = with_overrides(GAINS, gait__anchoring_force=900.0)
    problems = mission_problems(ROBOT, gains)
    assert any(
        "gait.anchoring_force = 900.0: above transmission.anchor_max_force = 800.0" in p for p in problems
    )
