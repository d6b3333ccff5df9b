"""The bringup missions several test modules read: each runs once per session (``conftest.run_once``),
also when its readers run on two pytest-xdist workers.

- ``default_run``: the paper's default mission (3 cycles, 250 N, 0.2 mm/s feed, ~300 s sim);
- ``short_run``: the same with ``--cycles 1`` (~100 s sim), the graph in processes;
- ``composed_run``: ``--cycles 1 --composed`` (all nodes in one process, still over ROS topics).

The fixtures (session-scoped) are in conftest.py; this module holds what they and the tests share.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

BRINGUP = [sys.executable, "-m", "bore_bringup.bringup"]
MAX_WALL = "1500"  # s, a guard only: bringup exits 4 beyond it


#: The missions by name: their bringup options.
MISSIONS = {
    "default_mission": (),
    "short_mission": ("--cycles", "1", "--no-plots", "--quiet"),
    "composed_mission": ("--cycles", "1", "--composed", "--no-plots", "--quiet"),
}


def mission_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return env


def bringup_mission(
    tmp_path_factory: pytest.TempPathFactory, name: str
) -> tuple[Path, subprocess.CompletedProcess, dict[str, Any]]:
    """The mission ``name`` of :data:`MISSIONS`, run once per session into a folder of its own:
    (its run folder, the bringup's completed process, its summary)."""
    from conftest import run_once

    def produce(folder: Path) -> dict:
        out = folder / "run"
        proc = subprocess.run(
            [*BRINGUP, "--out", str(out), "--max-wall-time", MAX_WALL, *MISSIONS[name]],
            env=mission_env(),
            capture_output=True,
            text=True,
            timeout=float(MAX_WALL) + 120,
        )
        detail = f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
        assert (out / "summary.json").exists(), f"no summary.json; {detail}"
        (folder / "stdout.txt").write_text(proc.stdout)
        (folder / "stderr.txt").write_text(proc.stderr)
        return {"out": str(out), "args": proc.args, "returncode": proc.returncode}

    done = run_once(tmp_path_factory, name, produce)
    out = Path(done["out"])
    proc = subprocess.CompletedProcess(
        done["args"],
        done["returncode"],
        (out.parent / "stdout.txt").read_text(),
        (out.parent / "stderr.txt").read_text(),
    )
    return out, proc, json.loads((out / "summary.json").read_text())
