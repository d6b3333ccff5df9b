"""bench's tables: the CPU table, each process of the graph beside its middleware floor (the floor's
recorder is bringup's row), busiest first, the total last; the engines' table and JSON keys."""

from __future__ import annotations

import pytest
from bore_tools.bench import engine_keys, format_cpu_table, format_engine_table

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


BY_ENGINE = {
    "graph": {"pybullet": {"rtf": 1.59}, "mujoco": {"rtf": 2.08}},
    "composed": {"pybullet": {"rtf": 0.64}, "mujoco": {"exit_code": 1}},
    "inprocess": {
        "pybullet": {"rtf": 7.3, "cpu_rtf": 9.2, "wall_ms_per_tick": {"world": 1.249}},
        "mujoco": {"rtf": 17.04, "cpu_rtf": 28.62, "wall_ms_per_tick": {"world": 0.412}},
    },
}


def test_engine_table_one_row_per_mode_one_column_per_engine() -> None:
    lines = format_engine_table(BY_ENGINE).splitlines()
    assert lines[1].split() == ["mode", "pybullet", "mujoco"]
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:]}
    assert rows == {
        "graph": ["1.59x", "2.08x"],
        "composed": ["0.64x", "failed"],
        "inprocess": ["7.30x", "[9.20x]", "17.04x", "[28.62x]"],
    }


def test_the_json_line_carries_every_mode_by_engine() -> None:
    keys = engine_keys(BY_ENGINE)
    assert keys["rtf_inprocess_by_engine"] == {"pybullet": 7.3, "mujoco": 17.04}
    assert keys["rtf_graph_by_engine"] == {"pybullet": 1.59, "mujoco": 2.08}
    assert keys["rtf_composed_by_engine"] == {"pybullet": 0.64, "mujoco": None}
    assert keys["cpu_rtf_inprocess_by_engine"] == {"pybullet": 9.2, "mujoco": 28.62}
    assert keys["inprocess_wall_ms_per_tick_by_engine"]["mujoco"] == {"world": 0.412}
    assert set(engine_keys({"graph": BY_ENGINE["graph"]})) == {"rtf_graph_by_engine"}
