"""Where the ideal advancement goes: the budget from ``cycles x stroke_max`` down to the measured
advancement, term by term, from a :class:`MissionRecord`. Pure: numpy only.

Terms, in mm, each a loss (positive = advancement given away):

- ``stroke_thresholds``: ``stroke_max`` minus the BPM stroke actually used, summed over the cycles
  (the gait stops the propulsion modules short of their limits);
- ``contraction_shortfall``: the BPM stroke used while elongating minus the stroke it contracts
  back while the BAM is released (the contraction is what carries the tail; the first cycle
  elongates from the start position, below the lower threshold the later cycles start from);
- ``slip``: per gait state and anchor, the irreversible sliding of a gripping anchor: its base's
  axial displacement over the stretch minus the elastic part below (backward motion is a loss,
  forward motion of a gripping anchor a gain). Only motion that reaches the tail (the BAM base,
  whose displacement is the advancement) counts: the BAM's while it grips, the FAM's while the
  BAM is released. The FAM's motion while both grip (drilling) moves the face, not the tail;
- ``elastic``: per gait state and anchor, the change of the pads' tangential (bristle) deflection
  over the stretch, ``-dF_t / k_t`` with ``k_t`` the pad's tangential stiffness. It is the pad
  yielding as a spring, not sliding, and it comes back when the load goes;
- ``left_over``: what the terms above do not explain (connection and lead-screw compliance).

``ideal - sum(losses) == advancement`` holds by construction of ``left_over``; the test is that
``left_over`` is small against the other terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np

from bore_sim.mission.record import ANCHORS, STATE_DONE, STATE_IDLE, STATE_NAMES, MissionRecord

MM = 1e3


@dataclass
class SlipBudget:
    """The budget of one mission, mm."""

    ideal_mm: float
    advancement_mm: float
    stroke_thresholds_mm: float
    contraction_shortfall_mm: float = 0.0
    slip_mm: dict[str, dict[str, float]] = field(default_factory=dict)
    elastic_mm: dict[str, dict[str, float]] = field(default_factory=dict)
    left_over_mm: float = 0.0

    def total_slip_loss(self) -> float:
        return sum(v for per in self.slip_mm.values() for v in per.values())

    def total_elastic_loss(self) -> float:
        return sum(v for per in self.elastic_mm.values() for v in per.values())

    def as_dict(self) -> dict[str, Any]:
        def r(x: float) -> float:
            return round(float(x), 4)

        return {
            "ideal_mm": r(self.ideal_mm),
            "stroke_thresholds_mm": r(self.stroke_thresholds_mm),
            "contraction_shortfall_mm": r(self.contraction_shortfall_mm),
            "slip_loss_mm": {s: {a: r(v) for a, v in per.items()} for s, per in self.slip_mm.items()},
            "elastic_loss_mm": {s: {a: r(v) for a, v in per.items()} for s, per in self.elastic_mm.items()},
            "slip_loss_total_mm": r(self.total_slip_loss()),
            "elastic_loss_total_mm": r(self.total_elastic_loss()),
            "left_over_mm": r(self.left_over_mm),
            "advancement_mm": r(self.advancement_mm),
        }


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    m = np.concatenate(([False], mask.astype(bool), [False]))
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def slip_budget(rec: MissionRecord, *, stroke_max: float, pad_tangential_stiffness: float) -> SlipBudget:
    """The budget of ``rec``. ``stroke_max``: the BPM's stroke limit (m); ``pad_tangential_stiffness``:
    one pad's stick-phase (bristle) stiffness along the tunnel (N/m)."""
    if not (math.isfinite(stroke_max) and stroke_max > 0.0):
        raise ValueError(f"stroke_max = {stroke_max!r}: must be a positive length in m")
    if not (math.isfinite(pad_tangential_stiffness) and pad_tangential_stiffness > 0.0):
        raise ValueError(
            f"pad_tangential_stiffness = {pad_tangential_stiffness!r}: must be a positive stiffness in N/m"
        )
    active = np.flatnonzero(rec.state != STATE_IDLE)
    start = int(active[0]) if active.size else rec.n
    done = np.flatnonzero(rec.state == STATE_DONE)
    stop = int(done[0]) + 1 if done.size else rec.n
    win = slice(start, stop)
    state = rec.state[win]
    cycle = rec.cycle[win]
    tail = rec.positions["bam"][win]
    advancement = float(tail[-1] - tail[0]) * MM if tail.size else 0.0
    cycles_done = int(cycle.max()) if cycle.size else 0

    bpm = rec.propulsion["bpm"].position[win]
    boundaries = [0] + [int(i) + 1 for i in np.flatnonzero(np.diff(cycle) > 0)]
    contracting_state = next(k for k, v in STATE_NAMES.items() if v == "CONTRACTING_BPM")
    thresholds = shortfall = 0.0
    for a, b in pairwise(boundaries):
        seg = bpm[a:b]
        if not seg.size:
            continue
        used = float(np.nanmax(seg) - np.nanmin(seg))
        contracted = 0.0
        for i0, i1 in _runs(state[a:b] == contracting_state):
            contracted += float(seg[i0] - seg[min(i1, seg.size - 1)])
        thresholds += (stroke_max - used) * MM
        shortfall += (used - contracted) * MM
    ideal = cycles_done * stroke_max * MM

    slip: dict[str, dict[str, float]] = {}
    elastic: dict[str, dict[str, float]] = {}
    for s in np.unique(state):
        name = STATE_NAMES.get(int(s), str(int(s)))
        slip[name], elastic[name] = {}, {}
        for anchor in ANCHORS:
            track = rec.anchors[anchor]
            x = track.axial_position[win]
            ft = np.nanmean(track.axial_friction[win], axis=1)
            grip = (state == s) & (rec.activation[anchor][win] >= 0)
            if anchor != "bam":
                # The tail moves with the BAM while it grips; the FAM's motion reaches the tail only
                # while the BAM is released (through the BPM). Counting both would count twice.
                grip &= rec.activation["bam"][win] < 0
            moved = deflection = 0.0
            for i0, i1 in _runs(grip):
                j1 = min(i1, x.size - 1)
                moved += float(x[j1] - x[i0])
                # The base moves by -dF/k against a pad that stays put (the wall's force on the pad
                # grows against the motion).
                deflection += -float(ft[j1] - ft[i0]) / pad_tangential_stiffness
            # A loss is motion away from the face of a gripping anchor.
            elastic[name][anchor] = -deflection * MM
            slip[name][anchor] = -(moved - deflection) * MM
    budget = SlipBudget(
        ideal_mm=ideal,
        advancement_mm=advancement,
        stroke_thresholds_mm=thresholds,
        contraction_shortfall_mm=shortfall,
        slip_mm=slip,
        elastic_mm=elastic,
    )
    budget.left_over_mm = (
        ideal - thresholds - shortfall - budget.total_slip_loss() - budget.total_elastic_loss() - advancement
    )
    return budget


def format_budget(b: SlipBudget) -> str:
    """The budget as a plain-text table, one row per non-zero term."""
    lines = [f"  {'term':<40} {'mm':>9}", "  " + "-" * 50]
    lines.append(f"  {'ideal (cycles x stroke_max)':<40} {b.ideal_mm:>9.3f}")
    lines.append(f"  {'- stroke thresholds':<40} {b.stroke_thresholds_mm:>9.3f}")
    lines.append(f"  {'- contraction shortfall':<40} {b.contraction_shortfall_mm:>9.3f}")
    for kind, table in (("slip", b.slip_mm), ("elastic", b.elastic_mm)):
        for s, per in table.items():
            for a, v in per.items():
                if abs(v) >= 5e-4:
                    lines.append(f"  {'- ' + kind + ' ' + a.upper() + ' ' + s:<40} {v:>9.3f}")
    lines.append(f"  {'- left over':<40} {b.left_over_mm:>9.3f}")
    lines.append(f"  {'= advancement':<40} {b.advancement_mm:>9.3f}")
    return "\n".join(lines)
