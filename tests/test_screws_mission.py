"""The default mission with independent lead screws commanded equal: the coupled joint's mission."""

from __future__ import annotations

import numpy as np
import pytest
from bore_description.params import load_robot_params, with_overrides

pytestmark = pytest.mark.mission


def test_equal_screws_give_the_coupled_mission_to_a_nanometre(inprocess_default_positions: dict) -> None:
    """Both PMs on three screws each, the propulsion controllers sending the law's speed to all three:
    every module's position on every tick within 1e-9 m (1e-6 mm) of the coupled screws' mission (the
    suite's shared in-process default mission), so the advancement too, and the same ticks to DONE."""
    from bore_bringup.inprocess import run_mission

    robot = load_robot_params()
    assert robot.dpm.screws == "coupled" and robot.bpm.screws == "coupled"  # the reference's
    independent = with_overrides(robot, dpm__screws="independent", bpm__screws="independent")
    coupled = inprocess_default_positions
    screws = run_mission(robot=independent)
    assert screws.reached_done
    assert screws.ticks == int(coupled["ticks"])
    for module, track in screws.record.positions.items():
        difference = np.abs(np.asarray(track) - coupled[module]).max()
        assert difference < 1e-9, (module, difference)
    tail = coupled["bam"]
    assert tail[-1] - tail[0] > 0.05  # the default mission's advancement, about 53.5 mm
