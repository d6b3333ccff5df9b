"""The steering law: once per gait cycle, from the head's estimated pose and the plan, the head tilt
to hold during the next DRILLING phase.

A pure core (numpy; no rclpy) in bore_control beside the estimator whose pose it reads.

Law: 3-D pure pursuit. The head at p with axis t (the estimate) takes the plan's point nearest to it,
s*, and the target g on the plan a lookahead distance ahead, g = plan(s* + lookahead). The circle
through p, tangent to t, through g has the curvature

    kappa = 2 sin(alpha) / |g - p|,     alpha = the angle between t and g - p,

toward n, the part of g - p across t (normalised). Why pure pursuit and not an MPC: the robot moves
by one stroke per cycle (about 18 mm) and holds one tilt per DRILLING phase, so the law needs only the
curvature to hold over the next stroke; pure pursuit gives exactly that, is exact on a plan arc (the
head on the circle, tangent to it: kappa = 1/R for any lookahead), has one gain (the lookahead: longer
is smoother and slower to close an offset) and no model to identify; an MPC needs the tilt-to-bore
response of the plant, which part 1 of steering measures. The curvature is clipped to the plan's
smallest radius (the plant cannot bore tighter) and turned into a tilt by the bore's response

    tilt = tilt_per_curvature * kappa * (t x n)      (a rotation vector, then its head-frame y, z parts)

(three-point geometry: the bit and the FAM's pads as the two supports L apart, a head tilted by d
cuts kappa = 2 d / L, so tilt_per_curvature = L / 2; PROVISIONAL: L = 0.3 m, bit to FAM from
robot.yaml, until part 1 measures the radius a fixed tilt bores). The tilt is clipped to
``max_tilt`` (the tilt limit part 1 states) and its change per cycle to ``max_tilt_step``.
Signs, REP 103 in the head's frame: ``yaw`` > 0 turns left (about the head's z), ``pitch`` > 0 dives
(about the head's y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from bore_control.plan import PROVISIONAL_MIN_RADIUS_M, BorePlan

#: m: tilt per curvature, L / 2 of the three-point geometry with L = 0.3 m (PROVISIONAL, see above)
PROVISIONAL_TILT_PER_CURVATURE_M = 0.15


@dataclass(frozen=True)
class SteeringLimits:
    """The law's gain and limits (SI; angles in rad)."""

    #: m, ahead of the nearest plan point: a few strokes (5 x 18 mm)
    lookahead: float = 0.09
    #: 1/m: the plan's smallest radius (bore_control.plan.PROVISIONAL_MIN_RADIUS_M)
    max_curvature: float = 1.0 / PROVISIONAL_MIN_RADIUS_M
    tilt_per_curvature: float = PROVISIONAL_TILT_PER_CURVATURE_M
    #: rad: the head tilt the screws and the bore's clearance allow (PROVISIONAL: part 1 states it)
    max_tilt: float = math.radians(5.0)
    #: rad per cycle: how far the tilt may change from one DRILLING phase to the next
    max_tilt_step: float = math.radians(2.0)
    #: m: the plan's end is reached when the head's nearest plan point is this close to it
    end_tolerance: float = 0.002

    def __post_init__(self) -> None:
        problems = [
            f"{name} = {value!r}: out of range, valid range (0, inf)"
            for name, value in vars(self).items()
            if not (math.isfinite(value) and value > 0)
        ]
        if problems:
            raise ValueError("invalid steering limits: " + "; ".join(problems))


@dataclass(frozen=True)
class SteeringCommand:
    """One cycle's output: the tilt (rad, head frame) and what it was computed from."""

    pitch: float
    yaw: float
    #: 1/m, the curvature asked of the bore (after the curvature limit)
    curvature: float
    #: m: the arc length of the plan point nearest the head
    s: float
    #: m: the head's offset from that point along the plan frame's y (left) and z (up)
    lateral_error: float
    vertical_error: float
    #: which limit bound: "", "curvature", "tilt", "tilt step" (the last that applied)
    limited: str
    end_reached: bool


def steer(
    plan: BorePlan,
    position: ArrayLike,
    frame: ArrayLike,
    limits: SteeringLimits = SteeringLimits(),
    previous_tilt: tuple[float, float] = (0.0, 0.0),
) -> SteeringCommand:
    """The tilt for the next DRILLING phase of a head at ``position`` with frame ``frame`` (3x3, columns
    = head x, y, z in the tunnel frame), the last cycle's tilt ``previous_tilt`` (pitch, yaw)."""
    p = np.asarray(position, dtype=float)
    r = np.asarray(frame, dtype=float)
    t = r[:, 0]
    s_near = plan.nearest(p)
    near = plan.sample(s=[s_near])
    error = p - near.position[0]
    lateral, vertical = float(error @ near.frame[0][:, 1]), float(error @ near.frame[0][:, 2])
    end_reached = s_near >= plan.length - limits.end_tolerance
    target = plan.sample(s=[min(s_near + limits.lookahead, plan.length)]).position[0]
    if s_near + limits.lookahead > plan.length:  # past the end: carry the plan's last tangent on
        target = target + (s_near + limits.lookahead - plan.length) * plan.end_pose()[1][:, 0]
    to_target = target - p
    distance = float(np.linalg.norm(to_target))
    across = to_target - (to_target @ t) * t
    limited = ""
    if distance < 1e-12 or np.linalg.norm(across) < 1e-12 * max(distance, 1e-12):
        kappa, normal = 0.0, np.zeros(3)
    else:
        normal = across / np.linalg.norm(across)
        sin_alpha = float(np.linalg.norm(across)) / distance
        kappa = 2.0 * sin_alpha / distance if to_target @ t > 0 else math.inf  # behind: turn hard
    if kappa > limits.max_curvature:
        kappa, limited = limits.max_curvature, "curvature"
    rotation = limits.tilt_per_curvature * kappa * np.cross(t, normal)  # tunnel frame
    local = r.T @ rotation
    tilt = np.array([local[1], local[2]])  # (pitch about head y, yaw about head z)
    magnitude = float(np.linalg.norm(tilt))
    if magnitude > limits.max_tilt:
        tilt *= limits.max_tilt / magnitude
        limited = "tilt"
    step = tilt - np.asarray(previous_tilt, dtype=float)
    step_norm = float(np.linalg.norm(step))
    if step_norm > limits.max_tilt_step:
        tilt = np.asarray(previous_tilt, dtype=float) + step * (limits.max_tilt_step / step_norm)
        limited = "tilt step"
    return SteeringCommand(
        float(tilt[0]), float(tilt[1]), float(kappa), s_near, lateral, vertical, limited, bool(end_reached)
    )
