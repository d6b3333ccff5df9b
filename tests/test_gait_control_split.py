"""The gait and control away from the paper's operating point: common/differential pad control, the
load-aware feed, x_DPM = x_BPM and the refusal of a soil the drill cannot cut in time. Cores with
time injected; no timing asserts."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from bore_control.config import load_gains, load_robot_params, profile_gains, with_overrides
from bore_control.control_laws import FORWARD, AnchorControl
from bore_control.gait import GaitInputs, GaitState, GaitStateMachine

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
# The project's controller (every switch of bore_control.config.SWITCHES at its improved value)
# with the paper's constant anchoring force and stroke thresholds: the behaviour these tests pin.
GAINS = profile_gains(
    load_gains(), "load-aware", gait__anchor_target="constant", gait__stroke_end="safety_threshold"
)
G = GAINS.gait
DT = 1.0 / GAINS.control_rate
TX = ROBOT.transmission
CLEARANCE = 0.5 * (ROBOT.geometry.drill_diameter - ROBOT.geometry.module_diameter)
WALL_STIFFNESS = 2.4e5  # N/m per pad: the Pereira contact's slope near 250 N (gains.yaml)


class FloatingAnchor:
    """A module body between its two pads, free to move along the pad axis, under a steady lateral
    load; the lead screws are not back-drivable (pad travel moves only by the command). The body's
    offset y (toward the right pad's wall, + = right) follows the force balance through a viscous
    term (the body's damping on the wall contacts), integrated in substeps."""

    def __init__(self, load: float, travel: float = CLEARANCE + 250.0 / WALL_STIFFNESS) -> None:
        self.q = [travel, travel]
        self.y = 0.0
        self.load = load  # N on the body, toward the right wall
        self.damping = 2.0e3  # N s/m of the body's lateral motion

    def forces(self) -> list[float]:
        right = max(0.0, self.q[0] + self.y - CLEARANCE) * WALL_STIFFNESS
        left = max(0.0, self.q[1] - self.y - CLEARANCE) * WALL_STIFFNESS
        return [right, left]

    def step(self, velocity: list[float], dt: float, substeps: int = 10) -> None:
        h = dt / substeps
        for _ in range(substeps):
            for i in range(2):
                self.q[i] = min(max(self.q[i] + velocity[i] * h, 0.0), ROBOT.fam.stroke_max)
            f = self.forces()
            # right wall pushes the body left (-), left wall pushes it right (+)
            self.y += h * (self.load - f[0] + f[1]) / self.damping


def _run(law, body: FloatingAnchor, seconds: float) -> list[tuple[float, float, float]]:
    history = []
    for _ in range(round(seconds / DT)):
        v = law(body.q, body.forces())
        body.step(v, DT)
        history.append((body.y, *body.forces()))
    return history


def test_split_anchor_control_holds_a_floating_body_under_a_steady_lateral_load() -> None:
    """Common mode to the anchoring force, differential mode centring: the body settles, the mean
    pad force is the anchoring force and the pad forces differ by the load."""
    load = 60.0
    law = AnchorControl(ROBOT, GAINS, "fam")
    body = FloatingAnchor(load)
    hist = _run(lambda q, f: list(law.update(FORWARD, q, f, DT)), body, 20.0)
    y, right, left = hist[-1]
    assert 0.5 * (right + left) == pytest.approx(G.anchoring_force, abs=1.0)
    assert right - left == pytest.approx(load, abs=1.0)
    assert body.q[0] - body.q[1] == pytest.approx(0.0, abs=1e-6)
    # it stays where it settled: no walk over the last 10 s
    assert abs(hist[-1][0] - hist[len(hist) // 2][0]) < 1e-6
    assert abs(y) < 1e-3


def test_two_independent_pad_pids_walk_the_same_body() -> None:
    """The model above can fail: one PID per pad chasing the anchoring force (the paper's controller,
    ``per_pad=True``, kept for the AM module simulation's held body) walks the floating body sideways
    for as long as the load lasts (what the split removes)."""
    load = 60.0
    per_pad = AnchorControl(ROBOT, GAINS, "fam", per_pad=True)
    body = FloatingAnchor(load)
    hist = _run(lambda q, f: list(per_pad.update(FORWARD, q, f, DT)), body, 20.0)
    # walked ~9 mm, until a pad ran into its stroke end (the split keeps it within 1 mm)
    assert max(abs(y) for y, _, _ in hist) > 5e-3
    assert abs(body.q[0] - body.q[1]) > 5e-3


def test_centring_keeps_priority_at_the_speed_limit() -> None:
    law = AnchorControl(ROBOT, GAINS, "bam")
    v = law.update(FORWARD, [0.0, 0.004], [0.0, 0.0], DT)  # far from the wall: common mode saturated
    vmax = TX.anchor_motor_max_speed * TX.anchor_ratio
    assert max(abs(x) for x in v) <= vmax * (1 + 1e-12)
    assert v[0] > v[1]  # the right pad, behind, catches up
    assert law.differential_motor > 0.0
    assert v[0] - v[1] == pytest.approx(2 * law.differential_motor * TX.anchor_ratio)


# ----------------------------------------------------------------------------- the gait's feed


class GaitDriver:
    def __init__(self, gains=GAINS) -> None:
        self.sm = GaitStateMachine(ROBOT, gains)
        self.inp = GaitInputs()
        self.t = 0.0
        self.inp.fam_force[:] = [G.anchoring_force] * 2
        self.inp.bam_force[:] = [G.anchoring_force] * 2
        self.inp.dpm_position = ROBOT.dpm.stroke_min + G.pm_safety_threshold
        self.inp.bpm_position = ROBOT.bpm.stroke_min + G.pm_safety_threshold
        self.inp.drill_speed = ROBOT.drilling.drilling_speed
        self.sm.start()

    def step(self):
        self.inp.stamps[:] = [self.t] * 5
        out = self.sm.step(self.inp, self.t)
        self.t += DT
        return out

    def until(self, state: GaitState, ticks: int = 200):
        for _ in range(ticks):
            out = self.step()
            if out.state == state:
                return out
        raise AssertionError(f"never reached {state.name}")


def _drill(d: GaitDriver, moment_per_feed: float, force_per_feed: float, seconds: float, slip_above=math.inf):
    """The bit's load follows the feed the gait commanded one tick before (feed per revolution at
    the drilling speed); returns the (feed, moment, force) history."""
    out = d.until(GaitState.DRILLING)
    hist = []
    for _ in range(round(seconds / DT)):
        feed = out.feed_rate
        d.inp.cutting_torque = moment_per_feed * feed
        d.inp.feed_force = force_per_feed * feed
        d.inp.fam_slipping = d.inp.bam_slipping = d.inp.feed_force > slip_above
        out = d.step()
        hist.append((out.feed_rate, d.inp.cutting_torque, d.inp.feed_force, out.feed_limited_by))
    return hist


def test_feed_untouched_within_the_limits() -> None:
    d = GaitDriver()
    # the default soil: 14.25 N m and 150 N at the mission feed
    hist = _drill(d, 14.25 / G.mission_feed_rate, 150.0 / G.mission_feed_rate, 10.0)
    assert all(f == pytest.approx(G.mission_feed_rate) and by == "" for f, _, _, by in hist)


def test_feed_limited_to_the_drill_torque() -> None:
    d = GaitDriver()
    moment_per_feed = 45.0 / G.mission_feed_rate  # this soil needs 45 N m at the mission feed
    hist = _drill(d, moment_per_feed, 150.0 / G.mission_feed_rate, 15.0)
    limit = G.feed_torque_fraction * TX.drill_max_torque
    feed, moment, _, by = hist[-1]
    assert moment == pytest.approx(limit, rel=0.01)
    assert feed == pytest.approx(G.mission_feed_rate * limit / 45.0, rel=0.01)
    assert by == "drill torque"
    # this load model steps to 45 N m at once; from 1 s on the moment stays within the rating
    assert max(m for _, m, _, _ in hist[round(1.0 / DT) :]) < TX.drill_max_torque


def test_feed_limited_to_the_feed_force_and_to_the_slip_of_an_anchor() -> None:
    d = GaitDriver()
    hist = _drill(d, 14.25 / G.mission_feed_rate, 400.0 / G.mission_feed_rate, 15.0)
    assert hist[-1][2] == pytest.approx(G.feed_force_limit, rel=0.01) and hist[-1][3] == "feed force"
    d = GaitDriver()
    # the anchors slip above 120 N: the limit drops to slip_feed_fraction of the force seen then
    hist = _drill(d, 14.25 / G.mission_feed_rate, 150.0 / G.mission_feed_rate, 15.0, slip_above=120.0)
    assert hist[-1][3] == "anchor slip"
    assert hist[-1][2] < 120.0  # below the force at which the anchors slip, and held there
    assert all(not slip for slip in (f > 120.0 for _, _, f, _ in hist[-round(5.0 / DT) :]))
    # each slip lowers the limit to slip_feed_fraction of the force then: 0.8 x 150, then 0.8 x 120
    assert d.sm.learned_force_limit == pytest.approx(G.slip_feed_fraction**2 * 150.0, rel=0.02)


def test_feed_limit_restarts_with_the_mission() -> None:
    d = GaitDriver()
    _drill(d, 45.0 / G.mission_feed_rate, 150.0 / G.mission_feed_rate, 5.0)
    assert d.sm.feed_scale < 1.0
    d.sm.pause()
    d.sm.state = GaitState.DONE
    d.sm.start()
    assert d.sm.feed_scale == 1.0 and d.sm.learned_force_limit == math.inf


# ----------------------------------------------------------------------------- x_DPM = x_BPM


def _move_pms(d: GaitDriver, out, dpm, bpm, tick: int) -> None:
    """The DPM's and BPM's controllers act on the gait's output ``out`` of tick ``tick``; each module
    moves by its commanded velocity for one tick (an ideal actuator)."""
    from bore_control.module_controller import ActivationView

    act = ActivationView(tick, int(out.state), 0, out.dpm, out.fam, out.bpm, out.bam, False,
                         out.propulsion_enabled, out.feed_rate)  # fmt: skip
    v_dpm = dpm.update(SimpleNamespace(position=d.inp.dpm_position), act)[0][0]
    v_bpm = bpm.update(SimpleNamespace(position=d.inp.bpm_position), act)[0][0]
    d.inp.dpm_position += v_dpm * DT
    d.inp.bpm_position += v_bpm * DT


def test_dpm_contracts_as_the_bpm_elongates() -> None:
    """ELONGATING_BPM: the DPM's speed limit follows the BPM, so x_DPM + x_BPM keeps its value of the
    phase start (the head stays at the face) while the BPM runs at its top speed."""
    from bore_control.module_controller import PropulsionController

    d = GaitDriver()
    d.until(GaitState.DRILLING)
    d.inp.dpm_position = ROBOT.dpm.stroke_max - G.pm_safety_threshold
    out = d.until(GaitState.ELONGATING_BPM)
    d.inp.fam_force[:] = [0.0, 0.0]  # the FAM is clear: propulsion enabled
    dpm = PropulsionController(ROBOT, GAINS, "dpm", DT)
    bpm = PropulsionController(ROBOT, GAINS, "bpm", DT)
    start = d.inp.dpm_position + d.inp.bpm_position
    worst = 0.0
    for k in range(400):
        _move_pms(d, out, dpm, bpm, k)
        out = d.step()
        worst = max(worst, abs(d.inp.dpm_position + d.inp.bpm_position - start))
        if out.state == GaitState.LOCKING_FAM:
            break
    assert out.state == GaitState.LOCKING_FAM
    top = TX.propulsion_motor_max_speed * TX.propulsion_ratio
    # the one-tick delay leaves at most one tick of the BPM's top speed
    assert worst <= 1.05 * top * DT
    assert worst > 0.0


def test_phase_with_less_bpm_room_than_dpm_stroke_completes() -> None:
    """A phase resumed after a restart can begin with the BPM nearer its end than the DPM is to its
    start: the sum is held while the BPM has room, then the DPM finishes on its own instead of being
    held at zero speed until the time limit."""
    from bore_control.module_controller import PropulsionController

    d = GaitDriver()
    d.until(GaitState.DRILLING)
    d.inp.dpm_position = ROBOT.dpm.stroke_max - G.pm_safety_threshold
    bpm_max = ROBOT.bpm.stroke_max - G.pm_safety_threshold
    d.inp.bpm_position = bpm_max - 0.005  # 5 mm of BPM room for about 18 mm of DPM stroke
    out = d.until(GaitState.ELONGATING_BPM)
    d.inp.fam_force[:] = [0.0, 0.0]
    dpm = PropulsionController(ROBOT, GAINS, "dpm", DT)
    bpm = PropulsionController(ROBOT, GAINS, "bpm", DT)
    start = d.inp.dpm_position + d.inp.bpm_position
    worst_while_room = 0.0
    released = False
    for k in range(2000):
        _move_pms(d, out, dpm, bpm, k)
        if d.inp.bpm_position < bpm_max - 2 * G.position_tolerance:
            worst_while_room = max(worst_while_room, abs(d.inp.dpm_position + d.inp.bpm_position - start))
        out = d.step()
        released = released or (out.state == GaitState.ELONGATING_BPM and out.feed_rate > 0.0 and
                                d.inp.bpm_position >= bpm_max - G.position_tolerance)  # fmt: skip
        if out.state == GaitState.LOCKING_FAM:
            break
    assert out.state == GaitState.LOCKING_FAM
    assert released
    top = TX.propulsion_motor_max_speed * TX.propulsion_ratio
    assert worst_while_room <= 1.05 * top * DT


def test_without_the_tracking_limit_the_sum_is_not_held() -> None:
    """The test above can fail: with the gain at zero and no feedforward the DPM would not move."""
    d = GaitDriver(with_overrides(GAINS, gait__head_hold_gain=0.0))
    d.until(GaitState.DRILLING)
    d.inp.dpm_position = ROBOT.dpm.stroke_max - G.pm_safety_threshold
    d.until(GaitState.ELONGATING_BPM)
    d.inp.fam_force[:] = [0.0, 0.0]
    d.inp.dpm_position += 0.002  # the DPM lags 2 mm: with no gain nothing makes it catch up
    out = d.step()
    assert out.feed_rate == 0.0
    d2 = GaitDriver()
    d2.until(GaitState.DRILLING)
    d2.inp.dpm_position = ROBOT.dpm.stroke_max - G.pm_safety_threshold
    d2.until(GaitState.ELONGATING_BPM)
    d2.inp.fam_force[:] = [0.0, 0.0]
    d2.inp.dpm_position += 0.002
    assert d2.step().feed_rate == pytest.approx(G.head_hold_gain * 0.002)


# ----------------------------------------------------------------------------- refusal


def test_a_soil_the_drill_cannot_cut_in_time_is_refused() -> None:
    from bore_bringup.feasibility import drilling_problems
    from bore_sim.dynamics.drilling import DrillingModel

    drilling = DrillingModel.for_soil(ROBOT)
    assert drilling_problems(ROBOT, GAINS, drilling) == []
    # a feed above the drill's torque runs, limited (the summary says so): not refused
    fast = with_overrides(GAINS, gait__mission_feed_rate=1e-3)
    assert drilling_problems(ROBOT, fast, drilling) == []
    hard = DrillingModel(drilling.diameter, drilling.entering_angle, 40.0 * drilling.specific_cutting_force)
    problems = drilling_problems(ROBOT, GAINS, hard)
    assert len(problems) == 1
    assert problems[0].startswith("gait.drilling_time_limit = 600.0: the DPM's 17.9 mm at the")
    assert "feed force limit allows" in problems[0] and "transmission.drill_max_torque" in problems[0]
    harder = DrillingModel(
        drilling.diameter, drilling.entering_angle, 200.0 * drilling.specific_cutting_force
    )
    problems = drilling_problems(ROBOT, GAINS, harder)
    assert problems[0].startswith("gait.mission_feed_rate = 0.0002: the feed force limit allows only")
    assert "gait.feed_scale_min = 0.02" in problems[0]


# ----------------------------------------------------------------------------- the summary says so


def _record(feed: float, torque: float, force: float, ticks: int = 20):
    from bore_sim.mission.record import RecordBuilder

    b = RecordBuilder(DT)
    for k in range(ticks):
        b.add_positions(k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        b.add_activation(k, int(GaitState.DRILLING), 0, 1, 1, 0, 1, feed)
        b.add_drill(k, ROBOT.drilling.drilling_speed, force, torque, 0.0)
    return b.build()


def test_summary_names_what_limited_the_feed() -> None:
    from bore_bringup.summary import compute_summary
    from bore_control.gait import feed_limits

    limits = feed_limits(ROBOT, GAINS)
    full = compute_summary(
        _record(G.mission_feed_rate, 14.25, 150.0), holding_force=200.0, feed_limits=limits
    )
    assert full["feed"]["limited"] is False and full["feed"]["message"] == ""
    half = compute_summary(
        _record(0.5 * G.mission_feed_rate, 32.0, 150.0), holding_force=200.0, feed_limits=limits
    )
    feed = half["feed"]
    assert feed["limited"] and feed["limited_by"] == "drill torque"
    assert feed["feed_rate_m_s"] == pytest.approx(0.5 * G.mission_feed_rate)
    assert feed["message"].startswith(
        "feed limited to 0.0001 m/s (median; lowest 0.0001, nominal 0.0002) by drill torque"
    )
    assert "limit 32 N m = 0.8 x drill_max_torque 40 N m" in feed["message"]
    force = compute_summary(
        _record(0.5 * G.mission_feed_rate, 14.0, 250.0), holding_force=200.0, feed_limits=limits
    )
    assert force["feed"]["limited_by"] == "feed force"
    slip = compute_summary(
        _record(0.5 * G.mission_feed_rate, 10.0, 100.0), holding_force=200.0, feed_limits=limits
    )
    assert slip["feed"]["limited_by"] == "anchor slip"
    # without the figures (an old caller) there is no feed section, and nothing else changes
    assert "feed" not in compute_summary(_record(G.mission_feed_rate, 14.25, 150.0), holding_force=200.0)


# ----------------------------------------------------------------------------- in the mission


@pytest.mark.mission
def test_inprocess_mission_above_the_feed_limit_holds_centres_and_reports() -> None:
    """One cycle at 6e-4 m/s (3x the default feed): before the split and the load-aware feed this
    mission walked both anchors 6-10 mm sideways, slipped 11.7 mm backward while drilling and had
    168 ticks without a held anchor. Now every tick holds, the pads stay centred, the feed is
    limited with its reason in the summary, and x_DPM + x_BPM is held while the BPM elongates."""
    import numpy as np
    from bore_bringup.inprocess import run_mission
    from bore_bringup.summary import compute_summary
    from bore_control.gait import feed_limits

    res = run_mission(max_sim_time=400.0, cycles=1, feed_rate=6e-4, gains=GAINS)
    assert res.reached_done
    robot, gains = res.parameters
    rec = res.record
    summary = compute_summary(
        rec, holding_force=G.holding_force, cycles_target=1, feed_limits=feed_limits(robot, gains)
    )
    assert summary["anchor_held_every_tick"] and summary["ticks_without_held_anchor"] == 0
    assert summary["advancement_mm"] > 15.0
    assert summary["feed"]["limited"] and summary["feed"]["limited_by"] == "feed force"
    assert summary["feed"]["message"].startswith("feed limited to ")
    assert summary["slip_mm"]["DRILLING"]["fam"] > -1.0  # was -11.7 mm
    for a in ("fam", "bam"):
        q = rec.anchors[a].pad_position
        assert np.nanmax(np.abs(q[:, 0] - q[:, 1])) < 1e-4  # centred (was up to 10 mm apart)
    elongating = (rec.state == int(GaitState.ELONGATING_BPM)) & (rec.propulsion["bpm"].velocity > 1e-4)
    assert elongating.any()
    total = rec.propulsion["dpm"].position + rec.propulsion["bpm"].position
    start = total[np.flatnonzero(elongating)[0] - 1]
    # The DPM starts two ticks after the BPM (the gait's activation is applied a tick later, the BPM's
    # speed is measured over a tick) and cannot run faster than the BPM's top speed to catch up: the
    # sum stays within 2 ticks of that speed (0.19 mm) plus the BPM's stopping overshoot. Without the
    # hold the first cycle's BPM, starting at stroke_min, ran 1.1 mm further than the DPM contracted.
    top = TX.propulsion_motor_max_speed * TX.propulsion_ratio
    assert np.max(np.abs(total[elongating] - start)) < 2 * top * DT + 0.15e-3
