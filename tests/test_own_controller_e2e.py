"""Your own node in the mission (docs/own_controller.md): the reference controller of examples/
replaces the FAM's through bringup's --node-command and the quick 1-cycle mission
(bringup_missions.QUICK_CYCLE) reaches the default controller's advancement; a gait parameter set
while it runs is in summary.json with its tick."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from bringup_missions import QUICK_CYCLE

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "own_anchor_controller.py"


@pytest.mark.unit
def test_the_example_imports_no_project_package_but_bore_msgs() -> None:
    tree = ast.parse(EXAMPLE.read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    project = {m for m in modules if m.split(".")[0].startswith("bore_")}
    assert project == {"bore_msgs.msg"}, project


def _ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.e2e
@pytest.mark.timeout(1800)
def test_own_fam_controller_mission(tmp_path: Path, inprocess_quick_summary: dict) -> None:
    out = tmp_path / "run"
    command = f"fam_controller={sys.executable} {EXAMPLE}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "bore_bringup.bringup", *QUICK_CYCLE, "--no-plots", "--out", str(out)]
        + ["--max-wall-time", "1500", "--node-command", command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    lines: list[str] = []
    drilling = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if "DRILLING" in line:
                drilling.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        # a live change while the mission runs: a time limit the mission never reaches either way
        assert drilling.wait(1500), "".join(lines)[-3000:]
        result = _ros2("param", "set", "/gait_state_machine", "drilling_time_limit", "590.0")
        assert result.returncode == 0 and result.stdout.strip() == "Set parameter successful", result
        proc.wait(timeout=1600)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=60)
    reader.join(timeout=10)
    stderr = proc.stderr.read() if proc.stderr is not None else ""
    assert proc.returncode == 0, "".join(lines)[-3000:] + stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reached_done"] and summary["cycles_completed"] == 1
    # the same law as the default controller, written against the protocol page: the same advancement
    default = inprocess_quick_summary["advancement_mm"]
    assert summary["advancement_mm"] == pytest.approx(default, abs=0.05), (summary["advancement_mm"], default)
    node = summary["run"]["nodes"]["fam_controller"]
    assert node["executable"] == "--node-command"
    assert node["commands"][0][:2] == [sys.executable, str(EXAMPLE)]
    assert "__node:=fam_controller" in node["commands"][0] and "module:=fam" in node["commands"][0]
    assert summary["run"]["nodes"]["bam_controller"]["executable"] == "bore_control/anchor_controller"
    changes = [c for c in summary["parameter_changes"] if c["node"] == "/gait_state_machine"]
    assert [(c["name"], c["value"]) for c in changes] == [("drilling_time_limit", 590.0)], changes
    assert 0 < changes[0]["tick"] <= summary["mission_end_tick"], changes
