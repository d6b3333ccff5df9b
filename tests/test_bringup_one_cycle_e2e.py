"""End to end, one cycle with every node in one process (``--composed``, one executor, still over ROS
topics): determinism against the in-process loop; and the first cycle of the graph in processes.

Determinism: lockstep makes every run the same computation, so the composed run (the quick cycle,
bringup_missions.QUICK_CYCLE) and the in-process loop (the same core code without middleware) must
give identical summaries, and the first cycle of the default mission (every node its own process,
3 cycles, test_bringup_e2e.py) must be the 1-cycle in-process mission's cycle. The missions
(``default_run``, ``composed_run``: conftest.py, bringup_missions.py) run once per session.
"""

from __future__ import annotations

import pytest
from bore_bringup.summary import comparable
from bringup_missions import assert_no_tick_timed_out

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]


def test_composed_equals_in_process_loop(composed_run: tuple, inprocess_quick_summary: dict) -> None:
    """The graph in one executor and the core loop without middleware: the same computation."""
    _, proc, composed = composed_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_no_tick_timed_out(composed_run)
    assert composed["reached_done"] and composed["cycles_completed"] == 1
    assert comparable(composed) == comparable(inprocess_quick_summary)


def test_two_lockstep_runs_have_the_same_first_cycle(default_run: tuple, inprocess_summary: dict) -> None:
    """Every node its own process (3 cycles) vs the in-process loop asked for 1 cycle: the same first
    cycle, to the bit; neither the middleware nor the number of cycles asked for changes it.

    Needs each controller to use exactly the activation of tick k-1 at tick k (DESIGN.md), also
    when the gait's activation k reaches it before its own state k."""
    assert default_run[1].returncode == 0, default_run[1].stderr[-3000:]
    assert_no_tick_timed_out(default_run)
    graph = default_run[2]
    assert graph["cycles_completed"] == 3 and inprocess_summary["cycles_completed"] == 1
    assert graph["advancement_per_cycle_mm"][0] == inprocess_summary["advancement_per_cycle_mm"][0]


@pytest.mark.mission
def test_first_cycle_does_not_depend_on_the_cycles_asked_for(
    inprocess_summary: dict, inprocess_default_summary: dict
) -> None:
    """The in-process loop: the default mission's first cycle is the 1-cycle mission's cycle."""
    assert inprocess_default_summary["cycles_completed"] == 3
    first = inprocess_default_summary["advancement_per_cycle_mm"][0]
    assert first == inprocess_summary["advancement_per_cycle_mm"][0]
