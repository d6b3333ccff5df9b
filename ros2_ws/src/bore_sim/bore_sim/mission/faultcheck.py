"""The invariants a run must keep whatever fails (issue 7), read back from its bag.

- ``missing_ticks``: ticks of the simulation absent from the bag between its first and last
  (the bag must cover the whole run, outages included);
- ``nonfinite_joint_states``: /joint_states messages holding NaN or inf (nothing non-finite may
  reach the physics; the simulator rejects such commands, so its state stays finite);
- ``ticks_without_held_anchor``: added by the caller from the summary.

And what the simulator counted: commands rejected (NaN/inf or wrong names), lost to an injected
drop, ticks with a timed-out module.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader

from bore_sim.mission.bagio import make_typestore


def fault_invariants(bag: str | Path, rec: Any) -> dict[str, Any]:
    ticks = np.unique(np.asarray(rec.tick, dtype=np.int64)) if rec.n else np.zeros(0, np.int64)
    missing = int(ticks[-1] - ticks[0] + 1 - ticks.size) if ticks.size else 0
    store = make_typestore()
    nonfinite = 0
    last_status: Any = None
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic in ("/joint_states", "/sim/status")]
        for conn, _t, raw in reader.messages(connections=conns):
            m = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/joint_states":
                if not (np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.velocity))):
                    nonfinite += 1
            elif last_status is None or m.tick >= last_status.tick:
                last_status = m
    out: dict[str, Any] = {"missing_ticks": missing, "nonfinite_joint_states": nonfinite}
    if last_status is not None:
        out["rejected_commands"] = int(last_status.rejected_commands)
        out["dropped_commands"] = int(getattr(last_status, "dropped_commands", 0))
        out["command_timeout_ticks"] = int(last_status.command_timeouts)
        out["clamped_commands"] = int(last_status.clamped_commands)
    out["recorded_ticks"] = int(ticks.size)
    out["first_tick"] = int(ticks[0]) if ticks.size else None
    out["last_tick"] = int(ticks[-1]) if ticks.size else None
    return out
