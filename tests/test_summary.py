"""The pure mission summary on synthetic records (no ROS)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from bore_bringup.summary import comparable, compute_summary, format_table
from bore_sim.mission.record import RecordBuilder

pytestmark = pytest.mark.unit

DT = 0.01
# (state, ticks, dpm, fam, bpm, bam)
PHASES = [
    (0, 5, 0, 0, 0, 0),  # IDLE
    (1, 10, 0, 1, 0, 1),  # ENGAGING
    (2, 20, 1, 1, 0, 1),  # DRILLING
    (3, 20, -1, -1, 1, 1),  # ELONGATING_BPM
    (4, 10, 0, 1, 0, 1),  # LOCKING_FAM
    (5, 20, 0, 1, -1, -1),  # CONTRACTING_BPM
    (6, 10, 0, 1, 0, 1),  # LOCKING_BAM
]


def synthetic(
    cycles: int = 2,
    fam_slip_per_contraction: float = 0.002,
    stroke: float = 0.018,
    weak_tick: int | None = None,
) -> RecordBuilder:
    """A gait whose FAM slips back while the BPM contracts; the BAM follows the front."""
    b = RecordBuilder(DT)
    tick = 0
    fam_x, bam_x = 0.3, 0.0
    bpm = 0.0
    cycle = 0
    plan = PHASES[:2] + PHASES[2:] * cycles
    seq = []
    for ph in plan:
        seq.append(ph)
        if ph[0] == 6:
            seq.append(("cycle",))
    seq.append((7, 5, 0, 1, 0, 1))  # DONE
    for ph in seq:
        if ph[0] == "cycle":
            cycle += 1
            continue
        state, n, dpm, fam, bpmact, bam = ph
        for j in range(n):
            # ``state`` is the one in force at this tick: the gait published it for the tick before.
            f_fam = 250.0 if fam >= 0 and state not in (0, 1, 3) else 0.0
            f_bam = 250.0 if bam >= 0 and state not in (0, 1) else 0.0
            if state == 1:
                f_fam = f_bam = 250.0 * j / n
            if weak_tick is not None and tick == weak_tick:
                f_bam = 100.0
            if tick > 0:
                b.add_activation(tick - 1, state, cycle, dpm, fam, bpmact, bam)
            b.add_positions(tick, fam_x + 0.2, fam_x + 0.1, fam_x, bam_x + 0.15, bam_x, fam_x + 0.3)
            b.add_anchor(
                "fam", tick, [0.016, 0.016], [0, 0], [f_fam, f_fam], [0, 0], [state == 5, False], fam_x
            )
            b.add_anchor(
                "bam", tick, [0.016, 0.016], [0, 0], [f_bam, f_bam + 1.0], [0, 0], [False, False], bam_x
            )
            b.add_propulsion("bpm", tick, bpm, 0.0, bam_x + 0.15)
            b.add_propulsion("dpm", tick, 0.0, 0.0, fam_x + 0.1)
            b.add_drill(tick, 6.28 if state == 2 else 0.0, 150.0 if state == 2 else 0.0, 14.0, fam_x + 0.3)
            b.add_command("ehm", tick, [6.28 if state == 2 else 0.0])
            b.add_command("fam", tick, [0.0, 0.0])
            b.add_command("bam", tick, [0.0, 0.0])
            b.add_status(tick, 0, 0)
            # The step from this tick to the next, under the state in force.
            if state == 3:
                fam_x += stroke / n
                bpm += stroke / n
            if state == 5:
                fam_x -= fam_slip_per_contraction / n
                bam_x += (stroke - fam_slip_per_contraction) / n
                bpm -= stroke / n
            tick += 1
    return b


def test_advancement_and_slip() -> None:
    rec = synthetic(cycles=2).build()
    s = compute_summary(rec, holding_force=200.0, cycles_target=2)
    assert s["reached_done"] is True
    assert s["cycles_completed"] == 2
    assert s["advancement_per_cycle_mm"] == pytest.approx([16.0, 16.0], abs=1e-6)
    assert s["advancement_mm"] == pytest.approx(32.0, abs=1e-6)
    assert s["bpm_stroke_per_cycle_mm"][0] == pytest.approx(18.0, abs=1e-6)
    # The FAM slipped 2 mm back per contraction, while it was supposed to hold.
    assert s["slip_mm"]["CONTRACTING_BPM"]["fam"] == pytest.approx(-4.0, abs=1e-6)
    # The BAM was released (-1) while contracting: its motion there is not slip.
    assert s["slip_mm"]["CONTRACTING_BPM"]["bam"] == 0.0
    # The FAM was released while elongating: not slip either.
    assert s["slip_mm"]["ELONGATING_BPM"]["fam"] == 0.0
    assert s["slip_mm"]["DRILLING"]["fam"] == 0.0
    assert s["pad_slipping_ticks"]["CONTRACTING_BPM"]["fam"] == 40
    assert s["time_in_state_s"]["DRILLING"] == pytest.approx(0.4)
    assert s["peak_pad_force_n"]["bam_left"] == pytest.approx(251.0)
    assert s["anchor_held_every_tick"] is True
    assert s["ticks_without_held_anchor"] == 0
    assert s["holding_force_n"] == 200.0
    assert s["body_wall_contact_ticks"] == 0
    json.dumps(s)  # serialisable
    table = format_table(s)
    assert "CONTRACTING_BPM" in table and "advancement" in table


def test_hold_violation_detected() -> None:
    # During CONTRACTING_BPM of the first cycle only the FAM holds; weaken... the BAM while
    # elongating (FAM released) instead.
    start_elong = 5 + 10 + 20 + 3
    s = compute_summary(synthetic(cycles=1, weak_tick=start_elong).build(), holding_force=200.0)
    assert s["anchor_held_every_tick"] is False
    assert s["ticks_without_held_anchor"] == 1


def test_comparable_keeps_what_a_run_computed_and_drops_what_the_machine_measured() -> None:
    """Two records built apart from the same gait, their runs on different machines (wall time,
    memory, ``run`` and ``faults`` differ): comparable; a record that differs in one figure (a little
    more FAM slip per contraction) or in one tick (a weak BAM pad): not comparable."""
    a = compute_summary(synthetic().build(), holding_force=200.0)
    b = compute_summary(synthetic().build(), holding_force=200.0)
    a.update(wall_time_s=1.0, run={"mode": "graph"}, faults={"events": [1]})
    b.update(wall_time_s=2.0)
    assert a != b and comparable(a) == comparable(b)
    assert {"wall_time_s", "run", "faults"}.isdisjoint(comparable(a))
    slipping = compute_summary(synthetic(fam_slip_per_contraction=0.0021).build(), holding_force=200.0)
    assert comparable(slipping) != comparable(a)
    assert slipping["advancement_mm"] != a["advancement_mm"]
    weak = compute_summary(synthetic(weak_tick=5 + 10 + 20 + 3).build(), holding_force=200.0)
    changed = {k for k in comparable(a) if comparable(weak)[k] != comparable(a)[k]}
    assert {"anchor_held_every_tick", "ticks_without_held_anchor"} <= changed, changed


def test_unfinished_mission() -> None:
    rec = synthetic(cycles=2).build()
    cut = rec.slice(rec.n // 2)
    s = compute_summary(cut, holding_force=200.0, cycles_target=2)
    assert s["reached_done"] is False
    assert s["cycles_completed"] < 2
    assert np.isfinite(s["advancement_mm"])


@pytest.mark.mission
def test_plots(tmp_path: Path) -> None:
    from bore_sim.mission.plots import plot_all

    paths = plot_all(synthetic().build(), tmp_path)
    assert [p.name for p in paths] == ["module_positions.png", "anchors.png", "propulsion.png", "drill.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_drill_command_is_in_the_record() -> None:
    """/ehm/command as the drill track's column: its value where sent, carried forward where a tick
    has none, NaN before the first."""
    b = RecordBuilder(0.01)
    for tick in range(6):
        b.add_positions(tick, 0.5, 0.4, 0.3, 0.2, 0.1, 0.6)
        b.add_drill(tick, 1.0, 2.0, 3.0, 0.6)
        if tick in (1, 2, 4):
            b.add_command("ehm", tick, [10.0 * tick])
    rec = b.build()
    assert np.array_equal(rec.drill.command_velocity, [np.nan, 10.0, 20.0, 20.0, 40.0, 40.0], equal_nan=True)
    assert np.array_equal(rec.slice(3).drill.command_velocity, [np.nan, 10.0, 20.0], equal_nan=True)


def test_stopped_bit_face_force_counts_only_a_bit_that_stood_still_for_the_dwell() -> None:
    """The face force on a stopped bit, per state: only ticks at which the bit had not turned for
    STOPPED_BIT_DWELL count, so a spin-down's load (and a brief turn's) is left out."""
    from bore_bringup.summary import STOPPED_BIT_DWELL, stopped_bit_face_force
    from bore_sim.mission.record import STATE_NAMES

    rec = synthetic(cycles=2).build()
    n = rec.n
    dwell = round(STOPPED_BIT_DWELL / rec.dt)
    speed = np.zeros(n)
    speed[:20] = 6.0  # turning, then stopped from tick 20 ...
    speed[150] = 0.5  # ... until a brief turn at tick 150, which restarts the dwell
    force = 100.0 * np.exp(-np.arange(n) / 40.0) + 8.0
    rec.drill.speed[:] = speed
    rec.drill.feed_force[:] = force
    settled = np.zeros(n, bool)
    settled[20 + dwell : 150] = True
    settled[151 + dwell :] = True
    window = slice(0, n)
    out = stopped_bit_face_force(rec, window)
    expected = {STATE_NAMES[int(s)]: int(s) for s in np.unique(rec.state[settled])}
    assert len(expected) >= 2 and set(out) == set(expected)
    for name, figures in out.items():
        f = force[settled & (rec.state == expected[name])]
        mean = round(float(f.mean()), 2)
        assert figures == {"max": round(float(f.max()), 2), "mean": mean, "ticks": f.size}
    assert sum(v["ticks"] for v in out.values()) == int(np.count_nonzero(settled))
    # A bit that never stood still for the dwell: nothing to report.
    rec.drill.speed[::50] = 1.0
    assert stopped_bit_face_force(rec, window) == {}
