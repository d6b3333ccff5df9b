"""A steered mission's set-up, checks and results: ``--steer PITCH_DEG,YAW_DEG`` (in-process, bringup).

The tilt, the BPM's follow, the checks (exit 2, each rule with its values) and the PMs' stroke ends
moved in by the screws' offsets are bore_control.steering's (``configure``); the run bores the swept
bore; here it is watched for a jam (a hull pressed on the wall harder than the PMs can
drag it: exit 6) and summarised: the bored axis, its radius against the prediction, bore_path.png.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from bore_description.params import RobotParams

    from bore_sim.plant import PlantParams
    from bore_sim.world import BoreWorld


def parse_steer(text: str) -> tuple[float, float]:
    """``PITCH_DEG,YAW_DEG`` -> (pitch, yaw) in degrees; ValueError naming the rule otherwise."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 2:
        raise ValueError(f"--steer {text!r}: expected PITCH_DEG,YAW_DEG (two numbers, e.g. 2,0)")
    try:
        pitch, yaw = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"--steer {text!r}: expected PITCH_DEG,YAW_DEG (two numbers, e.g. 2,0)") from None
    if not (math.isfinite(pitch) and math.isfinite(yaw)):
        raise ValueError(f"--steer {text!r}: the angles must be finite")
    return pitch, yaw


@dataclass(frozen=True)
class SteeredRun:
    """A steered run's set-up: bore_control.steering's ``Steer`` and its gains, the swept plant."""

    steer: Any
    gains: Any
    plant: PlantParams
    stroke_margin: float  # m, the PMs' stroke ends moved in to this
    stroke: float = 0.0  # m, the PMs' stroke per cycle between those ends
    #: the radius the body's turn per cycle bores (m) and that turn (rad; bore_control.steering)
    predicted_radius: float = math.inf
    body_turn_per_cycle: float = 0.0


def jam_reason(world: BoreWorld, robot: RobotParams, mu_body: float) -> str:
    """'' or why the bore jams: a hull pressed on the wall so hard that its friction, mu_body N,
    exceeds what a PM's screws can push (transmission.propulsion_max_force)."""
    limit = robot.transmission.propulsion_max_force
    for link, normal in world.hull_contacts().items():
        if mu_body * normal > limit:
            return (
                f"jam: {link} hull on the bore wall with {normal:.0f} N (friction {mu_body:g} x "
                f"{normal:.0f} N = {mu_body * normal:.0f} N > the PMs' {limit:g} N) at t = {world.time:.2f} s"
            )
    return ""


def steer_summary(bore_cut: np.ndarray, run: SteeredRun) -> dict[str, Any]:
    """summary.json's ``steer``, ``bore_path`` (the bored axis, m, tunnel frame) and ``curvature_radius_m``
    (a parabola fitted to the axis the robot cut past its first stroke, the head's swing into its tilt),
    with the predictions beside it: the body's turn per cycle and its radius (docs/DESIGN.md), the
    conforming arc's, and the circle fitted to the whole axis."""
    from bore_sim.dynamics.bore_path import curvature_radius, parabola_radius

    s = run.steer
    radius = parabola_radius(bore_cut, skip=run.stroke)
    circle = curvature_radius(bore_cut)
    predicted = run.predicted_radius
    pitch, yaw = bore_direction(bore_cut)
    return {
        "steer": {
            "pitch_deg": round(math.degrees(s.pitch), 6),
            "yaw_deg": round(math.degrees(s.yaw), 6),
            "bpm_pitch_deg": round(math.degrees(s.bpm_pitch), 6),
            "bpm_yaw_deg": round(math.degrees(s.bpm_yaw), 6),
            "stroke_margin_mm": round(run.stroke_margin * 1e3, 4),
            # The radius the body's turn per cycle bores, L_BB / (2 sin(beta / 2)), and the fit's error.
            "predicted_radius_m": None if math.isinf(predicted) else round(predicted, 4),
            "body_turn_deg_per_cycle": round(math.degrees(run.body_turn_per_cycle), 6),
            "radius_error": None
            if math.isinf(predicted) or math.isinf(radius)
            else round(radius / predicted - 1.0, 4),
            # The arc (d + L) / alpha of a body that conforms to the bore (which this gait does not approach).
            "conforming_arc_radius_m": None
            if math.isinf(s.predicted_radius)
            else round(s.predicted_radius, 4),
            "circle_radius_m": None if math.isinf(circle) else round(circle, 4),
            # The cut axis's mean direction (a line fitted to it) against the start's axis: while the FAM
            # still stands in the straight start, the head bores along its own tilt (docs/DESIGN.md).
            "bore_pitch_deg": round(math.degrees(pitch), 4),
            "bore_yaw_deg": round(math.degrees(yaw), 4),
        },
        "curvature_radius_m": None if math.isinf(radius) else round(radius, 4),
        "bore_path": [[round(float(v), 7) for v in p] for p in bore_cut],
    }


def bore_direction(bore_cut: np.ndarray) -> tuple[float, float]:
    """(pitch, yaw) rad of the line fitted to a bored axis by least squares (its principal direction),
    pitch > 0 down, yaw > 0 to the left (REP 103, as the steer)."""
    p = np.asarray(bore_cut, dtype=float)
    if p.shape[0] < 2:
        return 0.0, 0.0
    _, _, vt = np.linalg.svd(p - p.mean(axis=0), full_matrices=False)
    d = vt[0] if vt[0, 0] >= 0.0 else -vt[0]
    return math.atan2(-d[2], math.hypot(d[0], d[1])), math.atan2(d[1], d[0])


def plot_bore_path(bore: np.ndarray, path: Path, title: str = "") -> Path:
    """bore_path.png: the bored axis in plan view (x, y) and elevation (x, z), mm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mm = np.asarray(bore) * 1e3
    fig, (plan, side) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    plan.plot(mm[:, 0], mm[:, 1], color="tab:blue")
    plan.set_ylabel("y (mm, left +)")
    plan.set_title("plan view")
    side.plot(mm[:, 0], mm[:, 2], color="tab:red")
    side.set_ylabel("z (mm, up +)")
    side.set_xlabel("x (mm, along the start of the bore)")
    side.set_title("elevation")
    for ax in (plan, side):
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
