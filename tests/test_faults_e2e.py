"""End to end: the whole graph (every node its own process, lockstep) through the quick 1-cycle mission
(bringup_missions.QUICK_CYCLE) while every control module and the gait are killed in turn, each in
the phase where it matters most, and restarted by bringup; at the same time 10 % of every command
topic and of /gait/activation are lost and the DPM controller sends NaN for 2 s of drilling.

One run per gait (module-scoped, ``--gait paper`` and ``--gait load-aware``) carries all the faults,
to keep the suite short; each test checks one property of it, for both gaits. Lockstep waits are 0.5
s (``--command-timeout``), so an outage lasts in sim time too: the simulator goes on with the dead
module's hold command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bore_common.faults import unit_hash
from bore_control.config import load_gains
from bore_control.gait import GaitState
from bore_sim.mission.bagio import read_record
from bore_sim.mission.faultcheck import resumed_tick
from bringup_missions import QUICK_CYCLE

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]

GAINS = load_gains()
DT = 1.0 / GAINS.control_rate
MODULES = ("ehm", "dpm", "fam", "bpm", "bam")
# Each module killed in the phase where it matters most, and the gait while drilling.
KILLS = (
    "kill:ehm_controller@DRILLING+3",
    "kill:gait_state_machine@DRILLING+8",
    "kill:dpm_controller@DRILLING+15",
    "kill:bam_controller@ELONGATING_BPM+0.5",  # the BAM is the only anchor
    "kill:bpm_controller@ELONGATING_BPM+0.3",  # the BPM pushes the robot on the BAM (after the resume:
    # the gait ends the phase when x_DPM + x_BPM is back, under 1 s after the BAM kill's resume)
    "kill:fam_controller@CONTRACTING_BPM+0.5",  # the FAM is the only anchor
)
DROP = 0.1
NAN_WINDOW = (25.0, 27.0)  # s of sim time, in DRILLING (0-47 s at the quick feed), away from the kills
LOSSY = (
    *(f"drop:/{m}/command={DROP}" for m in MODULES),
    f"drop:/gait/activation={DROP}",
    f"nan:/dpm/command@{NAN_WINDOW[0]:g}-{NAN_WINDOW[1]:g}",
)
SEED = 7


@pytest.fixture(scope="module", params=["paper", "load-aware"])
def fault_run(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, subprocess.CompletedProcess, dict]:
    out = tmp_path_factory.mktemp("faults") / "run"
    args = [sys.executable, "-m", "bore_bringup.bringup", "--out", str(out), *QUICK_CYCLE, "--no-plots"]
    args += ["--gait", request.param]
    args += ["--quiet", "--command-timeout", "0.5", "--fault-seed", str(SEED), "--max-wall-time", "1200"]
    for f in (*KILLS, *LOSSY):
        args += ["--fault", f]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=1500)
    detail = f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-4000:]}"
    assert (out / "summary.json").exists(), detail
    summary = json.loads((out / "summary.json").read_text())
    assert summary["gait"] == request.param
    return out, proc, summary


@pytest.fixture(scope="module")
def fault_record(fault_run: tuple) -> Any:
    """The fault run's bag, read once for the tests that look at the trajectories."""
    return read_record(fault_run[0] / "bag", DT)


def _events(summary: dict, kind: str) -> dict[str, dict]:
    """The first event of ``kind`` of each node."""
    out: dict[str, dict] = {}
    for e in summary["faults"]["events"]:
        if e["event"] == kind:
            out.setdefault(e["node"], e)
    return out


def test_every_module_and_the_gait_killed_in_turn_the_mission_completes(
    fault_run: tuple, inprocess_quick_summary: dict, inprocess_quick_load_aware_summary: dict
) -> None:
    _out, proc, s = fault_run
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert s["reached_done"] and s["cycles_completed"] == 1
    faults = s["faults"]
    timeline = "\n".join(json.dumps(e) for e in faults["events"])
    assert faults["kills_not_reached"] == [], f"{timeline}\nstderr:\n{proc.stderr[-3000:]}"
    killed = set(_events(s, "killed"))
    assert killed == {f.split(":")[1].split("@")[0] for f in KILLS}
    # one restart each; a restarted gait that never got discovered may be replaced once more
    restarts = dict(faults["restarts"])
    assert 1 <= restarts.pop("gait_state_machine", 0) <= 2, faults["restarts"]
    assert restarts == {name: 1 for name in killed if name != "gait_state_machine"}
    resumed = {e["node"] for e in faults["events"] if e["event"] == "restarted" and e["resumed"]}
    assert resumed == killed, faults["events"]
    # advancement within 10 % of the fault-free mission of the same gait
    ref = inprocess_quick_summary if s["gait"] == "paper" else inprocess_quick_load_aware_summary
    ref = ref["advancement_mm"]
    assert abs(s["advancement_mm"] - ref) <= 0.1 * ref, (s["advancement_mm"], ref)


