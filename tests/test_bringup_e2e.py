"""End to end: the bringup runs the whole graph (every node its own process, lockstep): the paper's
default mission, and a graph stopped by SIGTERM or by a killed node.

The default mission (``default_run``: conftest.py, bringup_missions.py) runs once per session; the
1-cycle missions' tests are in test_bringup_one_cycle_e2e.py, with the determinism check that the
first cycle of the default mission equals the short mission's only cycle.

Body-wall contacts: the default mission must have none (bound 0): the robot hangs on its pads
and at least one anchor holds at every tick.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bore_sim.mission.bagio import read_record, topic_counts
from bore_sim.mission.recorder import KNOWN_TOPICS
from bringup_missions import BRINGUP

# A mission's setup (its module fixture) can outlast `make test`'s 600 s per-test timeout on a loaded
# 2-core machine (the default mission is ~300 s sim at ~1x real time there).
pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]

BODY_WALL_CONTACT_BOUND = 0
STATE_TOPICS = ("/ehm/state", "/dpm/state", "/fam/state", "/bpm/state", "/bam/state")


def test_default_mission_reaches_done(default_run: tuple) -> None:
    out, proc, s = default_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["reached_done"] is True
    assert s["cycles_completed"] == 3 == s["cycles_target"]
    assert s["advancement_mm"] > 0
    assert len(s["advancement_per_cycle_mm"]) == 3
    for a in s["advancement_per_cycle_mm"]:
        assert 0 < a <= 20.0
    assert s["anchor_held_every_tick"] is True, s["ticks_without_held_anchor"]
    assert s["holding_force_n"] == 200.0
    assert s["body_wall_contact_ticks"] <= BODY_WALL_CONTACT_BOUND
    assert s["command_timeouts"] == 0
    for key in ("slip_mm", "peak_pad_force_n", "time_in_state_s", "sim_time_s", "wall_time_s"):
        assert key in s
    assert set(s["peak_pad_force_n"]) == {"fam_right", "fam_left", "bam_right", "bam_left"}
    # The table and the folder are printed; the figures are written.
    assert "Mission summary" in proc.stdout and str(out.resolve()) in proc.stdout
    for png in ("module_positions.png", "anchors.png", "propulsion.png", "drill.png"):
        assert (out / png).stat().st_size > 10_000
    # The mission video (GIF where imageio-ffmpeg is not installed), one frame per 2.5 s of sim time.
    videos = [p for p in (out / "mission.mp4", out / "mission.gif") if p.exists()]
    assert videos and videos[0].stat().st_size > 10_000, sorted(p.name for p in out.iterdir())
    if videos[0].suffix == ".gif":
        from PIL import Image

        with Image.open(videos[0]) as gif:
            frames = gif.n_frames
        ticks = s["mission_end_tick"] + 1
        assert abs(frames - (ticks * 0.01 / 2.5 + 1)) <= 2, (frames, ticks)


def test_default_mission_bag(default_run: tuple) -> None:
    out, _proc, s = default_run
    counts = topic_counts(out / "bag")
    for topic in KNOWN_TOPICS:
        assert counts.get(topic, 0) > 0, f"{topic} not recorded"
    # One message per tick on every per-tick topic of the simulator, from tick 0 on, none lost, and
    # one answer to each from every controller: bringup pauses the world and lets the record settle
    # before it stops a node (Bringup.end_world), so no topic's record is cut short.
    rec = read_record(out / "bag", dt=0.01)
    n = counts["/sim/module_positions"]
    assert int(rec.tick[0]) == 0 and rec.n == n
    for topic in (*STATE_TOPICS, "/joint_states", "/sim/status"):
        assert counts[topic] == n, (topic, counts[topic], n)
    for m in ("ehm", "dpm", "fam", "bpm", "bam"):
        assert counts[f"/{m}/command"] == n, (m, counts[f"/{m}/command"], n)
    assert np.isfinite(rec.drill.command_velocity).all()  # /ehm/command in the record, every tick
    # every command the simulator acted on is in the bag
    assert s["faults"]["invariants"]["unrecorded_commands"] == dict.fromkeys(
        ("ehm", "dpm", "fam", "bpm", "bam"), 0
    )
    # The gait steps once per tick (plus nothing else on /gait/activation but a pause).
    assert n - 2 <= counts["/gait/activation"] <= n + 1
    # Best effort by design: a recorder starved by other load loses some (98.7 % kept at a load of 8
    # to 15 on 2 cores); most of it must still be there.
    assert counts["/clock"] >= 0.9 * n
    assert s["ticks"] <= n


# --------------------------------------------------------------------------- stopping


def _started_pids(output: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started (\S+)\s+pid (\d+)", output)}


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_gone(pids: list[int], timeout: float = 20.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def test_sigterm_leaves_no_process(spawn: Any, tmp_path: Path) -> None:
    b = spawn(*BRINGUP, "--out", str(tmp_path / "run"), "--cycles", "1", "--no-plots", name="bringup")
    assert b.wait_for_output("running the mission", timeout=180), b.output()[-3000:]
    pids = _started_pids(b.output())
    assert len(pids) == 7, pids
    time.sleep(2.0)
    os.kill(b.pid, signal.SIGTERM)  # the bringup process only: it must stop its nodes itself
    assert b.wait(timeout=60) == 128 + signal.SIGTERM
    assert _wait_gone(list(pids.values())) == []
    assert "interrupted by SIGTERM" in b.output()
    assert (tmp_path / "run" / "bag" / "metadata.yaml").exists()  # the bag was closed properly


def test_killed_node_is_named_and_exit_is_non_zero(spawn: Any, tmp_path: Path) -> None:
    b = spawn(*BRINGUP, "--out", str(tmp_path / "run"), "--cycles", "1", "--no-plots", name="bringup")
    assert b.wait_for_output("running the mission", timeout=180), b.output()[-3000:]
    pids = _started_pids(b.output())
    time.sleep(2.0)
    os.kill(pids["fam_controller"], signal.SIGKILL)
    code = b.wait(timeout=60)
    out = b.output()
    assert code == 3, out[-3000:]
    assert "node fam_controller" in out and "SIGKILL" in out
    assert "/gait/pause" in out  # SAFE_HOLD was requested
    assert _wait_gone(list(pids.values())) == []
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["run"]["died"]["node"] == "fam_controller"
