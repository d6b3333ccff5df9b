"""The bringup missions several test modules read: each runs once per session (``conftest.run_once``),
also when its readers run on two pytest-xdist workers.

- ``default_run``: the paper's default mission (3 cycles, 250 N, 0.2 mm/s feed, ~300 s sim), every node
  its own process: the one 3-cycle graph mission, whose bag every test of a graph bag reads;
- ``composed_run``: the quick cycle (:data:`QUICK_CYCLE`) ``--composed`` (all nodes in one process,
  still over ROS topics);
- ``steered_mission`` (test_steer_graph_e2e.py): the quick cycle steered (:data:`STEER_OPTIONS`),
  composed.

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


#: The feed of the graph tests that need a whole gait cycle but not the paper's figures (m/s): 2x the
#: mission's 0.2 mm/s drills the stroke in 47 s of sim time instead of 95 s (5473 ticks for the cycle
#: instead of 10197), and the cycle keeps the default's character: every state visited, an anchor
#: held on every tick, 17.56 mm of advancement against 16.76 mm (in-process, paper profile; the
#: load-aware gait limits the feed itself: 7585 ticks). At 0.5 mm/s the paper profile breaks the
#: anchorage invariant (45 ticks in LOCKING_BAM), at 1 mm/s the face load (340 N) slips the anchors
#: by 9.5 mm: other regimes.
QUICK_FEED_RATE = 4.0e-4
#: The bringup options of that one-cycle mission (its in-process reference: conftest's
#: ``inprocess_quick_summary``).
QUICK_CYCLE = ("--cycles", "1", "--feed-rate", f"{QUICK_FEED_RATE:g}")

#: The options of the steered quick cycle (open-loop steering, 2 deg of pitch; its in-process
#: reference: the same options of ``python -m bore_bringup.inprocess``).
STEER_OPTIONS = ("--screws", "independent", "--steer", "2,0")

#: The missions by name: their bringup options.
MISSIONS = {
    "default_mission": (),
    "composed_mission": (*QUICK_CYCLE, "--composed", "--no-plots", "--quiet"),
    # figures on (bore_path.png), no video: the video is the default mission's test
    "steered_mission": (*QUICK_CYCLE, *STEER_OPTIONS, "--composed", "--no-video", "--quiet"),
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


#: What a controller prints when its wait for the gait's activation timed out (node_common).
CONTROLLER_TIMEOUT_TEXT = "acting on SAFE_HOLD"


def lockstep_timeouts(out: Path, proc: subprocess.CompletedProcess, summary: dict[str, Any]) -> list[str]:
    """Every lockstep wait of a graph run that timed out, as text: the simulator's waits for the
    commands (``command_timeouts`` in the mission, ``command_timeout_ticks`` in the whole run) and the
    controllers' waits for the gait's activation (their log lines). A run with one is not the lockstep
    computation any more (a module was given its hold or its last command, a controller acted on
    SAFE_HOLD), so a comparison with another run means nothing; on a loaded machine it is the load."""
    causes = []
    if summary.get("command_timeouts"):
        causes.append(f"{summary['command_timeouts']} of the simulator's waits for commands in the mission")
    whole = summary.get("faults", {}).get("invariants", {}).get("command_timeout_ticks")
    if whole:
        causes.append(f"{whole} ticks of the run with a command timed out (simulator's /sim/status)")
    texts = [proc.stdout, proc.stderr]  # the composed graph's nodes log here, a node process to logs/
    texts += [f.read_text(errors="replace") for f in sorted((out / "logs").glob("*.log"))]
    lines = [ln for text in texts for ln in text.splitlines() if CONTROLLER_TIMEOUT_TEXT in ln]
    if lines:
        causes.append(f"{len(lines)} controller waits for the activation, e.g. {lines[0].strip()!r}")
    causes += record_gaps(summary)
    return causes


#: The per-tick topics of the lockstep: one message per tick each, in the bag of a run that kept up.
PER_TICK_TOPICS = tuple(
    f"/{m}/{kind}" for m in ("ehm", "dpm", "fam", "bpm", "bam") for kind in ("state", "command")
)


def record_gaps(summary: dict[str, Any]) -> list[str]:
    """Where the bag of a graph run is not one message per tick (the summary is computed from the
    bag): a per-tick topic with more or fewer messages than /sim/module_positions, or /gait/activation
    outside the bag test's n-2..n+1 (test_bringup_e2e.py). Measured once under a load of 30 on 2 cores
    (0.3x real time): 4 extra /fam/state messages and a summary off by one tick in three states."""
    counts = summary.get("run", {}).get("topic_counts") or {}
    n = counts.get("/sim/module_positions")
    if not n:
        return []
    off = {t: counts.get(t, 0) for t in PER_TICK_TOPICS if counts.get(t, 0) != n}
    activation = counts.get("/gait/activation", 0)
    if not n - 2 <= activation <= n + 1:
        off["/gait/activation"] = activation
    return [f"the bag is not one message per tick ({n} ticks): {off}"] if off else []


def assert_no_tick_timed_out(run: tuple[Path, subprocess.CompletedProcess, dict[str, Any]]) -> None:
    """The precondition of every run-to-run equality test, on a mission of :func:`bringup_mission`:
    fail with the cause (a timed-out wait, a bag that is not one message per tick), not with a
    mismatch."""
    causes = lockstep_timeouts(*run)
    assert not causes, (
        "a lockstep wait timed out or the record missed the lockstep, so this graph run's summary is not "
        "the lockstep computation and cannot equal another run's (machine load?): " + "; ".join(causes)
    )
