"""Open-loop steering: a constant head tilt that the DPM's three screws hold while the gait runs, the
BPM's tilt that lets the body follow the arc, the limits a tilt must respect (pure core, numpy).

A tilt (pitch theta, yaw psi; REP 103: theta > 0 turns the head down, psi > 0 to the left) is held by
offsetting each screw from the plate's mean extension by o_i = a y_i + b z_i (screw_platform (1), (3)):
every screw gets the position law's speed plus ``TILT_GAIN`` (1/s) times its offset error, so the
extension follows the gait exactly as with coupled screws and the tilt is a screw-length difference
that the lead screws, not back-drivable, keep.

The arc of a body that conforms to its bore (``Steer.predicted_radius``; the open-loop gait does not
approach it: what it bores is the body's turn per cycle, :func:`transient_radius`, docs/DESIGN.md). In a
bore of radius R the anchored FAM lies along the tangent at its centre F and the bit along the tangent
at its centre B; between them the head's axis turns by alpha, the tilt, at the DPM's plate P. Along a
circle the tangent turns by the arc length over R, and F -> P -> B is, to first order in alpha, the arc
from F to B, so

    R = (d + L) / alpha,     d = |F P| (FAM centre to the DPM's plate), L = |P B| (plate to bit centre)

with d at the DPM's mid-stroke. The BAM and the FAM, both anchored in the same arc, differ in
direction by D / R (D = |BAM centre - FAM centre|, the BPM at mid-stroke), so the BPM follows with
beta = alpha D / (d + L) in the same plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from bore_description.params import RobotParams
from bore_description.screw_platform import PlatePose, ScrewPlatform, clearance_tilt_limit

if TYPE_CHECKING:
    from bore_control.config import Gains

#: 1/s: the screws' offset error becomes a speed at this rate (a 2 mm offset is set in about a
#: second at 1/s and well inside the 9.5 mm/s screw speed; chosen).
TILT_GAIN = 2.0
#: m: kept between a tilted plate's screws and their stroke ends beyond the offsets (the tilt loop's
#: tracking error is well below it; chosen).
TILT_STROKE_MARGIN = 2.5e-4


@dataclass(frozen=True)
class Steer:
    """A constant tilt of the DPM's plate (rad) and the BPM's that follows it."""

    pitch: float
    yaw: float
    bpm_pitch: float
    bpm_yaw: float
    predicted_radius: float  # m, R = (d + L) / alpha (inf for no tilt)


def arc_lengths(robot: RobotParams) -> tuple[float, float, float]:
    """(d, L, D) of the prediction (m): FAM centre to the DPM's plate at mid-stroke, the plate to the bit's
    centre, the BAM's centre to the FAM's with the BPM at mid-stroke (robot.yaml's lengths)."""
    dpm, bpm = robot.dpm, robot.bpm
    mid_dpm = 0.5 * (dpm.stroke_min + dpm.stroke_max)
    mid_bpm = 0.5 * (bpm.stroke_min + bpm.stroke_max)
    d = 0.5 * robot.fam.body_length + 0.5 * dpm.length + mid_dpm
    length = 0.5 * dpm.length + robot.ehm.body_length + 0.5 * robot.ehm.drill_length
    body = 0.5 * robot.bam.body_length + bpm.length + mid_bpm + 0.5 * robot.fam.body_length
    return d, length, body


def chain_length(robot: RobotParams) -> float:
    """L_BB (m): the BAM's centre to the bit's centre with both PMs at mid-stroke (their sum while the BPM
    elongates and the DPM contracts)."""
    dpm, bpm = robot.dpm, robot.bpm
    strokes = 0.5 * (dpm.stroke_min + dpm.stroke_max) + 0.5 * (bpm.stroke_min + bpm.stroke_max)
    return (
        0.5 * robot.bam.body_length
        + bpm.length
        + robot.fam.body_length
        + dpm.length
        + robot.ehm.body_length
        + 0.5 * robot.ehm.drill_length
        + strokes
    )


def body_turn_per_cycle(robot: RobotParams, steer: Steer, stroke: float) -> float:
    """rad: how far the whole robot turns toward the tilt in one cycle of ``stroke`` (m) while its BPM holds
    the follow tilt beta (docs/DESIGN.md): in ELONGATING_BPM the BPM pushes the FAM by the stroke along the
    BAM's axis while the DPM draws it along its own toward the standing head, so the vector from the BAM
    to the bit gains stroke 2 sin(beta / 2) across the axis; the BAM and the bit keep their places, so
    the chain turns by that over L_BB."""
    beta = math.hypot(steer.bpm_pitch, steer.bpm_yaw)
    return 2.0 * stroke * math.sin(0.5 * beta) / chain_length(robot)


def transient_radius(robot: RobotParams, steer: Steer) -> float:
    """m: the radius the bore turns with while the body turns by :func:`body_turn_per_cycle` per stroke,
    L_BB / (2 sin(beta / 2)) (any stroke; inf without a follow tilt)."""
    beta = math.hypot(steer.bpm_pitch, steer.bpm_yaw)
    return chain_length(robot) / (2.0 * math.sin(0.5 * beta)) if beta > 0.0 else math.inf


def plan_steer(robot: RobotParams, pitch: float, yaw: float) -> Steer:
    """The tilts and the predicted radius for a head tilt of ``pitch``, ``yaw`` (rad)."""
    d, length, body = arc_lengths(robot)
    alpha = math.hypot(pitch, yaw)
    ratio = body / (d + length)
    radius = (d + length) / alpha if alpha > 0.0 else math.inf
    return Steer(pitch, yaw, ratio * pitch, ratio * yaw, radius)


def tilt_offsets(platform: ScrewPlatform, pitch: float, yaw: float) -> np.ndarray:
    """Each screw's offset from the mean extension that tilts the plate by ``pitch``, ``yaw`` (m)."""
    return platform.lengths(PlatePose(0.0, pitch, yaw))


def stroke_margin_needed(robot: RobotParams, steer: Steer) -> float:
    """The margin (m) the PMs' strokes must end short of their limits so that every tilted screw stays
    within them at both ends of the gait's stroke: the largest screw offset plus TILT_STROKE_MARGIN."""
    worst = 0.0
    for module, (pitch, yaw) in (
        ("dpm", (steer.pitch, steer.yaw)),
        ("bpm", (steer.bpm_pitch, steer.bpm_yaw)),
    ):
        offsets = tilt_offsets(ScrewPlatform.from_params(robot, module), pitch, yaw)
        worst = max(worst, float(np.abs(offsets).max()))
    return worst + TILT_STROKE_MARGIN


def steer_problems(robot: RobotParams, pitch: float, yaw: float) -> list[str]:
    """What makes a steer impossible, each with its rule and values (empty: none)."""
    problems: list[str] = []
    for name, value in (("pitch", pitch), ("yaw", yaw)):
        if not math.isfinite(value):
            problems.append(f"steer {name} = {value!r}: must be a finite angle")
    if problems:
        return problems
    for module in ("dpm", "bpm"):
        screws = robot.propulsion(module).screws
        if screws != "independent":
            problems.append(
                f"--steer needs independent screws: {module}.screws = {screws!r} (valid: independent; "
                "inprocess --screws independent)"
            )
    steer = plan_steer(robot, pitch, yaw)
    alpha = math.hypot(pitch, yaw)
    direction = math.atan2(pitch, -yaw) if alpha > 0.0 else 0.0  # the nut furthest forward, (y, z) angle
    for module, tilt in (("dpm", alpha), ("bpm", math.hypot(steer.bpm_pitch, steer.bpm_yaw))):
        platform = ScrewPlatform.from_params(robot, module)
        limit = platform.stroke_tilt_limit(direction)
        if tilt > limit:
            problems.append(
                f"steer tilt of the {module} = {math.degrees(tilt):.3g} deg: beyond what its screws' stroke "
                f"allows in that direction at mid-stroke, {math.degrees(limit):.3g} deg "
                f"(atan(stroke / (r span)), r = {platform.radius:g} m)"
            )
    g = robot.geometry
    clearance = clearance_tilt_limit(0.5 * g.module_diameter, robot.ehm.body_length, 0.5 * g.drill_diameter)
    if alpha > clearance:
        problems.append(
            f"steer tilt = {math.degrees(alpha):.3g} deg: beyond the tunnel's clearance for the EHM body, "
            f"{math.degrees(clearance):.3g} deg (a {robot.ehm.body_length:g} m hull of radius "
            f"{0.5 * g.module_diameter:g} m pivoting in the {g.drill_diameter:g} m bore)"
        )
    return problems


class TiltHold:
    """The screws' speeds that keep a plate's tilt while the position law drives its extension."""

    def __init__(self, platform: ScrewPlatform, pitch: float, yaw: float, gain: float = TILT_GAIN) -> None:
        self.offsets = tilt_offsets(platform, pitch, yaw)
        self.gain = float(gain)

    def velocities(self, extension_speed: float, screw_positions: list[float]) -> list[float]:
        mean = (screw_positions[0] + screw_positions[1] + screw_positions[2]) / 3.0
        return [
            extension_speed + self.gain * (float(o) - (float(p) - mean))
            for o, p in zip(self.offsets, screw_positions, strict=True)
        ]


def configure(
    robot: RobotParams, gains: Gains, pitch_deg: float, yaw_deg: float
) -> tuple[Steer | None, Gains, float, list[str]]:
    """A steer of ``pitch_deg``, ``yaw_deg`` for this robot and these gains: (the steer, the gains with
    the PMs' stroke ends moved in to the margin the tilted screws need, that margin in m, problems)."""
    from bore_control.config import ParameterError, pm_threshold, with_overrides

    pitch, yaw = math.radians(pitch_deg), math.radians(yaw_deg)
    problems = steer_problems(robot, pitch, yaw)
    if problems:
        return None, gains, 0.0, problems
    steer = plan_steer(robot, pitch, yaw)
    margin = max(pm_threshold(gains.gait), stroke_margin_needed(robot, steer))
    field = (
        "load_aware_stroke_margin" if gains.gait.stroke_end == "actuator_margin" else "pm_safety_threshold"
    )
    try:
        gains = with_overrides(gains, **{f"gait__{field}": margin})
    except ParameterError as exc:
        return (
            None,
            gains,
            margin,
            [
                f"steer {pitch_deg:g},{yaw_deg:g} deg: the tilted screws need the strokes to end "
                f"{margin * 1e3:.3g} mm short of their limits, gait.{field}: {exc}"
            ],
        )
    return steer, gains, margin, []
