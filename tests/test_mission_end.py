"""Issue 12: every mission ends. A mission the soil cannot complete stops in SAFE_HOLD (exit 6,
``stopped_reason``), a run with a tick without a held anchor exits 7 and says so first, a
configuration that can never work is refused (exit 2). Very short in-process missions only."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from bore_bringup.inprocess import (
    EXIT_ANCHORAGE,
    EXIT_DONE,
    EXIT_NOT_DONE,
    EXIT_STOPPED,
    exit_code,
    run_mission,
)
from bore_bringup.summary import compute_summary, format_table
from bore_control.config import GAINS_ENV, GAINS_FILE, load_gains, read_yaml, with_overrides

from tests.test_summary import synthetic

pytestmark = pytest.mark.unit

INPROCESS = [sys.executable, "-m", "bore_bringup.inprocess"]
# The pads start pressed at 250 N (``initial_pad_force``; by default they would start at the anchoring
# force); 400 N + 0.2 s of dwell cannot come within 0.25 s.
# Shorter than the pads need from 250 N to 387.5 N at the motor's top speed (about 0.5 mm at
# 9.9 mm/s: some 0.05 s), so ENGAGING cannot end in time.
SHORT = {"engaging_time_limit": 0.03}
START_FORCE = 250.0


@pytest.mark.mission
def test_mission_that_cannot_complete_stops_with_its_reason() -> None:
    gains = with_overrides(load_gains(), gait__engaging_time_limit=SHORT["engaging_time_limit"])
    res = run_mission(max_sim_time=5.0, gains=gains, anchoring_force=400.0, initial_pad_force=START_FORCE)
    assert res.stopped and not res.reached_done
    # The paper's gait: anchored when the pads reach the force (no dwell named in the reason).
    assert res.stopped_reason.startswith("ENGAGING: FAM and BAM pads not all >= 387.5 N within"), (
        res.stopped_reason
    )
    assert "within the time limit of 0.03 s" in res.stopped_reason
    assert res.ticks < 40  # within the state's limit, not max_sim_time
    s = compute_summary(res.record, holding_force=200.0, cycles_target=3, stopped_reason=res.stopped_reason)
    assert s["stopped_reason"] == res.stopped_reason and s["anchor_held_every_tick"]
    assert exit_code(res.reached_done, res.stopped, s) == EXIT_STOPPED
    assert "stopped" in format_table(s) and res.stopped_reason in format_table(s)


@pytest.mark.e2e
def test_inprocess_command_exits_6_with_stopped_reason(tmp_path: Path) -> None:
    gains = read_yaml(GAINS_FILE)
    gains["gait"].update(SHORT)
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump(gains))
    env = {**__import__("os").environ, GAINS_ENV: str(tmp_path / "gains.yaml")}
    out = tmp_path / "run"
    proc = subprocess.run(
        [*INPROCESS, "--out", str(out), "--anchoring-force", "400", "--initial-pad-force", str(START_FORCE)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == EXIT_STOPPED, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped_reason"].startswith("ENGAGING: "), summary["stopped_reason"]
    assert not summary["reached_done"]


@pytest.mark.mission
def test_inprocess_command_refuses_a_configuration_that_cannot_work(tmp_path: Path) -> None:
    proc = subprocess.run(
        [*INPROCESS, "--out", str(tmp_path / "run"), "--anchoring-force", "150"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert (
        "refusing to start" in proc.stderr and "gait.anchoring_force = 150.0: must be at least" in proc.stderr
    )
    assert not (tmp_path / "run" / "summary.json").exists()


def test_a_tick_without_held_anchor_exits_7_and_the_table_says_so_first() -> None:
    # The BAM weak at the first tick of ELONGATING_BPM, while the FAM is released (test_summary).
    rec = synthetic(cycles=1, weak_tick=5 + 10 + 20 + 3).build()
    s = compute_summary(rec, holding_force=200.0, cycles_target=1, stopped_reason="")
    assert s["reached_done"] and not s["anchor_held_every_tick"] and s["anchorage_invariant_broken"]
    assert exit_code(True, False, s) == EXIT_ANCHORAGE
    assert exit_code(False, True, s) == EXIT_ANCHORAGE  # worse than a stop
    first = format_table(s).splitlines()[0]
    assert first.startswith("ANCHORAGE INVARIANT BROKEN: ") and "ticks without a held anchor" in first
    good = compute_summary(
        synthetic(cycles=1).build(), holding_force=200.0, cycles_target=1, stopped_reason=""
    )
    assert not good["anchorage_invariant_broken"] and good["stopped_reason"] == ""
    assert exit_code(True, False, good) == EXIT_DONE
    assert exit_code(False, False, good) == EXIT_NOT_DONE
    assert format_table(good).splitlines()[0] == "Mission summary"


@pytest.mark.e2e
def test_bringup_stops_in_safe_hold_with_exit_6(spawn, ros_env, tmp_path: Path) -> None:
    # The whole graph, a mission the gait gives up on at once: bringup stops (does not wait for the
    # wall-time guard) and records the gait's reason.
    gains = read_yaml(GAINS_FILE)
    gains["gait"].update(SHORT)
    gains_file = tmp_path / "gains.yaml"
    gains_file.write_text(yaml.safe_dump(gains))
    out = tmp_path / "run"
    proc = spawn(
        sys.executable,
        "-m",
        "bore_bringup.bringup",
        "--out",
        str(out),
        "--quiet",
        "--no-plots",
        "--max-wall-time",
        "150",
        "--gains-config",
        str(gains_file),
        "--anchoring-force",
        "400",
        "-p",
        f"simulator:initial_pad_force:={START_FORCE}",
        name="bringup",
    )
    code = proc.wait(timeout=240)
    text = proc.output()
    assert code == 6, f"exit {code}:\n{text}"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped_reason"].startswith("ENGAGING: FAM and BAM pads not all >= 387.5 N"), summary
    assert summary["run"]["exit_code"] == 6 and not summary["reached_done"]
    assert "mission stopped in SAFE_HOLD (TIME_LIMIT): ENGAGING: " in text, text
    assert summary["holds"][-1]["cause"] == "TIME_LIMIT", summary["holds"]


def test_sweep_point_records_the_gaits_stop_reason(monkeypatch) -> None:
    import dataclasses

    from bore_bringup import inprocess
    from bore_bringup.inprocess import InProcessResult
    from bore_control.config import load_robot_params
    from bore_sim.plant import load_plant_params
    from bore_tools.sweep.runner import _run_inprocess

    reason = "LOCKING_FAM: FAM pads not both >= 237.5 N for 0.2 s within the time limit of 30 s (held 1/2 N)"
    cut = synthetic(cycles=1).build()
    cut = cut.slice(cut.n // 2)  # a mission that never got to DONE

    def stopped(**kw):  # as run_mission: the parameters it ran with
        return InProcessResult(cut, 0.1, cut.n, False, reason, True, parameters=(kw["robot"], kw["gains"]))

    monkeypatch.setattr(inprocess, "run_mission", stopped)
    spec = {
        "robot": dataclasses.asdict(load_robot_params()),
        "gains": dataclasses.asdict(load_gains()),
        "plant": dataclasses.asdict(load_plant_params()),
        "max_sim_time": 5.0,
    }
    assert _run_inprocess(spec)["stopped_reason"] == reason


@pytest.mark.mission
def test_the_sim_time_bound_scales_with_the_cycles() -> None:
    """The in-process loop's bound: 2000 s up to the default 3 cycles (every former run's), then the same
    time per cycle, so a 30-cycle steered run is not cut at cycle 24; past it the run's named stop."""
    from bore_bringup.inprocess import DEFAULT_MAX_SIM_TIME, MAX_SIM_TIME_PER_CYCLE, max_sim_time_for

    assert [max_sim_time_for(c) for c in (1, 2, 3)] == [DEFAULT_MAX_SIM_TIME] * 3
    assert max_sim_time_for(30) == pytest.approx(20000.0)
    assert max_sim_time_for(4) == pytest.approx(4 * MAX_SIM_TIME_PER_CYCLE)
    # A cycle of the steered mission takes 85 s (853 s for 10), the paper's feed about 450 s: both within it.
    assert MAX_SIM_TIME_PER_CYCLE > 450.0
    res = run_mission(max_sim_time=0.5, cycles=30)
    assert not res.reached_done and res.stopped_reason.startswith("max_sim_time 0.5 s reached in state")
