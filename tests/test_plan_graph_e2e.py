"""End to end: one short planned mission through the graph (``bringup --plan``: bore_plan,
bore_estimator and steering_controller beside the seven nodes, every node its own process) ends as
the in-process one does: DONE after the same cycles, the same bore to a tenth of a millimetre.

Not to the bit: in the graph the steering reads the estimate and the tilts reach the PMs' controllers
as messages, outside the lockstep barrier, so a tilt may apply a tick later than in-process."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from bore_bringup import inprocess
from bringup_missions import BRINGUP, QUICK_FEED_RATE, mission_env

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]


def test_a_planned_mission_through_the_graph_equals_the_in_process_one(tmp_path: Path) -> None:
    plan = tmp_path / "short.yaml"
    plan.write_text(
        "units: {length: m, angle: deg}\nstart: {position: [0, 0, 0], azimuth: 0, elevation: 0}\n"
        "segments:\n  - straight: {length: 0.01}\n"
    )
    options = ["--plan", str(plan), "--feed-rate", f"{QUICK_FEED_RATE:g}", "--quiet"]
    graph_out = tmp_path / "graph"
    proc = subprocess.run(
        [*BRINGUP, *options, "--out", str(graph_out), "--no-plots"],
        env=mission_env(),
        capture_output=True,
        text=True,
        timeout=1700,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    graph = json.loads((graph_out / "summary.json").read_text())
    local_out = tmp_path / "inprocess"
    assert inprocess.main([*options, "--out", str(local_out)]) == inprocess.EXIT_DONE
    local = json.loads((local_out / "summary.json").read_text())
    assert graph["reached_done"] and local["reached_done"]
    assert graph["cycles_completed"] == local["cycles_completed"] == 1
    assert graph["anchor_held_every_tick"] and local["anchor_held_every_tick"]
    assert graph["advancement_mm"] == pytest.approx(local["advancement_mm"], abs=0.1)
    for key in ("lateral_max", "vertical_max"):
        assert graph["tracking_error_mm"][key] == pytest.approx(local["tracking_error_mm"][key], abs=0.1)
    assert graph["final_position_error_mm"] == pytest.approx(local["final_position_error_mm"], abs=0.1)
    assert graph["plan"]["length_m"] == local["plan"]["length_m"] == 0.01
