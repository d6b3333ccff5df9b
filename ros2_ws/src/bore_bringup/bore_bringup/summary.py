"""The mission summary (``summary.json``) computed from a :class:`MissionRecord`. Pure: numpy only.

Definitions (also written into the JSON under ``definitions``):

- mission window: from the first tick at which the gait left IDLE to the first tick at which it
  is DONE (or the end of the record when it never got there);
- advancement: axial displacement of the BAM base (the robot's tail) over the mission window;
  per cycle: between the ticks at which the gait's cycle counter incremented. After a full
  cycle the robot is back in the same configuration, so any module gives the same figure;
- slip: for each gait state and each anchor, the axial displacement of the anchor's base
  summed over every stretch of that state during which the anchor was supposed to grip
  (activation 0 = hold or 1 = engage; -1 = release does not count). Signed (+ = toward the face),
  in mm; ``slip_abs_mm`` sums the magnitudes of the stretches;
- held: an anchor holds at a tick when both its pads press with at least ``holding_force_n``;
  ``anchor_held_every_tick`` is true when from the first tick any anchor held to the end of the
  mission window at least one anchor held at every tick.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from itertools import pairwise
from typing import Any

import numpy as np
from bore_sim.mission.record import (
    ANCHORS,
    MODULES,
    PAD_NAMES,
    STATE_DONE,
    STATE_IDLE,
    STATE_NAMES,
    MissionRecord,
)

# Keys that depend on the machine, not on the mission (ignored when comparing two runs).
WALL_KEYS = (
    "wall_time_s",
    "mission_wall_time_s",
    "real_time_factor",
    "peak_rss_mb",
    "startup_wall_time_s",
    "mission_cpu_time_s",  # the in-process loop's own CPU time and its real-time factor: machine-dependent
    "cpu_real_time_factor",
)

MM = 1e3


def _mission_window(rec: MissionRecord) -> tuple[int, int, bool]:
    """Indices [start, stop) of the mission window and whether DONE was reached."""
    active = np.flatnonzero(rec.state != STATE_IDLE)
    start = int(active[0]) if active.size else rec.n
    done = np.flatnonzero(rec.state == STATE_DONE)
    if done.size:
        return start, int(done[0]) + 1, True
    return start, rec.n, False


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index pairs of the True stretches of ``mask``."""
    if mask.size == 0:
        return []
    m = np.concatenate(([False], mask.astype(bool), [False]))
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _r(x: float, nd: int = 4) -> float | None:
    x = float(x)
    return None if not math.isfinite(x) else round(x, nd)


def anchorage_broken(summary: dict[str, Any]) -> bool:
    """True if, once an anchor held, some tick came with no anchor held (the anchorage invariant)."""
    return summary.get("anchor_held_from_s") is not None and not summary.get("anchor_held_every_tick")


