"""The advancement budget (ideal -> measured, term by term) on synthetic records (no ROS)."""

from __future__ import annotations

import numpy as np
import pytest
from bore_sim.mission.slip_budget import format_budget, slip_budget
from test_summary import synthetic

pytestmark = pytest.mark.unit

STROKE_MAX = 0.020
K_T = 5.0e5


def test_budget_terms_add_up_to_the_advancement() -> None:
    rec = synthetic(cycles=2, fam_slip_per_contraction=0.002, stroke=0.018).build()
    b = slip_budget(rec, stroke_max=STROKE_MAX, pad_tangential_stiffness=K_T)
    assert b.ideal_mm == pytest.approx(40.0)
    assert b.stroke_thresholds_mm == pytest.approx(4.0, abs=1e-9)
    assert b.contraction_shortfall_mm == pytest.approx(0.0, abs=1e-9)
    # The FAM slid 2 mm back in each contraction, while the BAM was released: that reaches the tail.
    assert b.slip_mm["CONTRACTING_BPM"]["fam"] == pytest.approx(4.0, abs=1e-9)
    # While both grip (drilling), the FAM's motion moves the face, not the tail: not counted.
    assert b.slip_mm["DRILLING"]["fam"] == 0.0
    assert b.advancement_mm == pytest.approx(32.0, abs=1e-9)
    assert b.left_over_mm == pytest.approx(0.0, abs=1e-9)
    table = format_budget(b)
    assert "slip FAM CONTRACTING_BPM" in table and "= advancement" in table


def test_pad_deflection_is_elastic_not_slip() -> None:
    rec = synthetic(cycles=1, fam_slip_per_contraction=0.0).build()
    elongating = np.flatnonzero(rec.state == 3)
    bam = rec.anchors["bam"]
    # The BAM's pads take up to 50 N each against the push of the BPM, and its base yields by F/k.
    load = np.linspace(0.0, 50.0, elongating.size)
    bam.axial_friction[elongating] = load[:, None]
    after = elongating[-1] + 1
    bam.axial_friction[after:] = 50.0
    shift = -load / K_T
    bam.axial_position[elongating] += shift
    bam.axial_position[after:] += shift[-1]
    b = slip_budget(rec, stroke_max=STROKE_MAX, pad_tangential_stiffness=K_T)
    assert b.elastic_mm["ELONGATING_BPM"]["bam"] == pytest.approx(50.0 / K_T * 1e3, rel=1e-6)
    assert b.slip_mm["ELONGATING_BPM"]["bam"] == pytest.approx(0.0, abs=1e-9)


BAD = [
    ({"stroke_max": 0.0}, "stroke_max"),
    ({"pad_tangential_stiffness": float("nan")}, "pad_tangential_stiffness"),
]


@pytest.mark.parametrize(("kwargs", "name"), BAD)
def test_bad_parameters_are_named(kwargs: dict, name: str) -> None:
    rec = synthetic(cycles=1).build()
    args = {"stroke_max": STROKE_MAX, "pad_tangential_stiffness": K_T} | kwargs
    with pytest.raises(ValueError, match=name):
        slip_budget(rec, **args)


@pytest.mark.mission
def test_mechanism_figure_is_drawn(tmp_path) -> None:
    from bore_sim.mission.plots import plot_slip_mechanism

    rec = synthetic(cycles=1).build()
    out = tmp_path / "mechanism.png"
    plot_slip_mechanism(rec, out, friction_coefficient=0.5, cycle=0)
    assert out.stat().st_size > 10_000


def test_slip_study_figure_and_table_from_sweep_rows(tmp_path) -> None:
    import csv

    from bore_sim.mission.slip_study import main

    cols = [
        "point",
        "gait.anchoring_force",
        "soil.friction_coefficient",
        "status",
        "advancement_mm",
        "budget_slip_ELONGATING_BPM_bam_mm",
        "budget_elastic_ELONGATING_BPM_bam_mm",
    ]
    with (tmp_path / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for i, (force, mu) in enumerate([(150, 0.3), (250, 0.3), (150, 0.5), (250, 0.5)]):
            w.writerow(
                {
                    "point": i,
                    "gait.anchoring_force": force,
                    "soil.friction_coefficient": mu,
                    "status": "ok",
                    "advancement_mm": 50.0,
                    "budget_slip_ELONGATING_BPM_bam_mm": 1.0 / force,
                    "budget_elastic_ELONGATING_BPM_bam_mm": 0.2,
                }
            )
    assert main([str(tmp_path)]) == 0
    assert (tmp_path / "slip_vs_force.png").stat().st_size > 10_000
    # A sweep that does not vary the anchoring force cannot make this figure: refused, named.
    (tmp_path / "results.csv").write_text("point,soil.friction_coefficient,status\n0,0.3,ok\n")
    assert main([str(tmp_path)]) == 2


def test_inprocess_runner_refuses_a_negative_face_mass_by_name(capsys) -> None:
    from bore_bringup.inprocess import EXIT_BAD_PARAMETERS, main

    assert main(["--out", "/nonexistent-never-written", "--face-sliding-mass", "-1"]) == EXIT_BAD_PARAMETERS
    assert "drilling.face_sliding_mass = -1.0" in capsys.readouterr().err
