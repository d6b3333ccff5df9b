"""`ros2 run bore_sim bringup` stays an alias of `ros2 run bore_bringup bringup` for one release."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.unit


def test_bore_sim_bringup_runs_the_bore_bringup_command() -> None:
    import bore_sim.bringup as alias
    from bore_bringup.bringup import main

    assert alias.main is main


def test_both_executables_are_installed() -> None:
    from bore_bringup.processes import find_executable

    assert len(find_executable("bore_bringup", "bringup")) == 1
    assert len(find_executable("bore_sim", "bringup")) == 1
