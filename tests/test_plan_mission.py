"""Missions along a bore plan: the refusals (exit 2, the segment and the limit named), the per-cycle
follower, the tracking measure, the cycle and time budget, and a short planned mission in-process."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from bore_bringup import inprocess
from bore_bringup.plan_mission import (
    PlanSetup,
    cycles_for_plan,
    plan_errors,
    plan_max_sim_time,
    setup_problems,
)
from bore_control.config import load_gains
from bore_control.gait import GaitStateMachine
from bore_control.plan import load_plan, plan_from_dict
from bore_control.plan_steering import (
    DEFAULT_MAX_TILT,
    DRILLING,
    ELONGATING_BPM,
    LOCKING_FAM,
    PlanFollower,
    robot_limits,
    smallest_radius,
)
from bore_description.params import load_robot_params, with_overrides

ROOT = Path(__file__).resolve().parents[1]
PLANS = ROOT / "docs" / "plans"
ROBOT = with_overrides(load_robot_params(), dpm__screws="independent", bpm__screws="independent")
QUICK_FEED_RATE = 4.0e-4  # bringup_missions.QUICK_FEED_RATE: the suite's quick cycle


def straight(length: float) -> dict:
    return {
        "units": {"length": "m", "angle": "deg"},
        "start": {"position": [0.0, 0.0, 0.0], "azimuth": 0.0, "elevation": 0.0},
        "segments": [{"straight": {"length": length}}],
    }


@pytest.mark.unit
def test_the_smallest_radius_follows_from_the_tilt_limit() -> None:
    """tilt = (d + L) / R with d + L = 0.335 m: 3 deg follows 6.4 m, and a tilt beyond 0.8 of the
    EHM's 7.5 deg of clearance is refused."""
    assert smallest_radius(ROBOT) == pytest.approx(0.335 / DEFAULT_MAX_TILT)
    assert smallest_radius(ROBOT, math.radians(6.0)) == pytest.approx(0.335 / math.radians(6.0))
    with pytest.raises(ValueError, match=r"max tilt = 7 deg: out of range, valid range \(0, 6.01\] deg"):
        robot_limits(ROBOT, math.radians(7.0))


@pytest.mark.unit
@pytest.mark.parametrize("name", ["arc_r2m_30deg", "s_bend", "climb_5deg"])
def test_a_plan_tighter_than_the_steering_follows_is_refused_naming_the_segment(name: str) -> None:
    (problem, *_) = setup_problems(PlanSetup(load_plan(PLANS / f"{name}.yaml"), name), ROBOT)
    assert problem.startswith("segment 1 (arc): radius 2 m needs a head tilt of 9.6 deg")
    assert "max tilt of 3 deg" in problem and "smallest radius it follows is 6.4 m" in problem


@pytest.mark.unit
def test_the_other_refusals_name_their_rule() -> None:
    plan = plan_from_dict(straight(0.1))
    assert setup_problems(PlanSetup(plan, "p"), ROBOT) == []
    (coupled, *_) = setup_problems(PlanSetup(plan, "p"), load_robot_params())
    assert "--plan needs independent screws: dpm.screws = 'coupled'" in coupled
    (limit,) = setup_problems(PlanSetup(plan, "p", tracking_limit=0.0), ROBOT)
    assert "tracking limit = 0.0 m" in limit
    (tilt,) = setup_problems(PlanSetup(plan, "p", max_tilt=math.radians(9.0)), ROBOT)
    assert "max tilt = 9 deg" in tilt
    moved = straight(0.1)
    moved["start"]["position"] = [0.1, 0.0, 0.0]
    moved["start"]["azimuth"] = 5.0
    problems = setup_problems(PlanSetup(plan_from_dict(moved), "p"), ROBOT)
    assert any("start.position = [0.1, 0.0, 0.0]: must be [0, 0, 0]" in p for p in problems)
    assert any("start.azimuth, start.elevation: must be 0" in p for p in problems)


