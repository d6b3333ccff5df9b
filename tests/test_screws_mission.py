"""A mission with independent lead screws commanded equal: the coupled joint's mission.

One gait cycle (the suite's quick cycle: every gait state, every PM move, both anchors' hand-overs):
equal screws never load the tilt chain (docs/DESIGN.md), so the default mission's three cycles run the
same code three times (measured equal too: ``python -m bore_bringup.inprocess --screws independent``).
"""

from __future__ import annotations

import numpy as np
import pytest
from bore_description.params import load_robot_params, with_overrides

pytestmark = pytest.mark.mission


def test_equal_screws_give_the_coupled_mission_to_a_nanometre(inprocess_quick_positions: dict) -> None:
    """Both PMs on three screws each, the propulsion controllers sending the law's speed to all three:
    every module's position on every tick within 1e-9 m (1e-6 mm) of the coupled screws' mission (the
    suite's shared in-process quick cycle), so the advancement too, and the same ticks to DONE."""
    from bore_bringup.inprocess import run_mission
    from bringup_missions import QUICK_FEED_RATE

    robot = load_robot_params()
    assert robot.dpm.screws == "coupled" and robot.bpm.screws == "coupled"  # the reference's
    independent = with_overrides(robot, dpm__screws="independent", bpm__screws="independent")
    coupled = inprocess_quick_positions
    screws = run_mission(robot=independent, cycles=1, feed_rate=QUICK_FEED_RATE)
    assert screws.reached_done
    assert screws.ticks == int(coupled["ticks"])
    for module, track in screws.record.positions.items():
        difference = np.abs(np.asarray(track) - coupled[module]).max()
        assert difference < 1e-9, (module, difference)
    tail = coupled["bam"]
    assert tail[-1] - tail[0] > 0.015  # the quick cycle's advancement, about 17.6 mm
