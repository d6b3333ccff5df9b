"""A controller killed from outside (os.kill from this test, no ``--fault``): bringup sees it die
(its "died" event, not injected), restarts it, the gait resumes, and the outage is in
``faults.outages`` like that of an injected kill. The whole graph, the quick 1-cycle mission, lockstep."""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from bringup_missions import QUICK_CYCLE

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]

VICTIM = "ehm_controller"
STARTED = re.compile(rf"^started {VICTIM}\s+pid (\d+)")


def _lines(stream, out: queue.Queue) -> None:
    for line in stream:
        out.put(line)
    out.put(None)


def test_a_controller_killed_from_outside_gets_its_outage(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = [sys.executable, "-m", "bore_bringup.bringup", "--out", str(out), *QUICK_CYCLE]
    args += ["--restart", "on-failure", "--no-plots", "--no-video", "--max-wall-time", "1500"]
    proc = subprocess.Popen(
        args,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: queue.Queue = queue.Queue()
    reader = threading.Thread(target=_lines, args=(proc.stdout, lines), daemon=True)
    reader.start()
    seen: list[str] = []
    pid = None
    killed = False
    deadline = time.monotonic() + 1500
    try:
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=5.0)
            except queue.Empty:
                continue
            if line is None:
                break
            seen.append(line)
            match = STARTED.match(line)
            if match:
                pid = int(match.group(1))
            # Kill once the mission is drilling (bringup's progress line names the state).
            if pid is not None and not killed and "| DRILLING" in line:
                os.kill(pid, signal.SIGKILL)
                killed = True
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    stderr = proc.stderr.read() if proc.stderr else ""
    detail = "".join(seen[-40:]) + stderr[-3000:]
    assert killed, f"never saw {VICTIM}'s pid and DRILLING; {detail}"
    assert code == 0, detail
    summary = json.loads((out / "summary.json").read_text())
    faults = summary["faults"]
    died = [e for e in faults["events"] if e["event"] == "died" and e["node"] == VICTIM]
    assert len(died) == 1 and died[0]["injected"] is False, faults["events"]
    assert faults["restarts"] == {VICTIM: 1}
    outage = [o for o in faults["outages"] if o["node"] == VICTIM]
    assert len(outage) == 1 and outage[0]["kill"] == "outside", faults["outages"]
    assert 0.0 < outage[0]["outage_sim_s"] < 30.0
    # The requested hold for the restart and its resume are in the summary, with their ticks.
    holds = summary["holds"]
    assert any(h["event"] == "hold" and h["cause"] == "REQUESTED" for h in holds), holds
    assert holds[-1]["event"] == "resume", holds
    assert all(a["tick"] <= b["tick"] for a, b in zip(holds, holds[1:], strict=False)), holds
    assert summary["controller"]["profile"] == "paper"