def feed_summary(rec: MissionRecord, window: slice, limits: Mapping[str, float]) -> dict[str, Any]:
    """What the load-aware feed did while drilling: the feed the gait commanded against the nominal
    one (``mission_feed_rate x clip(drill speed / drilling speed, 0, 1)``, the speed of the tick before,
    as the gait computed it), and, where it was lower, what limited it, with the measured figure.

    ``limits``: :func:`bore_control.gait.feed_limits` of the run's parameters."""
    nominal_feed = float(limits["mission_feed_rate"])
    out: dict[str, Any] = {"mission_feed_rate_m_s": nominal_feed, "limited": False}
    state = rec.state[window]
    feed = rec.feed_rate[window] if rec.feed_rate is not None else np.full(state.size, np.nan)
    speed_before = np.concatenate(([0.0], rec.drill.speed[:-1]))[window]
    ratio = np.clip(speed_before / float(limits["drilling_speed"]), 0.0, 1.0)
    drilling = (state == 2) & np.isfinite(feed)
    nominal = nominal_feed * ratio
    # The load's share of the nominal feed (1 = not limited); meaningful where the bit turns.
    turning = drilling & (ratio > 0.05)
    scale = np.ones(state.size)
    scale[turning] = feed[turning] / nominal[turning]
    limited = turning & (scale < 1.0 - 1e-6)
    out["limited_ticks"] = int(np.count_nonzero(limited))
    if not limited.any():
        out["message"] = ""
        return out
    # The feed the load allowed while limited: its median (a transient dip is the lowest figure).
    allowed = float(np.median(scale[limited]) * nominal_feed)
    lowest = float(np.min(scale[limited]) * nominal_feed)
    torque = np.abs(rec.drill.cutting_torque[window][limited])
    force = rec.drill.feed_force[window][limited]
    torque_ratio = torque / float(limits["torque_limit"])
    force_ratio = force / float(limits["force_limit"])
    if np.nanmax(torque_ratio) >= max(np.nanmax(force_ratio), 0.9):
        by = "drill torque"
        figure = (
            f"cutting moment up to {np.nanmax(torque):.1f} N m, limit {limits['torque_limit']:g} N m = "
            f"{limits['torque_fraction']:g} x drill_max_torque {limits['drill_max_torque']:g} N m"
        )
    elif np.nanmax(force_ratio) >= 0.9:
        by = "feed force"
        figure = (
            f"feed force up to {np.nanmax(force):.0f} N, "
            f"limit gait.feed_force_limit {limits['force_limit']:g} N"
        )
    else:
        by = "anchor slip"
        figure = (
            f"an anchor slipped while drilling; feed force then held below {np.nanmax(force):.0f} N "
            f"(gait.slip_feed_fraction of the force at the slip)"
        )
    out.update(
        limited=True,
        limited_by=by,
        feed_rate_m_s=_r(allowed, 9),
        lowest_feed_rate_m_s=_r(lowest, 9),
        limited_time_s=_r(np.count_nonzero(limited) * rec.dt, 3),
        message=(
            f"feed limited to {allowed:.3g} m/s (median; lowest {lowest:.3g}, nominal {nominal_feed:g}) "
            f"by {by}: {figure}"
        ),
    )
    return out


#: the bit counts as stopped below this speed (rad/s) ...
STOPPED_BIT_SPEED = 1e-3
#: ... once it has been stopped this long (s): the face force it then sees is what the face holds on a
#: bit that does not cut (the elastic part, for the elastoplastic face), not a spin-down's transient
STOPPED_BIT_DWELL = 1.0


def stopped_bit_face_force(rec: MissionRecord, window: slice) -> dict[str, dict[str, float | None]]:
    """Per gait state: the largest and the mean face force (N) over the ticks of ``window`` at which
    the bit had stood still (|speed| < :data:`STOPPED_BIT_SPEED`) for at least
    :data:`STOPPED_BIT_DWELL`, and the number of such ticks (states without one are left out)."""
    speed = rec.drill.speed[window]
    force = rec.drill.feed_force[window]
    state = rec.state[window]
    still = np.abs(np.nan_to_num(speed, nan=np.inf)) < STOPPED_BIT_SPEED
    dwell = max(1, round(STOPPED_BIT_DWELL / rec.dt))
    settled = np.zeros(still.size, bool)
    for a, b in _runs(still):
        settled[a + dwell : b] = True
    settled &= np.isfinite(force)
    out: dict[str, dict[str, float | None]] = {}
    for s in np.unique(state[settled]):
        f = force[settled & (state == s)]
        out[STATE_NAMES.get(int(s), str(int(s)))] = {
            "max": _r(np.max(f), 2),
            "mean": _r(np.mean(f), 2),
            "ticks": int(f.size),
        }
    return out