@pytest.mark.unit
def test_the_command_line_refuses_bad_plan_options(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Checked before any mission starts (exit 2): a plan file beyond the parser's limits (segment and
    range named), --true-pose without a plan, --plan with --steer."""
    bad = tmp_path / "tight.yaml"
    bad.write_text(
        "units: {length: m, angle: deg}\nstart: {position: [0, 0, 0], azimuth: 0, elevation: 0}\n"
        "segments:\n  - arc: {radius: 0.5, angle: 10, axis: [0, 0, 1]}\n"
    )
    out = tmp_path / "out"
    assert inprocess.main(["--out", str(out), "--plan", str(bad)]) == inprocess.EXIT_BAD_PARAMETERS
    assert "segment 0 (arc).radius = 0.5: out of range, valid range [1, inf)" in capsys.readouterr().err
    assert inprocess.main(["--out", str(out), "--true-pose"]) == inprocess.EXIT_BAD_PARAMETERS
    assert "need --plan FILE" in capsys.readouterr().err
    plan = str(PLANS / "straight_1m.yaml")
    assert inprocess.main(["--out", str(out), "--plan", plan, "--steer", "1,0"]) == 2
    assert "--plan and --steer exclude each other" in capsys.readouterr().err


@pytest.mark.unit
def test_the_tracking_error_is_measured_in_the_plans_frame() -> None:
    """Points 5 mm left of and 3 mm below a straight plan, and 4 mm outside a left arc's circle."""
    s, lateral, vertical = plan_errors(plan_from_dict(straight(1.0)), [[0.3, 0.005, -0.003], [0.6, 0.0, 0.0]])
    assert s == pytest.approx([0.3, 0.6], abs=1e-3)
    assert lateral == pytest.approx([0.005, 0.0], abs=1e-9)
    assert vertical == pytest.approx([-0.003, 0.0], abs=1e-9)
    arc = straight(0.1)
    arc["segments"] = [{"arc": {"radius": 2.0, "angle": 20.0, "axis": [0, 0, 1]}}]
    phi = 0.1  # rad along the arc: the circle's centre is (0, 2); 4 mm outside is to the right
    point = [(2.004) * math.sin(phi), 2.0 - 2.004 * math.cos(phi), 0.0]
    s, lateral, vertical = plan_errors(plan_from_dict(arc), [point])
    assert s[0] == pytest.approx(2.0 * phi, abs=1e-3)
    assert lateral[0] == pytest.approx(-0.004, abs=2e-6) and vertical[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.unit
def test_the_follower_steers_at_drilling_follows_with_the_bpm_and_finishes_near_the_end() -> None:
    follower = PlanFollower(ROBOT, plan_from_dict(straight(0.1)), robot_limits(ROBOT))
    follower.set_stroke(0.0137)
    on_plan = follower.on_state(DRILLING, [0.02, 0.0, 0.0], np.eye(3))
    assert on_plan.dpm_tilt == (0.0, 0.0) and on_plan.command is not None
    left = follower.on_state(DRILLING, [0.04, 0.003, 0.0], np.eye(3))  # 3 mm left: turn right
    assert left.dpm_tilt[1] < 0.0 and left.dpm_tilt[0] == pytest.approx(0.0, abs=1e-12)
    follow = follower.on_state(ELONGATING_BPM, [0.04, 0.003, 0.0], np.eye(3))
    assert follow.bpm_tilt[1] == pytest.approx(left.dpm_tilt[1] * 0.260 / 0.335)
    assert not follower.on_state(LOCKING_FAM, [0.09, 0.0, 0.0], np.eye(3)).finish  # 10 mm short
    assert follower.on_state(LOCKING_FAM, [0.094, 0.0, 0.0], np.eye(3)).finish  # within half a stroke


@pytest.mark.unit
def test_the_gait_finishes_after_the_cycle_under_way() -> None:
    gait = GaitStateMachine(load_robot_params(), load_gains())
    assert gait.cycles == load_gains().gait.cycles
    gait.cycle = 1
    gait.finish_after_cycle()
    assert gait.cycles == 2
    gait.start()
    assert gait.cycles == load_gains().gait.cycles  # a new mission has the file's count again


@pytest.mark.unit
def test_the_cycles_and_the_time_a_plan_may_take() -> None:
    assert cycles_for_plan(1.0, 0.0137) == math.ceil(1.5 * 1.0 / 0.0137) + 1
    assert cycles_for_plan(1.0, 0.0137, cap=5) == 5
    g = load_gains().gait
    per_cycle = (
        g.drilling_time_limit
        + g.elongating_bpm_time_limit
        + g.locking_fam_time_limit
        + g.contracting_bpm_time_limit
        + g.locking_bam_time_limit
    )
    assert plan_max_sim_time(load_gains(), 110) == pytest.approx(
        g.engaging_time_limit + 110 * per_cycle + 1.0
    )
    assert plan_max_sim_time(load_gains(), 110) > 2000.0  # the loop's default would stop a long plan


@pytest.mark.mission
def test_a_robot_level_refusal_exits_2_before_the_start(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    code = inprocess.main(["--out", str(tmp_path), "--plan", str(PLANS / "arc_r2m_30deg.yaml")])
    assert code == inprocess.EXIT_BAD_PARAMETERS
    err = capsys.readouterr().err
    assert "segment 1 (arc): radius 2 m needs a head tilt of 9.6 deg" in err
    assert not (tmp_path / "summary.json").exists()


@pytest.mark.mission
@pytest.mark.parametrize("true_pose", [True, False], ids=["true-pose", "estimate"])
def test_a_short_planned_mission_ends_done_at_the_plans_end(tmp_path: Path, true_pose: bool) -> None:
    """A 10 mm straight plan on the suite's quick feed: one cycle reaches its end (DONE, exit 0), the
    anchorage invariant holds on every tick, and the summary carries the plan's measures: the true
    bore within 1 mm of the axis, the final position within a cycle's stroke of the plan's end, the
    estimate's error with its sigma."""
    plan = tmp_path / "short.yaml"
    plan.write_text(json.dumps(straight(0.01)))
    out = tmp_path / "out"
    args = ["--out", str(out), "--plan", str(plan), "--feed-rate", f"{QUICK_FEED_RATE:g}", "--quiet"]
    code = inprocess.main([*args, "--true-pose"] if true_pose else args)
    summary = json.loads((out / "summary.json").read_text())
    assert code == inprocess.EXIT_DONE, summary["stopped_reason"]
    assert summary["reached_done"] and summary["cycles_completed"] == 1
    assert summary["anchor_held_every_tick"]
    p = summary["plan"]
    assert p["end_reached"] and p["steered_on"] == ("true pose" if true_pose else "estimate")
    assert p["length_m"] == 0.01 and p["cycles_steered"] == 1
    tracking = summary["tracking_error_mm"]
    assert set(tracking) == {"lateral_max", "lateral_rms", "vertical_max", "vertical_rms"}
    assert 0.0 <= tracking["lateral_rms"] <= tracking["lateral_max"] < 1.0
    assert 0.0 <= tracking["vertical_rms"] <= tracking["vertical_max"] < 1.0
    assert summary["final_position_error_mm"] < 0.5 * 20.0
    est = summary["estimate_error_mm"]
    assert {"position", "along", "lateral", "vertical", "sigma_lateral", "sigma_vertical"} <= set(est)
    assert est["sigma_lateral"] > 0.0 and isinstance(est["within_2_sigma"], bool)


@pytest.mark.unit
def test_a_sweep_varies_the_imu_keys_along_a_plan(tmp_path: Path) -> None:
    """plant.yaml's imu keys are sweep keys; a study's plan: applies to every point (its file relative
    to the study), and a plan the robot cannot follow, or a bad plan key, is refused with the reason."""
    from bore_tools.sweep.study import StudyError, load_study

    study_file = tmp_path / "study.yaml"
    study_file.write_text(
        f"plan: {{file: {PLANS / 'straight_1m.yaml'}, true_pose: false}}\n"
        "grid:\n  imu.gyro_initial_bias: [0.0, 4.8e-5, 1e-4]\n  imu.seed: [1, 2]\n"
    )
    study = load_study(study_file)
    assert len(study.points) == 6 and study.keys == ["imu.gyro_initial_bias", "imu.seed"]
    assert study.plan["file"] == str((PLANS / "straight_1m.yaml").resolve())
    assert study.plan["true_pose"] is False and study.plan["max_tilt_deg"] == 3.0
    assert (
        study.points[1].plant["imu"]["gyro_initial_bias"] == 0.0 and study.points[1].plant["imu"]["seed"] == 2
    )
    assert len({p.key("inprocess", 2000.0) for p in study.points}) == 6
    study_file.write_text(
        f"plan: {{file: {PLANS / 'arc_r2m_30deg.yaml'}, spin: 1}}\ngrid:\n  imu.gyro_noise_density: [-1.0]\n"
    )
    with pytest.raises(StudyError) as exc:
        load_study(study_file)
    text = str(exc.value)
    assert "plan.spin: unknown key" in text
    assert "segment 1 (arc): radius 2 m needs a head tilt of 9.6 deg" in text
    assert "imu.gyro_noise_density = -1.0" in text


@pytest.mark.unit
def test_bringup_plan_adds_three_nodes_and_the_run_files_changes() -> None:
    """``bringup --plan``: independent screws in the run's robot file, the stroke ends moved in for the
    3 deg the steering may ask, the plan's cycles (``--cycles`` caps them), the swept bore; bore_plan,
    bore_estimator (at the start pose of the run's world) and steering_controller in the graph; a plan
    the robot cannot follow refused as in-process."""
    from bore_bringup.graph import node_specs
    from bore_bringup.options import MissionConfig

    cfg = MissionConfig(plan=str(PLANS / "straight_1m.yaml"))
    assert cfg.robot_overrides() == {"dpm__screws": "independent", "bpm__screws": "independent"}
    assert cfg.steer_plant_overrides() == {"tunnel__model": "swept"}
    setup, changes, stroke, problems = cfg.plan_setup()
    assert problems == [] and setup.plan.length == 1.0
    assert stroke == pytest.approx(0.020 - 2 * changes["gait__pm_safety_threshold"])
    assert changes["gait__cycles"] == cycles_for_plan(1.0, stroke)
    assert MissionConfig(plan=str(PLANS / "straight_1m.yaml"), cycles=4).plan_setup()[1]["gait__cycles"] == 4
    specs = {s.name: s for s in node_specs(cfg)}
    assert {"bore_plan", "bore_estimator", "steering_controller"} <= set(specs)
    est, steering = specs["bore_estimator"].parameters, specs["steering_controller"].parameters
    assert est["initial_x"] == steering["bore_start_x"] > 0.0 and abs(est["initial_y"]) < 1e-3
    assert steering["drilling_stroke"] == pytest.approx(stroke) and steering["max_tilt"] == DEFAULT_MAX_TILT
    (refused,) = MissionConfig(plan=str(PLANS / "s_bend.yaml")).validate()[:1]
    assert "segment 1 (arc): radius 2 m needs a head tilt of 9.6 deg" in refused
    steer_too = MissionConfig(plan=str(PLANS / "straight_1m.yaml"), steer=(1.0, 0.0)).validate()
    assert any("--plan and --steer exclude each other" in p for p in steer_too)


@pytest.mark.mission
def test_a_plan_cut_short_by_the_cycle_cap_is_not_done(tmp_path: Path) -> None:
    """--cycles 1 on a 0.1 m plan: the gait ends its one cycle, the plan's end is 80 mm away: exit 1,
    reached_done false and the reason names the cap and the s reached."""
    plan = tmp_path / "long.yaml"
    plan.write_text(json.dumps(straight(0.1)))
    out = tmp_path / "out"
    args = ["--out", str(out), "--plan", str(plan), "--cycles", "1", "--true-pose", "--quiet"]
    code = inprocess.main([*args, "--feed-rate", f"{QUICK_FEED_RATE:g}"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == inprocess.EXIT_NOT_DONE
    assert not summary["reached_done"] and not summary["plan"]["end_reached"]
    assert summary["stopped_reason"].startswith("the cycle cap (1 cycles) reached short of the plan's end")
