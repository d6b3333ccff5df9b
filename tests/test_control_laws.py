"""Module control laws on their plants: anchor force on the wall contact, PM position, drill speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_control.control_laws import AnchorControl, DrillControl, PropulsionControl
from bore_sim.dynamics.contact import ImpactMemory, PadContact

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
GAINS = load_gains()
TX = ROBOT.transmission
DT = 1.0 / GAINS.control_rate
SUB = 10  # plant substeps per control tick (1 kHz physics)

CONTACT = PadContact.from_params(ROBOT)  # the simulator's wall contact (Pereira, with impact memory)


class Wall:
    def __init__(self) -> None:
        self.memory = ImpactMemory()

    def force(self, travel: float, rate: float) -> float:
        pen = CONTACT.penetration(travel)
        return CONTACT.normal_force(pen, rate, self.memory.update(pen, rate))


def run_anchor(
    law: AnchorControl, activation: int, seconds: float, pos: list[float]
) -> tuple[list[float], list]:
    """Velocity-commanded pads against the wall; returns final force and the force history."""
    walls = [Wall(), Wall()]
    force = [walls[i].force(pos[i], 0.0) for i in range(2)]
    history = []
    for _ in range(round(seconds / DT)):
        v = list(law.update(activation, pos, force, DT))
        for _ in range(SUB):
            for i in range(2):
                pos[i] = min(max(pos[i] + v[i] * DT / SUB, 0.0), ROBOT.fam.stroke_max)
        force = [walls[i].force(pos[i], v[i]) for i in range(2)]
        history.append(tuple(force))
    return force, history


def test_anchor_drives_out_at_max_speed_then_settles_on_anchoring_force() -> None:
    law = AnchorControl(ROBOT, GAINS, "fam")
    pos = [0.0, 0.0]
    v = law.update(1, pos, [0.0, 0.0], DT)
    assert v == pytest.approx([TX.anchor_motor_max_speed * TX.anchor_ratio] * 2)
    force, hist = run_anchor(law, 1, 6.0, pos)
    target = GAINS.gait.anchoring_force
    assert force == pytest.approx([target, target], abs=0.02 * target)
    assert max(max(h) for h in hist) < 1.3 * target  # no large overshoot
    assert all(abs(h[0] - target) < 0.05 * target for h in hist[-50:])  # settled for the last 0.5 s


@pytest.mark.parametrize("release", ["paper", "retract_to"])
def test_anchor_retracts_clear_and_holds(release: str) -> None:
    """anchor.release: paper = backwards at the motor's speed limit to the stroke minimum; retract_to =
    a P loop to retract_position."""
    gains = with_overrides(GAINS, anchor__release=release)
    law = AnchorControl(ROBOT, gains, "bam")
    pos = [0.016, 0.016]
    v = law.update(-1, pos, [0.0, 0.0], DT)
    if release == "paper":
        assert v == pytest.approx([-TX.anchor_motor_max_speed * TX.anchor_ratio] * 2)
    force, _ = run_anchor(law, -1, 3.0, pos)
    assert force == [0.0, 0.0]
    end = ROBOT.bam.stroke_min if release == "paper" else GAINS.anchor.retract_position
    assert pos == pytest.approx([end] * 2, abs=1e-5)
    held = list(pos)
    assert law.update(0, pos, force, DT) == [0.0, 0.0]
    assert pos == held


def test_anchor_stops_at_stroke_end_without_wall() -> None:
    law = AnchorControl(ROBOT, GAINS, "fam")
    assert law.update(1, [ROBOT.fam.stroke_max] * 2, [0.0, 0.0], DT) == [0.0, 0.0]


def test_unknown_module_rejected() -> None:
    with pytest.raises(ValueError, match="xyz"):
        AnchorControl(ROBOT, GAINS, "xyz")
    with pytest.raises(ValueError, match="fam"):
        PropulsionControl(ROBOT, GAINS, "fam")


def run_pm(
    law: PropulsionControl, activation: int, seconds: float, pos: float, limit=None
) -> tuple[float, list]:
    hist = []
    for _ in range(round(seconds / DT)):
        v = law.update(activation, True, pos, DT, limit)
        pos += v * DT
        hist.append(pos)
    return pos, hist


@pytest.mark.parametrize("module", ["dpm", "bpm"])
def test_pm_settles_at_targets_with_safety_threshold(module: str) -> None:
    law = PropulsionControl(ROBOT, GAINS, module)
    sec = ROBOT.propulsion(module)
    thr = GAINS.gait.pm_safety_threshold
    pos, hist = run_pm(law, 1, 5.0, sec.stroke_min + thr)
    assert pos == pytest.approx(sec.stroke_max - thr, abs=1e-6)
    assert max(hist) <= sec.stroke_max - thr + 5e-5  # no overshoot into the threshold
    vmax = TX.propulsion_motor_max_speed * TX.propulsion_ratio
    assert (hist[10] - hist[9]) / DT == pytest.approx(vmax)  # saturated travel at the motor's speed
    pos, _ = run_pm(law, -1, 5.0, pos)
    assert pos == pytest.approx(sec.stroke_min + thr, abs=1e-6)
    assert law.update(0, True, pos, DT) == 0.0
    assert law.update(1, False, pos, DT) == 0.0  # propulsion disabled: hold


def test_dpm_feed_rate_limit_and_no_windup() -> None:
    law = PropulsionControl(ROBOT, GAINS, "dpm")
    feed = GAINS.gait.mission_feed_rate
    pos = ROBOT.dpm.stroke_min + GAINS.gait.pm_safety_threshold
    pos, hist = run_pm(law, 1, 10.0, pos, limit=feed)
    speeds = [(b - a) / DT for a, b in zip(hist, hist[1:], strict=False)]
    assert max(speeds) <= feed * (1 + 1e-9)
    assert speeds[-1] == pytest.approx(feed)
    assert law.pid.integral <= feed / TX.propulsion_ratio + 1e-9  # integral never beyond the limit
    assert law.update(1, True, pos, DT, 0.0) == 0.0  # drill not turning: no feed


def run_drill(law: DrillControl, drill_on: bool, seconds: float, speed: float = 0.0) -> list[float]:
    """The drill on an ideal velocity servo: it follows its command within a tick."""
    hist = []
    for _ in range(round(seconds / DT)):
        speed = law.update(drill_on, speed, DT)
        hist.append(speed)
    return hist


def test_drill_gains_are_a_command_lag_not_a_reference_filter() -> None:
    assert GAINS.drill.command_filter_tau == pytest.approx(0.2)  # paper's first-order transfer function
    assert GAINS.drill.reference_filter_tau == 0.0


def test_drill_spins_up_monotonically_and_settles() -> None:
    law = DrillControl(ROBOT, GAINS)
    target = ROBOT.drilling.drilling_speed
    tau = GAINS.drill.command_filter_tau
    hist = run_drill(law, True, 5.0)
    steps = [b - a for a, b in zip([0.0, *hist], hist, strict=False)]
    # Monotone-ish: the discrete PI zero does not cancel a pole exactly, 0.01 % overshoot remains.
    assert min(steps) >= -1e-4 * target
    assert max(hist) <= target * (1 + 1e-3)
    # ~1/(tau s + 1): about 63 % of the drilling speed after tau
    assert hist[round(tau / DT)] == pytest.approx(target * (1 - math.exp(-1.0)), abs=0.05 * target)
    settled = next(k for k in range(len(hist)) if all(abs(h - target) < 5e-3 * target for h in hist[k:]))
    assert settled * DT < 2.0, f"settled within 0.5 % only after {settled * DT:.2f} s"
    error = [target - h for h in hist]
    crossing = next((k for k in range(1, len(error)) if error[k] * error[k - 1] < 0), len(error))
    signs = [e > 0 for e in error[crossing:] if abs(e) > 1e-9 * target]
    assert all(a == b for a, b in zip(signs, signs[1:], strict=False)), "error alternates in sign"
    assert law.pid.output <= TX.drill_motor_max_speed and not law.pid.saturated
    hist = run_drill(law, False, 5.0, hist[-1])
    assert abs(hist[-1]) < 1e-3 * target
    assert min(hist) > -1e-3 * target  # spin-down without reversing


def test_drill_closed_loop_poles_are_real_stable_and_near_minus_5() -> None:
    """Discrete loop (I, c, y) with the ideal servo y[k+1] = c[k]: no pole on the negative axis."""
    g = GAINS.drill
    a = DT / (g.command_filter_tau + DT)
    kp, kidt = g.kp, g.ki * DT
    # I' = I - ki dt y;  c' = c + a (kp (r - y) + I - c);  y' = c'   (r = 0)
    matrix = np.array([[1.0, 0.0, -kidt], [a, 1.0 - a, -a * kp], [a, 1.0 - a, -a * kp]])
    poles = np.linalg.eigvals(matrix)
    assert np.all(np.abs(poles) < 1.0)
    assert np.all(poles.real > -1e-9), poles  # no alternating (negative real) modes
    dominant = poles[np.argmax(np.abs(poles))]
    assert abs(dominant) == pytest.approx(math.exp(-5.0 * DT), abs=0.01)  # continuous s = -5


@pytest.mark.mission
def test_drill_command_lag_stable_for_any_dt() -> None:
    """The lag alone (drill held still, PID at its limit): monotone to the limit for any dt."""
    limit = TX.drill_motor_max_speed
    for dt in (1e-4, 0.01, 0.5, 5.0, 100.0):
        law = DrillControl(ROBOT, GAINS)
        commands = [law.update(True, 0.0, dt) / TX.drill_ratio for _ in range(round(max(20.0, 20 * dt) / dt))]
        assert all(0.0 < a <= b <= limit for a, b in zip(commands, commands[1:], strict=False)), dt
        assert commands[-1] == pytest.approx(limit, rel=1e-3), dt
        if dt <= DT:  # back-calculation (T_t = kp/ki): the integral settles at the limit, no windup
            assert law.pid.integral <= limit * (1 + 1e-6), dt


@pytest.mark.parametrize("dt", [1e-3, 5e-3, 2e-2])
def test_drill_closed_loop_converges_at_other_rates(dt: float) -> None:
    law = DrillControl(ROBOT, GAINS)
    speed = 0.0
    for _ in range(round(3.0 / dt)):
        speed = law.update(True, speed, dt)
    assert speed == pytest.approx(ROBOT.drilling.drilling_speed, rel=5e-3)


def test_drill_reset_is_bumpless() -> None:
    law = DrillControl(ROBOT, GAINS)
    target = ROBOT.drilling.drilling_speed
    law.reset(target)
    assert law.update(True, target, DT) == pytest.approx(target)