def test_invariants_hold_through_every_fault(fault_run: tuple) -> None:
    _out, _proc, s = fault_run
    inv = s["faults"]["invariants"]
    assert inv["ticks_without_held_anchor"] == 0 and s["anchor_held_every_tick"]
    assert inv["missing_ticks"] == 0  # the bag covers the whole run, outages included
    assert inv["nonfinite_joint_states"] == 0
    assert s["body_wall_contact_ticks"] == 0


def test_outages_last_in_sim_time(fault_run: tuple) -> None:
    """The world did not wait for the restarts: the dead module was on hold for a while."""
    _out, _proc, s = fault_run
    killed = _events(s, "killed")
    restarted = {e["node"]: e for e in s["faults"]["events"] if e["event"] == "restarted" and e["resumed"]}
    outages = {n: restarted[n]["sim_time_s"] - killed[n]["sim_time_s"] for n in killed}
    assert all(o > 0.0 for o in outages.values()), outages
    assert max(outages.values()) >= 0.1, outages


def test_gait_restarted_resumes_where_it_stopped(fault_run: tuple) -> None:
    _out, _proc, s = fault_run
    died = _events(s, "died")["gait_state_machine"]
    events = s["faults"]["events"]
    back = [e for e in events if e["event"] == "restarted" and e["node"] == "gait_state_machine"]
    assert died["gait_state"] == "DRILLING" and died["cycle"] == 0
    # "resumed: DRILLING", or "not in SAFE_HOLD (DRILLING)" when an earlier request that timed out
    # on the way (the new participant was still being discovered) had resumed it already
    assert back[-1]["resumed"] and back[-1]["resume_message"].rstrip(")").endswith("DRILLING"), back


#: Ticks from the gait's last activation to the controllers' SAFE_HOLD commands: their wait for the
#: dead gait's next activation times out (activation_wait, wall time) at the first or second tick
#: after its last one (measured idle: 3 ticks). The record carries a command forward over ticks whose
#: command came too late to be recorded, and on a loaded machine the simulator's command timeouts
#: let a few ticks pass meanwhile (measured beside a suite: 11), so the bound is 0.2 s of sim time;
#: the PMs must still be stopped before the gait is back (asserted beside it).
SAFE_HOLD_WITHIN_TICKS = 20
#: Ticks from a PM's first SAFE_HOLD command to the slider at rest: the commanded stop reaches the
#: joint 3-4 ticks after it is recorded (measured: 5 ticks on, the DPM's speed is 0.3 % of its feed).
STOP_TICKS = 5
#: A PM "stands still": over the held ticks it travels less than this fraction of what it would still feeding.
STILL_FRACTION_OF_FEED = 0.1
#: A PM command counts as a move above this fraction of the drilling feed rate.
MOVING_FRACTION_OF_FEED = 0.5


