"""The anchorage invariant on a steered run: every tick from the first held one has an anchor with both
pads at the holding force (the summary's check, exit 7 otherwise), recomputed here from the record."""

from __future__ import annotations

import copy

import numpy as np
import pytest

pytestmark = pytest.mark.mission


def test_every_tick_of_a_steered_cycle_holds_an_anchor() -> None:
    from bore_bringup.inprocess import EXIT_ANCHORAGE, EXIT_DONE, exit_code, run_mission
    from bore_bringup.summary import mission_summary
    from bore_control.config import load_robot_params, with_overrides
    from bore_sim.plant import load_plant_params

    robot = with_overrides(load_robot_params(), dpm__screws="independent", bpm__screws="independent")
    from bringup_missions import QUICK_FEED_RATE

    # the suite's quick cycle: every state of a cycle, both hand-overs of the anchors
    res = run_mission(robot=robot, cycles=1, feed_rate=QUICK_FEED_RATE, steer_pitch_yaw_deg=(2.0, 0.0))
    assert res.reached_done and res.steered is not None
    robot, gains = res.parameters
    rec = res.record
    held = np.zeros(len(rec.tick), dtype=bool)
    for module in ("fam", "bam"):
        held |= np.all(rec.anchors[module].normal_force >= gains.gait.holding_force, axis=1)
    first = int(np.flatnonzero(held)[0])
    assert held[first:].all(), f"ticks without a held anchor: {np.flatnonzero(~held[first:])[:10] + first}"
    # The steered run's summary carries the check, and a tick with no held anchor makes it exit 7.
    plant = with_overrides(load_plant_params(robot=robot), tunnel__model="swept")
    summary = mission_summary(rec, robot, gains, plant)
    assert summary["anchor_held_every_tick"] and summary["ticks_without_held_anchor"] == 0
    assert exit_code(True, False, summary) == EXIT_DONE
    broken = copy.deepcopy(rec)
    tick = first + int(np.flatnonzero(held[first:])[len(held[first:]) // 2])
    for module in ("fam", "bam"):
        broken.anchors[module].normal_force[tick, 0] = 0.0  # one pad of each anchor lets go
    summary = mission_summary(broken, robot, gains, plant)
    assert summary["ticks_without_held_anchor"] == 1
    assert exit_code(True, False, summary) == EXIT_ANCHORAGE
