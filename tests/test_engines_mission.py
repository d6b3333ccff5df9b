"""The quick one-cycle mission (bringup_missions.QUICK_CYCLE) in-process on MuJoCo against the same
mission on PyBullet (conftest's ``inprocess_quick_summary``): the same mission on two integrators.
The 3-cycle cross-check and its table are in docs/results.md."""

from __future__ import annotations

import pytest
from bringup_missions import QUICK_FEED_RATE

pytestmark = pytest.mark.mission


@pytest.fixture(scope="module")
def mujoco_quick_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    from conftest import _inprocess_summary

    return _inprocess_summary(
        tmp_path_factory, "inprocess-quick-cycle-mujoco", cycles=1, feed_rate=QUICK_FEED_RATE, engine="mujoco"
    )


def _assert_budgets_agree(mj: dict, pb: dict) -> None:
    """Every term of the advancement budget within 5 %, or within 2 um where the term itself is a few
    um (the irreversible slip: stick-slip onsets in the servos' transients, where the engines part)."""
    for term in (
        "stroke_thresholds_mm",
        "contraction_shortfall_mm",
        "slip_loss_total_mm",
        "elastic_loss_total_mm",
    ):
        got, want = mj["budget"][term], pb["budget"][term]
        assert abs(got - want) <= max(0.05 * abs(want), 0.002), (term, got, want)


def test_quick_cycle_on_mujoco_agrees_with_pybullet(
    mujoco_quick_summary: dict, inprocess_quick_summary: dict
) -> None:
    mj, pb = mujoco_quick_summary, inprocess_quick_summary
    assert mj["reached_done"] and mj["cycles_completed"] == 1
    assert mj["anchor_held_every_tick"] and mj["ticks_without_held_anchor"] == 0
    assert mj["body_wall_contact_ticks"] == 0
    assert mj["advancement_mm"] == pytest.approx(pb["advancement_mm"], rel=0.01)
    _assert_budgets_agree(mj, pb)
    for pad, force in pb["peak_pad_force_n"].items():
        assert mj["peak_pad_force_n"][pad] == pytest.approx(force, rel=0.01), pad
    assert mj["sim_time_s"] == pytest.approx(pb["sim_time_s"], abs=0.05)


def _steered_quick_summary(tmp_path_factory: pytest.TempPathFactory, engine: str) -> dict:
    """The steered quick cycle (bringup_missions.STEER_OPTIONS: independent screws, 2 deg of pitch, the
    swept bore with the gauge's side cut) in-process on ``engine``: its summary with the bored axis and
    the steer block, as ``python -m bore_bringup.inprocess`` writes them."""
    from conftest import run_once

    def produce(_folder) -> dict:
        from bore_bringup.inprocess import run_mission
        from bore_bringup.summary import mission_summary
        from bore_control.config import load_robot_params, with_overrides
        from bore_sim.mission.steer import steer_summary

        robot = with_overrides(load_robot_params(), dpm__screws="independent", bpm__screws="independent")
        res = run_mission(
            robot=robot, cycles=1, feed_rate=QUICK_FEED_RATE, engine=engine, steer_pitch_yaw_deg=(2.0, 0.0)
        )
        robot, gains = res.parameters
        summary = mission_summary(res.record, robot, gains, cycles_target=gains.gait.cycles)
        summary.update(steer_summary(res.bore_path, res.steered))
        return summary

    return run_once(tmp_path_factory, f"inprocess-steered-quick-cycle-{engine}", produce)


def test_steered_quick_cycle_agrees_between_the_engines(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The tilted head boring its swept bore, the gauge cutting the wall it presses: advancement within
    0.1 % (measured 14.0936 against 14.0928 mm), the budget's terms as the unsteered cycle's, every
    section of the bored axis within 20 um (measured 3 um) and its fitted pitch within 0.05 deg
    (measured 3.404 against 3.397 deg), the same DONE tick."""
    import numpy as np

    pb = _steered_quick_summary(tmp_path_factory, "pybullet")
    mj = _steered_quick_summary(tmp_path_factory, "mujoco")
    for s in (pb, mj):
        assert s["reached_done"] and s["cycles_completed"] == 1
        assert s["ticks_without_held_anchor"] == 0 and s["body_wall_contact_ticks"] == 0
    assert mj["advancement_mm"] == pytest.approx(pb["advancement_mm"], rel=1e-3)
    _assert_budgets_agree(mj, pb)
    path_mj, path_pb = np.array(mj["bore_path"]), np.array(pb["bore_path"])
    assert path_mj.shape == path_pb.shape and len(path_pb) > 10
    assert np.abs(path_mj - path_pb).max() < 2e-5
    assert mj["steer"]["bore_pitch_deg"] == pytest.approx(pb["steer"]["bore_pitch_deg"], abs=0.05)
    assert mj["sim_time_s"] == pb["sim_time_s"]


def test_dropped_commands_on_mujoco(mujoco_quick_summary: dict) -> None:
    """The quick cycle on MuJoCo with 10 % of every module's commands lost (the graph fault mission's
    drops and seed, through the in-process loop's lockstep barrier: a lost command is the module's last
    one): DONE, anchored every tick, no hull contact, the advancement within 1 % of the fault-free
    cycle's (measured 17.5690 against 17.5570 mm; 2753 commands lost in 5475 ticks, 2749 repeated)."""
    from bore_bringup.inprocess import run_mission
    from bore_bringup.summary import mission_summary

    drops = ";".join(f"drop:/{m}/command=0.1" for m in ("ehm", "dpm", "fam", "bpm", "bam"))
    res = run_mission(cycles=1, feed_rate=QUICK_FEED_RATE, engine="mujoco", faults=drops, fault_seed=7)
    robot, gains = res.parameters
    s = mission_summary(res.record, robot, gains, cycles_target=1)
    assert res.reached_done and s["cycles_completed"] == 1
    assert s["ticks_without_held_anchor"] == 0 and s["body_wall_contact_ticks"] == 0
    # about a tenth of the 5 x ~5600 commands lost, and each one replaced by the module's last
    assert 0.08 * 5 * res.ticks < res.dropped_commands < 0.12 * 5 * res.ticks
    assert res.repeated_commands >= res.dropped_commands - 5
    assert s["advancement_mm"] == pytest.approx(mujoco_quick_summary["advancement_mm"], rel=0.01)
