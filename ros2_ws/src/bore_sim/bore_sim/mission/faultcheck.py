"""The invariants a run must keep whatever fails, read back from its bag.

- ``missing_ticks``: ticks of the simulation absent from the bag between its first and last
  (the bag must cover the whole run, outages included);
- ``nonfinite_joint_states``: /joint_states messages holding NaN or inf (nothing non-finite may
  reach the physics; the simulator rejects such commands, so its state stays finite);
- ``unrecorded_commands``: per module, the ticks whose command the simulator had (lockstep: the
  module is not among the status's timed-out modules of that wait) but the bag has not. A recorder
  that fell behind, or a controller killed before the recorder took its last commands, leaves such
  a gap: the bag then understates what the robot was told to do;
- ``ticks_without_held_anchor``: added by the caller from the summary.

And what the simulator counted: commands rejected (NaN/inf or wrong names), lost to an injected
drop, ticks with a timed-out module.

:func:`outages`: how long each killed node kept the mission from going on, in sim time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from bore_description.params import MODULES
from rosbags.rosbag2 import Reader

from bore_sim.mission.bagio import make_typestore
from bore_sim.mission.cdr_columns import decode_columns

COMMAND_TOPICS = {f"/{m}/command": m for m in MODULES}
MODE_LOCKSTEP = 0  # SimStatus.MODE_LOCKSTEP


def unrecorded_commands(waits: dict[int, set[str]], commanded: dict[str, set[int]]) -> dict[str, int]:
    """Per module, the lockstep ticks whose command the simulator had but the bag has not.

    ``waits``: tick k -> the modules that timed out in the wait for the commands of tick k (the
    status of tick k+1 reports them); ``commanded``: module -> the ticks of its recorded commands.
    """
    return {m: sum(1 for k, out in waits.items() if m not in out and k not in commanded[m]) for m in MODULES}


def fault_invariants(bag: str | Path, rec: Any) -> dict[str, Any]:
    ticks = np.unique(np.asarray(rec.tick, dtype=np.int64)) if rec.n else np.zeros(0, np.int64)
    missing = int(ticks[-1] - ticks[0] + 1 - ticks.size) if ticks.size else 0
    store = make_typestore()
    nonfinite = 0
    last_status: Any = None
    waits: dict[int, set[str]] = {}
    commands: dict[str, list[bytes]] = {m: [] for m in MODULES}
    command_type = ""
    with Reader(Path(bag)) as reader:
        topics = ("/joint_states", "/sim/status", *COMMAND_TOPICS)
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            module = COMMAND_TOPICS.get(conn.topic)
            if module is not None:
                commands[module].append(raw)
                command_type = conn.msgtype
                continue
            m = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/joint_states":
                if not (np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.velocity))):
                    nonfinite += 1
                continue
            if m.clock_mode == MODE_LOCKSTEP and m.tick > 0:
                waits[int(m.tick) - 1] = set(m.timed_out_modules)
            if last_status is None or m.tick >= last_status.tick:
                last_status = m
    commanded = {
        m: set(decode_columns(store, command_type, raws, ("tick",))["tick"].tolist()) if raws else set()
        for m, raws in commands.items()
    }
    out: dict[str, Any] = {"missing_ticks": missing, "nonfinite_joint_states": nonfinite}
    out["unrecorded_commands"] = unrecorded_commands(waits, commanded)
    if last_status is not None:
        out["rejected_commands"] = int(last_status.rejected_commands)
        out["dropped_commands"] = int(getattr(last_status, "dropped_commands", 0))
        out["command_timeout_ticks"] = int(last_status.command_timeouts)
        out["clamped_commands"] = int(last_status.clamped_commands)
    out["recorded_ticks"] = int(ticks.size)
    out["first_tick"] = int(ticks[0]) if ticks.size else None
    out["last_tick"] = int(ticks[-1]) if ticks.size else None
    return out


def resumed_tick(
    rec: Any, killed_tick: int, restarted_tick: int, safe_hold: int, gait_killed: bool = False
) -> int:
    """The tick at which the mission went on after a kill: bringup's ``restarted`` tick, or earlier
    where the state in force leaves the SAFE_HOLD that followed the kill (a restarted gait resumes
    itself at its first fresh tick, often before bringup reports the restart). ``gait_killed``: a
    restarted gait whose inputs were fresh at its first tick resumed at once and never published a
    SAFE_HOLD; its first activation after the killed gait's last is then in force from the next tick
    (``MissionRecord.activation_recorded``)."""
    tick = np.asarray(rec.tick)
    state = np.asarray(rec.state)
    window = (tick > killed_tick) & (tick <= restarted_tick)
    held = np.nonzero(window & (state == safe_hold))[0]
    if held.size:
        left = np.nonzero(window & (tick > tick[held[0]]) & (state != safe_hold))[0]
        return int(tick[left[0]]) if left.size else restarted_tick
    recorded = getattr(rec, "activation_recorded", None)
    if gait_killed and recorded is not None:
        recorded = np.asarray(recorded)
        gap = np.nonzero(window & ~recorded)[0]  # the killed gait's last activation is before this
        if gap.size:
            back = np.nonzero(window & recorded & (tick > tick[gap[0]]))[0]
            if back.size:
                return min(int(tick[back[0]]) + 1, restarted_tick)
    return restarted_tick


def outages(rec: Any, events: list[dict[str, Any]], dt: float, safe_hold: int) -> list[dict[str, Any]]:
    """Per restart of a node that was killed: its name, how (``injected``: bringup's kill fault;
    ``outside``: a node that died without one, e.g. killed by another process, bringup's "died"
    event) and the sim seconds from the kill (or the death seen) to the resumed mission
    (:func:`resumed_tick`)."""
    killed: dict[str, tuple[int, str]] = {}
    out = []
    for e in events:
        if e["event"] == "killed":
            killed[e["node"]] = (int(e["tick"]), "injected")
        elif e["event"] == "died" and e["node"] not in killed and e.get("tick") is not None:
            killed[e["node"]] = (int(e["tick"]), "outside")
        elif e["event"] == "restarted" and e["node"] in killed:
            k, how = killed.pop(e["node"])
            back = resumed_tick(rec, k, int(e["tick"]), safe_hold, e["node"] == "gait_state_machine")
            out.append({"node": e["node"], "kill": how, "outage_sim_s": round((back - k) * dt, 3)})
    return out


def hold_events(bag: str | Path) -> list[dict[str, Any]]:
    """Every SAFE_HOLD and resume of the gait from the bag's /gait/status (published at every
    transition): tick, event (hold | resume), cause (``bore_common.gait_states.HoldCause`` name) and
    reason; the in-process loop's ``holds`` has the same form."""
    from bore_common.gait_states import GaitState, HoldCause

    safe_hold = int(GaitState.SAFE_HOLD)
    out: list[dict[str, Any]] = []
    store = make_typestore()
    prev_state, prev_cause = None, 0
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic == "/gait/status"]
        for conn, _t, raw in reader.messages(connections=conns):
            m = store.deserialize_cdr(raw, conn.msgtype)
            cause = int(getattr(m, "hold_cause", 0))
            if m.state == safe_hold and (prev_state != safe_hold or cause != prev_cause):
                out.append(
                    {"tick": int(m.tick), "event": "hold", "cause": HoldCause(cause).name, "reason": m.reason}
                )
            elif m.state != safe_hold and prev_state == safe_hold:
                out.append(
                    {
                        "tick": int(m.tick),
                        "event": "resume",
                        "cause": HoldCause(prev_cause).name,
                        "reason": m.reason,
                    }
                )
            prev_state, prev_cause = int(m.state), cause
    return out
