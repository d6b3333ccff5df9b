"""Open-loop steering: the tilt's limits and refusals, the screws' tilt hold, the jam rule, the command."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bore_control.steering import TiltHold, plan_steer, steer_problems, tilt_offsets
from bore_description.params import load_robot_params, with_overrides
from bore_description.screw_platform import ScrewPlatform
from bore_sim.mission.steer import jam_reason, parse_steer

ROBOT = load_robot_params()
INDEPENDENT = with_overrides(ROBOT, dpm__screws="independent", bpm__screws="independent")


@pytest.mark.unit
def test_the_steer_option_is_two_angles() -> None:
    assert parse_steer("2,0") == (2.0, 0.0)
    assert parse_steer(" -1.5 , 0.5 ") == (-1.5, 0.5)
    for bad in ("2", "2,0,1", "a,b", "nan,0"):
        with pytest.raises(ValueError, match="--steer"):
            parse_steer(bad)


@pytest.mark.unit
def test_a_steer_is_refused_with_its_rule_and_values() -> None:
    assert steer_problems(INDEPENDENT, math.radians(2.0), 0.0) == []
    (coupled, *_) = steer_problems(ROBOT, math.radians(2.0), 0.0)
    assert "--steer needs independent screws: dpm.screws = 'coupled'" in coupled
    # 9 deg: within the screws' 13.6 deg toward a screw, beyond the EHM's 7.5 deg of clearance.
    (clearance,) = steer_problems(INDEPENDENT, math.radians(9.0), 0.0)
    assert "beyond the tunnel's clearance" in clearance and "9 deg" in clearance and "7.5" in clearance
    # 20 deg: beyond what the strokes allow (and the clearance).
    problems = steer_problems(INDEPENDENT, math.radians(20.0), 0.0)
    assert any("beyond what its screws' stroke allows" in p and "20 deg" in p for p in problems)


@pytest.mark.unit
def test_the_predicted_arc_and_the_bpm_follow() -> None:
    """R = (d + L) / alpha with d = 75 + 50 + 10 mm (FAM half, DPM rear, mid-stroke) and L = 50 + 120 +
    30 mm; the BPM turns by alpha D / (d + L), D = 75 + 100 + 10 + 75 mm."""
    steer = plan_steer(INDEPENDENT, math.radians(2.0), 0.0)
    assert steer.predicted_radius == pytest.approx(0.335 / math.radians(2.0))
    assert steer.bpm_pitch == pytest.approx(math.radians(2.0) * 0.260 / 0.335)
    assert steer.yaw == steer.bpm_yaw == 0.0


@pytest.mark.unit
def test_the_tilt_hold_moves_the_screws_apart_and_keeps_the_mean() -> None:
    platform = ScrewPlatform.from_params(INDEPENDENT, "dpm")
    hold = TiltHold(platform, math.radians(2.0), 0.0, gain=2.0)
    level = [0.005, 0.005, 0.005]
    speeds = hold.velocities(1e-3, level)
    assert sum(speeds) / 3 == pytest.approx(1e-3)  # the extension follows the position law
    assert speeds[0] > 1e-3 > speeds[1] == pytest.approx(speeds[2])  # the top screw ahead: nose down
    held = [0.005 + o for o in tilt_offsets(platform, math.radians(2.0), 0.0)]
    assert hold.velocities(0.0, held) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert platform.pose(held).pitch == pytest.approx(math.radians(2.0))


class _World:
    time = 12.5

    def __init__(self, contacts: dict[str, float]) -> None:
        self._contacts = contacts

    def hull_contacts(self) -> dict[str, float]:
        return self._contacts


@pytest.mark.unit
def test_a_hull_pressed_beyond_what_the_pms_can_drag_is_a_jam() -> None:
    mu = 0.3
    assert jam_reason(_World({"ehm_link": 3000.0}), ROBOT, mu) == ""  # 900 N of friction < 1000 N
    reason = jam_reason(_World({"ehm_link": 4000.0}), ROBOT, mu)
    assert reason.startswith("jam: ehm_link hull on the bore wall with 4000 N")
    assert "1200 N > the PMs' 1000 N" in reason


@pytest.mark.mission
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--steer", "2,0"], "--steer needs independent screws: dpm.screws = 'coupled'"),
        (["--screws", "independent", "--steer", "9,0"], "beyond the tunnel's clearance for the EHM body"),
        (["--screws", "independent", "--steer", "2"], "expected PITCH_DEG,YAW_DEG"),
    ],
)
def test_the_command_refuses_a_bad_steer_before_it_starts(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "bore_bringup.inprocess", "--out", str(tmp_path), "--cycles", "1", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 2, out.stderr
    assert message in out.stderr
    assert not (tmp_path / "summary.json").exists()


@pytest.mark.unit
def test_the_direction_of_a_bored_line() -> None:
    from bore_sim.mission.steer import bore_direction

    s = np.linspace(0.0, 0.15, 50)
    line = np.column_stack((0.6 + s * math.cos(math.radians(2.0)), 0.0 * s, -s * math.sin(math.radians(2.0))))
    pitch, yaw = bore_direction(line)
    assert math.degrees(pitch) == pytest.approx(2.0) and yaw == pytest.approx(0.0, abs=1e-12)


@pytest.mark.mission
def test_a_steered_cycle_dives_and_reports_its_bore(inprocess_steered_quick_run: dict) -> None:
    """One cycle (the suite's quick cycle) with a 2 deg pitch, through the command with its figures: DONE
    (exit 0, every tick anchored), the summary's steer, bore_path and curvature_radius_m, bore_path.png;
    the bored axis runs down (pitch > 0), more than sideways."""
    import json

    assert inprocess_steered_quick_run["returncode"] == 0, inprocess_steered_quick_run["stderr"]
    tmp_path = Path(inprocess_steered_quick_run["out"])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["ticks_without_held_anchor"] == 0
    steer = summary["steer"]
    assert steer["pitch_deg"] == 2.0 and steer["conforming_arc_radius_m"] == pytest.approx(9.597, abs=1e-3)
    assert steer["predicted_radius_m"] == pytest.approx(21.97, abs=0.01)
    # Down more than sideways: the gauge walks the bit sideways under its rotating lateral load (up to 1 mm
    # either way over 10 cycles), which over one cycle's 17 mm is a degree or two of the fitted line.
    assert steer["bore_pitch_deg"] > 0.5 and abs(steer["bore_yaw_deg"]) < steer["bore_pitch_deg"]
    path = np.array(summary["bore_path"])
    assert path.shape[1] == 3 and path[-1, 0] - path[0, 0] > 0.015 and path[-1, 2] < -1e-3
    assert "curvature_radius_m" in summary
    assert (tmp_path / "bore_path.png").stat().st_size > 0


@pytest.mark.unit
def test_the_scan_fits_the_radius_of_a_bored_arc_past_its_start() -> None:
    """The summary's and steer_scan's radius: a parabola past the skipped start recovers an arc's radius
    (to 0.5 % over 0.15 m of a 9 m arc), ignores a step before the skip, and a straight line is inf."""
    from bore_sim.dynamics.bore_path import parabola_radius

    s = np.linspace(0.0, 0.15, 301)
    arc = np.column_stack((9.0 * np.sin(s / 9.0), 0.0 * s, -9.0 * (1.0 - np.cos(s / 9.0))))
    assert parabola_radius(arc) == pytest.approx(9.0, rel=5e-3)
    stepped = arc.copy()
    stepped[s < 0.01, 2] += 2e-3  # the head's swing into its tilt, before the skip
    assert parabola_radius(stepped, skip=0.0155) == pytest.approx(9.0, rel=5e-3)
    line = np.column_stack((s, 0.0 * s, -0.03 * s))
    assert math.isinf(parabola_radius(line))


@pytest.mark.unit
def test_the_body_turns_per_cycle_by_the_follow_tilts_mismatch_over_the_chain() -> None:
    """L_BB = 75 + 100 + 150 + 100 + 120 + 30 mm + the two mid-strokes (20 mm) = 595 mm; the turn per
    cycle 2 s sin(beta / 2) / L_BB and its radius L_BB / (2 sin(beta / 2)), none without a follow tilt."""
    from bore_control.steering import Steer, body_turn_per_cycle, chain_length, plan_steer, transient_radius

    robot = load_robot_params()
    assert chain_length(robot) == pytest.approx(0.595, abs=1e-12)
    steer = plan_steer(robot, math.radians(2.0), 0.0)
    beta = steer.bpm_pitch
    assert body_turn_per_cycle(robot, steer, 0.01555) == pytest.approx(
        2 * 0.01555 * math.sin(beta / 2) / 0.595
    )
    assert math.degrees(body_turn_per_cycle(robot, steer, 0.01555)) == pytest.approx(0.0406, abs=1e-4)
    assert transient_radius(robot, steer) == pytest.approx(0.595 / (2 * math.sin(beta / 2)))
    assert transient_radius(robot, steer) == pytest.approx(21.96, abs=0.01)
    assert math.isinf(transient_radius(robot, Steer(steer.pitch, 0.0, 0.0, 0.0, steer.predicted_radius)))