def compute_summary(
    rec: MissionRecord,
    *,
    holding_force: float,
    cycles_target: int | None = None,
    stopped_reason: str | None = None,
    stroke_max: float | None = None,
    pad_tangential_stiffness: float | None = None,
    feed_limits: Mapping[str, float] | None = None,
    gait: str | None = None,
    controller: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Summary of a mission; wall-clock figures are added by the caller. ``gait``: gains.yaml
    ``gait.mode`` of the run (the summary's ``gait``); ``controller``: its profile and switches
    (:func:`controller_profile`). ``stopped_reason``: why the
    run ended short of DONE, as the runner knows it ("" when DONE). With ``stroke_max`` (the BPM's
    stroke limit, m) and ``pad_tangential_stiffness`` (N/m per pad) it also holds the advancement
    budget (:mod:`bore_sim.mission.slip_budget`) under ``budget``. ``feed_limits``
    (:func:`bore_control.gait.feed_limits`): adds ``feed``, what the load-aware feed did."""
    start, stop, done = _mission_window(rec)
    dt = rec.dt
    out: dict[str, Any] = {}
    out["reached_done"] = done
    # Always present, so summaries of every runner compare key for key ("" when DONE).
    unknown = "did not reach DONE"
    out["stopped_reason"] = "" if done else (unknown if stopped_reason is None else stopped_reason)
    if cycles_target is not None:
        out["cycles_target"] = int(cycles_target)
    win = slice(start, stop)
    n_win = max(0, stop - start)
    out["ticks"] = int(n_win)
    out["sim_time_s"] = _r(n_win * dt, 3)
    out["mission_start_tick"] = int(rec.tick[start]) if start < rec.n else None
    out["mission_end_tick"] = int(rec.tick[stop - 1]) if n_win else None
    cycle = rec.cycle[win]
    out["cycles_completed"] = int(cycle.max()) if n_win else 0

    # --- advancement
    tail = rec.positions["bam"]
    if n_win:
        out["advancement_mm"] = _r((tail[stop - 1] - tail[start]) * MM)
        out["advancement_by_module_mm"] = {
            m: _r((rec.positions[m][stop - 1] - rec.positions[m][start]) * MM) for m in MODULES
        }
        out["face_advance_mm"] = _r((rec.positions["face"][stop - 1] - rec.positions["face"][start]) * MM)
        boundaries = [start] + [start + int(i) + 1 for i in np.flatnonzero(np.diff(cycle) > 0)]
        per_cycle = [_r((tail[b] - tail[a]) * MM) for a, b in pairwise(boundaries)]
        # BPM stroke used per cycle: what the cycle would have advanced without any slip.
        bpm = rec.propulsion["bpm"].position
        stroke = []
        for a, b in pairwise(boundaries):
            seg = bpm[a:b]
            stroke.append(_r((np.nanmax(seg) - np.nanmin(seg)) * MM) if seg.size else None)
    else:
        out["advancement_mm"] = 0.0
        out["advancement_by_module_mm"] = {m: 0.0 for m in MODULES}
        out["face_advance_mm"] = 0.0
        per_cycle, stroke = [], []
    out["advancement_per_cycle_mm"] = per_cycle
    out["bpm_stroke_per_cycle_mm"] = stroke

    # --- slip, per state, per anchor
    state = rec.state[win]
    slip: dict[str, dict[str, float]] = {}
    slip_abs: dict[str, dict[str, float]] = {}
    slipping_ticks: dict[str, dict[str, int]] = {}
    for s in np.unique(state):
        name = STATE_NAMES.get(int(s), str(int(s)))
        slip[name], slip_abs[name], slipping_ticks[name] = {}, {}, {}
        for a in ANCHORS:
            x = rec.anchors[a].axial_position[win]
            act = rec.activation[a][win]
            mask = (state == s) & (act >= 0)
            total = 0.0
            total_abs = 0.0
            for i0, i1 in _runs(mask):
                # Motion during ticks i0..i1-1 ends at tick i1 (or the last sample).
                j1 = min(i1, x.size - 1)
                d = float(x[j1] - x[i0])
                if math.isfinite(d):
                    total += d
                    total_abs += abs(d)
            slip[name][a] = _r(total * MM)
            slip_abs[name][a] = _r(total_abs * MM)
            sl = rec.anchors[a].slipping[win]
            slipping_ticks[name][a] = int(np.count_nonzero(sl[state == s].any(axis=1)))
    out["slip_mm"] = slip
    out["slip_abs_mm"] = slip_abs
    out["pad_slipping_ticks"] = slipping_ticks

    # --- forces
    peak: dict[str, float | None] = {}
    for a in ANCHORS:
        f = rec.anchors[a].normal_force[win]
        for i, pad in enumerate(PAD_NAMES):
            col = f[:, i] if n_win else np.zeros(0)
            peak[f"{a}_{pad}"] = _r(np.nanmax(col), 2) if col.size and np.isfinite(col).any() else None
    out["peak_pad_force_n"] = peak
    # The anchoring force the gait spends: the pads of the anchors commanded to grip (activation 1),
    # mean over those pad-ticks, and the peak of any pad.
    gripping = [rec.anchors[a].normal_force[win][rec.activation[a][win] > 0] for a in ANCHORS]
    held_forces = np.concatenate([g.ravel() for g in gripping]) if n_win else np.zeros(0)
    held_forces = held_forces[np.isfinite(held_forces)]
    peaks = [v for v in peak.values() if v is not None]
    out["anchoring_force_n"] = {
        "mean": _r(np.mean(held_forces), 2) if held_forces.size else None,
        "peak": max(peaks) if peaks else None,
    }

    # --- time in state
    tis: dict[str, float] = {}
    for s in np.unique(state):
        tis[STATE_NAMES.get(int(s), str(int(s)))] = _r(np.count_nonzero(state == s) * dt, 3)
    out["time_in_state_s"] = tis

    # --- held anchors
    held_by = {}
    for a in ANCHORS:
        f = rec.anchors[a].normal_force[win]
        held_by[a] = (
            np.all(np.nan_to_num(f, nan=-1.0) >= holding_force, axis=1) if n_win else np.zeros(0, bool)
        )
    held = held_by["fam"] | held_by["bam"]
    first = np.flatnonzero(held)
    out["holding_force_n"] = float(holding_force)
    if first.size:
        after = held[first[0] :]
        out["anchor_held_every_tick"] = bool(after.all())
        out["anchor_held_from_s"] = _r((rec.tick[start + first[0]] - rec.tick[0]) * dt, 3)
        out["ticks_without_held_anchor"] = int(np.count_nonzero(~after))
    else:
        out["anchor_held_every_tick"] = False
        out["anchor_held_from_s"] = None
        out["ticks_without_held_anchor"] = int(n_win)
    out["both_anchors_held_ticks"] = int(np.count_nonzero(held_by["fam"] & held_by["bam"]))
    out["anchorage_invariant_broken"] = anchorage_broken(out)

    # --- faults the simulator counted
    bwc = rec.body_wall_contact_ticks[win]
    to = rec.command_timeouts[win]
    out["body_wall_contact_ticks"] = (
        int(bwc[-1] - (rec.body_wall_contact_ticks[start - 1] if start else 0)) if n_win else 0
    )
    out["command_timeouts"] = int(to[-1] - (rec.command_timeouts[start - 1] if start else 0)) if n_win else 0
    lat = rec.lateral_offset[win]
    out["max_lateral_offset_mm"] = _r(np.nanmax(lat) * MM) if n_win and np.isfinite(lat).any() else None
    ff = rec.drill.feed_force[win]
    drilling = state == 2
    out["mean_feed_force_drilling_n"] = (
        _r(np.nanmean(ff[drilling]), 2) if np.any(drilling) and np.isfinite(ff[drilling]).any() else None
    )
    out["stopped_bit_face_force_n"] = stopped_bit_face_force(rec, win)
    if stroke_max is not None and pad_tangential_stiffness is not None:
        from bore_sim.mission.slip_budget import slip_budget

        out["budget"] = slip_budget(
            rec, stroke_max=stroke_max, pad_tangential_stiffness=pad_tangential_stiffness
        ).as_dict()
    if feed_limits is not None:
        out["feed"] = feed_summary(rec, win, feed_limits)
    if gait is not None:
        out["gait"] = gait
    if controller is not None:
        out["controller"] = dict(controller)
    out["definitions"] = {
        "advancement": "BAM base axial displacement from gait start to DONE; "
        "per cycle between cycle-counter increments",
        "slip_mm": "per gait state and anchor: summed axial displacement of the anchor base while "
        "its activation was hold (0) or engage (1), mm, + toward the face",
        "anchor_held_every_tick": f"from the first tick an anchor held, at every tick at least one "
        f"anchor had both pads >= {holding_force:g} N",
        "stopped_bit_face_force_n": f"per gait state, max and mean face force over the ticks at which the "
        f"bit had stood still (|speed| < {STOPPED_BIT_SPEED:g} rad/s) for >= {STOPPED_BIT_DWELL:g} s",
        "tick_alignment": "state at tick k = activation of tick k-1 (what the controllers applied at tick k)",
    }
    return out


def mission_summary(
    rec: MissionRecord,
    robot: Any,
    gains: Any,
    plant: Any = None,
    *,
    cycles_target: int | None = None,
    stopped_reason: str | None = None,
) -> dict[str, Any]:
    """:func:`compute_summary` with everything the mission's parameters give: the holding force and
    cycles of the gains, the feed limits (:func:`bore_control.gait.feed_limits`) and the advancement
    budget (the robot's BPM stroke, the plant's pad tangential stiffness; ``plant`` default: the
    plant file). The one call of every runner, so that their summaries compare key for key."""
    from bore_control.gait import feed_limits

    if plant is None:
        from bore_sim.plant import load_plant_params

        plant = load_plant_params(robot=robot)
    return compute_summary(
        rec,
        holding_force=gains.gait.holding_force,
        cycles_target=gains.gait.cycles if cycles_target is None else cycles_target,
        stopped_reason=stopped_reason,
        stroke_max=robot.bpm.stroke_max,
        pad_tangential_stiffness=plant.soil.friction_stiffness,
        feed_limits=feed_limits(robot, gains),
        gait=gains.gait.mode,
        controller=controller_profile(gains),
    )


def controller_profile(gains: Any) -> dict[str, Any]:
    """The summary's ``controller``: the profile gains.yaml names (``gait.mode``), every switch's
    value, and the switches that differ from that profile (a file that flips single switches)."""
    from bore_control.config import off_profile, switch_values

    return {"profile": gains.gait.mode, "switches": switch_values(gains), "off_profile": off_profile(gains)}


def comparable(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary without machine-dependent figures (wall times, memory) and without what only a
    graph run has (``run``; ``faults``: injected faults, events with wall times, bag checks), nor the
    runner's own record of the gait's holds (``holds``: each runner adds it, mission_summary does
    not), nor the live parameter changes a graph run records (``parameter_changes``), for run-to-run
    comparison."""
    return {
        k: v
        for k, v in summary.items()
        if k not in WALL_KEYS and k not in ("run", "faults", "holds", "parameter_changes")
    }


def format_table(summary: dict[str, Any]) -> str:
    """The summary as a plain-text table."""
    lines: list[str] = []

    def row(key: str, value: Any) -> None:
        lines.append(f"  {key:<34} {value}")

    if anchorage_broken(summary):
        # First, before anything else: the one result that makes the run unacceptable.
        lines.append(
            f"ANCHORAGE INVARIANT BROKEN: {summary.get('ticks_without_held_anchor')} ticks without a held "
            f"anchor (both pads >= {summary.get('holding_force_n'):g} N)"
        )
    lines.append("Mission summary")
    lines.append("  " + "-" * 70)
    row("reached DONE", summary.get("reached_done"))
    if summary.get("stopped_reason"):
        row("stopped", summary["stopped_reason"])
    target = summary.get("cycles_target")
    row(
        "cycles completed",
        f"{summary.get('cycles_completed')}" + (f" / {target}" if target is not None else ""),
    )
    row("advancement (BAM base)", f"{summary.get('advancement_mm')} mm")
    row(
        "advancement per cycle",
        ", ".join(f"{v}" for v in summary.get("advancement_per_cycle_mm", [])) + " mm",
    )
    row("BPM stroke per cycle", ", ".join(f"{v}" for v in summary.get("bpm_stroke_per_cycle_mm", [])) + " mm")
    row("face advance (drilled)", f"{summary.get('face_advance_mm')} mm")
    feed = summary.get("feed")
    if feed is not None:
        row("feed", feed["message"] or f"{feed['mission_feed_rate_m_s']:g} m/s, not limited")
    row("sim time", f"{summary.get('sim_time_s')} s")
    if "wall_time_s" in summary:
        row("wall time", f"{summary.get('wall_time_s')} s")
    if "real_time_factor" in summary:
        row("real-time factor", f"{summary.get('real_time_factor')}x")
    if "peak_rss_mb" in summary:
        row("peak RSS, all processes", f"{summary.get('peak_rss_mb')} MB")
    without = summary.get("ticks_without_held_anchor")
    row(
        f"anchor held every tick (>= {summary.get('holding_force_n'):g} N)",
        f"{summary.get('anchor_held_every_tick')} (ticks without: {without})",
    )
    stopped = summary.get("stopped_bit_face_force_n")
    if stopped:
        row(
            "face force on the stopped bit, max",
            ", ".join(f"{state} {v['max']} N" for state, v in stopped.items()),
        )
    row("body-wall contact ticks", summary.get("body_wall_contact_ticks"))
    row("command timeouts", summary.get("command_timeouts"))
    peak = summary.get("peak_pad_force_n", {})
    row("peak pad force", ", ".join(f"{k} {v} N" for k, v in peak.items()))
    anchoring = summary.get("anchoring_force_n")
    if anchoring:
        row(
            f"anchoring force ({summary.get('gait', 'paper')} gait)",
            f"mean {anchoring['mean']} N over the gripping pads, peak {anchoring['peak']} N",
        )
    faults = summary.get("faults") or {}
    if faults.get("injected") or faults.get("events"):
        inv = faults.get("invariants", {})
        row("faults injected", "; ".join(faults.get("injected", [])) or "none")
        restarts = faults.get("restarts", {})
        row("node restarts", ", ".join(f"{k} {v}" for k, v in restarts.items()) or "none")
        row(
            "invariant violations",
            f"no held anchor {inv.get('ticks_without_held_anchor')}, missing ticks "
            f"{inv.get('missing_ticks')}, non-finite joint states {inv.get('nonfinite_joint_states')}",
        )
        row(
            "commands rejected / dropped",
            f"{inv.get('rejected_commands')} / {inv.get('dropped_commands')}",
        )
    lines.append("  " + "-" * 70)
    lines.append(
        f"  {'state':<18} {'time s':>9} {'FAM slip mm':>12} {'BAM slip mm':>12} {'slipping ticks F/B':>19}"
    )
    tis = summary.get("time_in_state_s", {})
    slip = summary.get("slip_mm", {})
    sticks = summary.get("pad_slipping_ticks", {})
    for name in STATE_NAMES.values():
        if name not in tis:
            continue
        s = slip.get(name, {})
        st = sticks.get(name, {})
        lines.append(
            f"  {name:<18} {tis[name]:>9} {s.get('fam')!s:>12} {s.get('bam')!s:>12} "
            f"{str(st.get('fam')) + '/' + str(st.get('bam')):>19}"
        )
    return "\n".join(lines)