def test_controllers_hold_while_the_gait_is_dead(fault_run: tuple, fault_record: Any) -> None:
    """Between the gait's death and its return: both anchors keep their force, the controllers act on
    SAFE_HOLD within a few ticks and the PMs then stand still; the outage lasts under 1 s of sim time."""
    _out, _proc, s = fault_run
    died = _events(s, "killed")["gait_state_machine"]["tick"]
    back = [e for e in s["faults"]["events"] if e["event"] == "restarted" and e["resumed"]]
    back = next(e["tick"] for e in back if e["node"] == "gait_state_machine")
    rec = fault_record
    # The restarted gait starts in SAFE_HOLD and resumes by itself at its first fresh tick
    # (resume_when_fresh), which can be long before bringup reports the restart: the outage ends
    # where the state in force leaves that SAFE_HOLD, or, when its inputs were fresh at its first
    # tick (no SAFE_HOLD published), where its first activation is in force.
    window = (rec.tick > died) & (rec.tick <= back)
    assert not rec.activation_recorded[window].all(), "no gap in the gait's activations"
    back = resumed_tick(rec, died, back, int(GaitState.SAFE_HOLD), gait_killed=True) - 1
    gait_outage = next(o for o in s["faults"]["outages"] if o["node"] == "gait_state_machine")
    assert gait_outage["outage_sim_s"] == pytest.approx((back + 1 - died) * DT)
    window = (rec.tick >= died) & (rec.tick <= back)
    assert window.sum() >= 1 and (back - died) * DT < 1.0, (died, back)
    for a in ("fam", "bam"):
        f = rec.anchors[a].normal_force[window]
        assert f.min() >= GAINS.gait.holding_force, (a, f.min())
    # The controllers act on SAFE_HOLD (PMs commanded to 0) from a few ticks after the kill on...
    ticks = rec.tick[window]
    commanded = np.stack([rec.propulsion[m].command_velocity[window] for m in ("dpm", "bpm")])
    # (a held PM's position loop (the paper profile's hold) corrects by micrometres: a command under
    # half the feed is no move; a PM still feeding commands the whole feed)
    move = MOVING_FRACTION_OF_FEED * GAINS.gait.mission_feed_rate
    moving = np.nonzero((np.abs(commanded) > move).any(axis=0))[0]
    assert moving.size == 0 or moving[-1] + 1 < ticks.size, (
        "PMs commanded to move until the gait was back",
        np.abs(commanded).max(axis=1),
    )
    held_from = int(ticks[moving[-1] + 1]) if moving.size else died
    # (counted from the gait's last activation: the kill lands some ticks after the status it was
    # judged on, and the gait runs on until then)
    gap = np.nonzero(~rec.activation_recorded & (rec.tick >= died))[0]
    last_alive = int(rec.tick[gap[0]]) - 1 if gap.size else died
    assert held_from - last_alive <= SAFE_HOLD_WITHIN_TICKS, (died, last_alive, held_from)
    # ... and the PMs stand still once the stop reached them (the DPM was feeding when the gait died).
    late = window & (rec.tick >= held_from + STOP_TICKS)
    # (measured outages 0.15-0.42 s of sim time: 15-42 ticks, held from 3 ticks after the kill; in a
    # fresh clone's suite once 20 ticks, held only from the gait's return: the stop, within its bound
    # above, came as the outage ended, and there is no held tick to look at)
    if not late.any():
        assert held_from + STOP_TICKS > back, (died, back, held_from)
        print(f"outage {died}..{back} ended before the PMs' stop (held from {held_from}): no still ticks")
        return
    # Their travel, not their speed: the servos are stiff, not rigid, and the stopped bit's face load
    # relaxing (plant.yaml face.law) moves a held DPM for a tick or two by a micrometre.
    feeding = GAINS.gait.mission_feed_rate * late.sum() * DT  # what the DPM would travel still feeding
    for m in ("dpm", "bpm"):
        x = rec.propulsion[m].position[late]
        travel = float(x.max() - x.min())
        assert travel < STILL_FRACTION_OF_FEED * feeding, (m, travel, feeding)


def test_ten_percent_of_commands_lost_are_counted(fault_run: tuple) -> None:
    _out, _proc, s = fault_run
    inv = s["faults"]["invariants"]
    n = inv["recorded_ticks"]
    assert 0.07 * 5 * n < inv["dropped_commands"] < 0.13 * 5 * n, (inv["dropped_commands"], n)


def test_nan_commands_never_reach_the_physics_and_the_module_holds(
    fault_run: tuple, fault_record: Any
) -> None:
    _out, _proc, s = fault_run
    inv = s["faults"]["invariants"]
    k0, k1 = round(NAN_WINDOW[0] / DT), round(NAN_WINDOW[1] / DT)
    # every NaN command of the window was rejected, except the ones the drop fault took first
    lost = sum(unit_hash(SEED, "/dpm/command", k) < DROP for k in range(k0, k1))
    timed_out = inv["command_timeout_ticks"]
    assert k1 - k0 - lost - timed_out <= inv["rejected_commands"] <= k1 - k0 - lost, inv
    assert inv["nonfinite_joint_states"] == 0
    rec = fault_record
    window = (rec.tick >= k0 + 1) & (rec.tick < k1)
    x = rec.propulsion["dpm"].position[window]
    # drilling feeds the DPM at 0.2 mm/s: 0.4 mm in the window without the fault; held: still
    assert np.ptp(x) < 2e-5, np.ptp(x)
