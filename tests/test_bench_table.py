"""bench's CPU table: each process of the graph beside its middleware floor (the floor's recorder is
bringup's row), busiest first, the total last."""

from __future__ import annotations

import pytest
from bore_tools.bench import format_cpu_table

pytestmark = pytest.mark.unit


def test_cpu_table_beside_the_floor() -> None:
    mission = {"simulator": 2.3, "bringup": 1.1, "gait_state_machine": 0.8, "total": 4.2}
    floor = {"simulator": 1.0, "recorder": 0.75, "gait_state_machine": 0.7}
    lines = format_cpu_table(mission, floor).splitlines()
    assert lines[0].split()[-3:] == ["mission", "floor", "above"]
    rows = {line.split()[0]: [float(v) for v in line.split()[1:]] for line in lines[1:]}
    assert [line.split()[0] for line in lines[1:]] == ["simulator", "bringup", "gait_state_machine", "total"]
    assert rows["simulator"] == pytest.approx([2.3, 1.0, 1.3])
    assert rows["bringup"] == pytest.approx([1.1, 0.75, 0.35])
    assert rows["total"] == pytest.approx([4.2, 2.45, 1.75])


def test_cpu_table_alone() -> None:
    lines = format_cpu_table({"bringup": 2.7, "total": 2.7}).splitlines()
    assert lines[0].strip() == "CPU per tick (ms):"
    assert [line.split() for line in lines[1:]] == [["bringup", "2.700"], ["total", "2.700"]]
