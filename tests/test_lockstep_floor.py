"""The lockstep graph's middleware floor (bore_sim.lockstep_floor): the model runs its ticks through
eight processes and reports every process's CPU; bad input is refused by name."""

from __future__ import annotations

import subprocess

import pytest
from bore_sim.lockstep_floor import MODULES, run_floor

pytestmark = pytest.mark.ros


def test_the_model_runs_its_ticks_and_reports_every_process() -> None:
    figures = run_floor(ticks=200, recorder=True, timeout=120.0)
    assert figures["ticks"] == 200 and figures["recorder"] is True
    expected = {"simulator", "gait_state_machine", "recorder", *(f"{m}_controller" for m in MODULES)}
    cpu = figures["cpu_ms_per_tick"]
    assert set(cpu) == expected
    # every process took part: each spent CPU on its messages, the simulator at least on its own
    assert all(v > 0.0 for v in cpu.values()), cpu
    assert figures["cpu_ms_per_tick_total"] == pytest.approx(sum(cpu.values()), abs=1e-2)
    assert figures["wall_ms_per_tick"] > 0.0
    assert figures["real_time_factor"] == pytest.approx(10.0 / figures["wall_ms_per_tick"], rel=0.01)


def test_without_the_recorder_seven_processes() -> None:
    figures = run_floor(ticks=50, recorder=False, timeout=120.0)
    assert "recorder" not in figures["cpu_ms_per_tick"] and len(figures["cpu_ms_per_tick"]) == 7


def test_a_tick_count_below_one_is_refused() -> None:
    proc = subprocess.run(
        ["ros2", "run", "bore_sim", "lockstep_floor", "--ticks", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "--ticks 0: out of range, valid range [1, inf)" in proc.stderr
