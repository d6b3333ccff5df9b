"""Following a plan cycle by cycle: the steering law (:mod:`bore_control.steering_law`) bound to the
gait's phases and to the robot's tilt limits (pure core, numpy; no rclpy). The steering controller
node and the in-process mission both call it.

When, in the gait's cycle (bore_control.gait):

* on entering DRILLING, from the head's pose (the estimate, or the true pose for the comparison),
  the law's head tilt: the DPM's screws hold it while the head bores its stroke;
* on entering ELONGATING_BPM, the BPM's tilt that lets the body follow the arc the head bores,
  ``beta = alpha D / (d + L)`` of the DPM's tilt alpha (bore_control.steering: the BAM and the FAM,
  both in the arc, differ in direction by D / R). The FAM is released then, so the BPM's tilt
  swings it, not a held anchor;
* on entering LOCKING_FAM (the head stands until the next DRILLING), whether the plan's end is
  reached: the head within half a stroke of it, so one more cycle would overshoot more than stop
  short. The mission then ends at this cycle's end (``GaitStateMachine.finish_after_cycle``).

The gait's interlocks stay the gait's: the tilts change only the screws' offsets about the
extension the gait commands, never an anchor's activation.

Limits. The tilt the bore needs for a curvature kappa is ``tilt_per_curvature kappa`` with
``tilt_per_curvature = d + L`` (bore_control.steering's arc prediction: FAM centre to the DPM's
plate, plate to the bit's centre, robot.yaml's lengths); the tilt is bounded by what the DPM's
strokes allow in any direction at mid-stroke, by what the EHM's clearance in the bore allows, and
by :data:`TILT_MARGIN` of the smaller. A plan whose curvature needs more is refused before the start
with the segment and the limit named (:func:`plan_problems`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from bore_description.params import RobotParams
from bore_description.screw_platform import ScrewPlatform, clearance_tilt_limit
from numpy.typing import ArrayLike

from bore_control.plan import Arc, BorePlan, Waypoints
from bore_control.steering import arc_lengths
from bore_control.steering_law import SteeringCommand, SteeringLimits, steer

#: fraction of the binding tilt limit the law may use at most (the tilt servo overshoots a little, and
#: the tilt that closes an offset comes on top of the plan's own; chosen)
TILT_MARGIN = 0.8
#: rad: the head tilt the steering asks at most by default, 3 deg. Why not the 6 deg that TILT_MARGIN
#: of the clearance allows: the PMs' stroke ends move in by the largest tilted screw's offset, about
#: 1 mm per degree (bore_control.steering.stroke_margin_needed), so every degree of allowed tilt costs
#: 2 mm of the 20 mm stroke in every cycle, curved or straight: 3 deg leaves 13.7 mm per cycle and
#: follows radii down to 6.4 m; 6 deg would follow 3.2 m at 7.9 mm per cycle (chosen; ``max_tilt``).
DEFAULT_MAX_TILT = math.radians(3.0)
#: m: the law's lookahead on this robot. The law asks a tilt of 2 (d + L) / lookahead^2 per metre of
#: offset; measured on the straight (true pose, side-cut bore), the bore's height changes by about 2 mm
#: per degree of pitch held through a cycle, so the 0.09 m of the law's default asks 4.8 deg per mm, a
#: loop gain of about 10 per cycle: the tilt saturates and alternates from cycle to cycle. 0.4 m asks
#: 0.24 deg per mm, a loop gain of about 0.5 (chosen from that one measurement; provisional).
DEFAULT_LOOKAHEAD = 0.4
#: gait states (bore_control.gait.GaitState values) at which the follower acts
DRILLING, ELONGATING_BPM, LOCKING_FAM = 2, 3, 4


def tilt_limits(robot: RobotParams) -> tuple[float, str]:
    """The largest head tilt (rad) in every direction and the limit that binds: the DPM's strokes
    (the worst direction at mid-stroke) or the EHM's clearance in the bore."""
    platform = ScrewPlatform.from_params(robot, "dpm")
    stroke = min(platform.stroke_tilt_limit(d) for d in np.linspace(0.0, 2.0 * math.pi, 73))
    g = robot.geometry
    clearance = clearance_tilt_limit(0.5 * g.module_diameter, robot.ehm.body_length, 0.5 * g.drill_diameter)
    if stroke <= clearance:
        return stroke, f"the DPM's screw strokes ({math.degrees(stroke):.3g} deg in the worst direction)"
    return clearance, f"the EHM's clearance in the bore ({math.degrees(clearance):.3g} deg)"


def max_tilt_problems(robot: RobotParams, max_tilt: float) -> list[str]:
    """Why ``max_tilt`` (rad) cannot be the steering's largest tilt (empty: it can)."""
    limit, binding = tilt_limits(robot)
    if not (math.isfinite(max_tilt) and 0.0 < max_tilt <= TILT_MARGIN * limit):
        return [
            f"max tilt = {math.degrees(max_tilt):.4g} deg: out of range, valid range (0, "
            f"{math.degrees(TILT_MARGIN * limit):.3g}] deg ({TILT_MARGIN:g} of {binding})"
        ]
    return []


def robot_limits(
    robot: RobotParams, max_tilt: float = DEFAULT_MAX_TILT, lookahead: float = DEFAULT_LOOKAHEAD
) -> SteeringLimits:
    """The law's limits for this robot: ``tilt_per_curvature = d + L``, ``max_tilt``, ``max_curvature``
    what that tilt bores, ``lookahead``; the other fields the law's defaults. ValueError for a tilt
    beyond the limits."""
    problems = max_tilt_problems(robot, max_tilt)
    if problems:
        raise ValueError(problems[0])
    d, length, _ = arc_lengths(robot)
    return replace(
        SteeringLimits(),
        tilt_per_curvature=d + length,
        max_tilt=max_tilt,
        max_curvature=max_tilt / (d + length),
        lookahead=lookahead,
    )


def smallest_radius(robot: RobotParams, max_tilt: float = DEFAULT_MAX_TILT) -> float:
    """The smallest plan radius (m) this robot follows by the arc prediction within ``max_tilt``."""
    limits = robot_limits(robot, max_tilt)
    return limits.tilt_per_curvature / limits.max_tilt


def segment_curvatures(plan: BorePlan) -> list[float]:
    """The largest curvature (1/m) of each segment (0 for a straight)."""
    out = []
    for seg in plan.segments:
        if isinstance(seg, Arc):
            out.append(1.0 / seg.radius)
        elif isinstance(seg, Waypoints):
            out.append(float(seg.max_curvature))
        else:
            out.append(0.0)
    return out


def plan_problems(plan: BorePlan, robot: RobotParams, limits: SteeringLimits | None = None) -> list[str]:
    """Why this robot cannot follow ``plan`` (empty: it can): a start that is not the bore's start
    (the origin, along +x: the plan is given in the bore's start frame), a segment tighter than the
    tilt limit allows, each with the segment and the limit named."""
    limits = limits if limits is not None else robot_limits(robot)
    problems: list[str] = []
    if np.linalg.norm(plan.start_position) > 1e-9:
        problems.append(
            f"start.position = {plan.start_position.tolist()}: must be [0, 0, 0], the bore's start (the "
            "bit's tip at the start face; the plan is given in the bore's start frame)"
        )
    if not np.allclose(plan.start_frame, np.eye(3), atol=1e-9):
        problems.append(
            "start.azimuth, start.elevation: must be 0, the axis of the tunnel the robot starts in"
        )
    for i, (seg, kappa) in enumerate(zip(plan.segments, segment_curvatures(plan), strict=True)):
        if kappa <= limits.max_curvature * (1.0 + 1e-9):
            continue
        kind = type(seg).__name__.lower()
        need = math.degrees(limits.tilt_per_curvature * kappa)
        problems.append(
            f"segment {i} ({kind}): radius {1.0 / kappa:.3g} m needs a head tilt of {need:.3g} deg, beyond "
            f"the steering's max tilt of {math.degrees(limits.max_tilt):.3g} deg; the smallest radius it "
            f"follows is {1.0 / limits.max_curvature:.3g} m (tilt = (d + L) / R, d + L = "
            f"{limits.tilt_per_curvature:.3g} m; a larger max tilt, up to {TILT_MARGIN:g} of the tilt limit, "
            "costs stroke per cycle)"
        )
    return problems


@dataclass(frozen=True)
class CycleDecision:
    """What the follower asks at a gait state's entry (None: no change)."""

    dpm_tilt: tuple[float, float] | None = None  # (pitch, yaw) rad, head frame
    bpm_tilt: tuple[float, float] | None = None
    finish: bool = False  # end the mission at this cycle's end
    command: SteeringCommand | None = None


class PlanFollower:
    """The plan, the limits and the last tilts; :meth:`on_state` at each gait state's entry."""

    def __init__(self, robot: RobotParams, plan: BorePlan, limits: SteeringLimits) -> None:
        self.plan = plan
        self.limits = limits
        d, length, body = arc_lengths(robot)
        self.bpm_ratio = body / (d + length)
        platform = ScrewPlatform.from_params(robot, "dpm")
        drill_stroke = platform.stroke  # an upper bound of one cycle's advance
        self.finish_distance = 0.5 * drill_stroke
        self.tilt = (0.0, 0.0)
        self.commands: list[SteeringCommand] = []
        self.finished = False

    def set_stroke(self, stroke: float) -> None:
        """One cycle's advance (m, the gait's drilling stroke): the end is reached within half of it."""
        self.finish_distance = 0.5 * float(stroke)

    def on_state(self, state: int, position: ArrayLike, frame: ArrayLike) -> CycleDecision:
        """At the entry to gait state ``state``, the head at ``position`` with ``frame`` (columns = the
        head's x, y, z; the bore's start frame)."""
        if state == DRILLING:
            cmd = steer(self.plan, position, frame, self.limits, self.tilt)
            self.tilt = (cmd.pitch, cmd.yaw)
            self.commands.append(cmd)
            return CycleDecision(dpm_tilt=self.tilt, command=cmd)
        if state == ELONGATING_BPM:
            return CycleDecision(bpm_tilt=(self.bpm_ratio * self.tilt[0], self.bpm_ratio * self.tilt[1]))
        if state == LOCKING_FAM and not self.finished:
            s = self.plan.nearest(np.asarray(position, dtype=float))
            if s >= self.plan.length - self.finish_distance:
                self.finished = True
                return CycleDecision(finish=True)
        return CycleDecision()


def worst_tilt(robot: RobotParams, max_tilt: float) -> tuple[float, float]:
    """The (pitch, yaw) rad of magnitude ``max_tilt`` whose screws need the largest stroke margin
    (bore_control.steering.stroke_margin_needed): the margin a closed loop must keep, whatever it asks."""
    from bore_control.steering import plan_steer, stroke_margin_needed

    best, worst = -1.0, (max_tilt, 0.0)
    for d in np.linspace(0.0, 2.0 * math.pi, 73):
        pitch, yaw = max_tilt * math.sin(d), -max_tilt * math.cos(d)
        margin = stroke_margin_needed(robot, plan_steer(robot, pitch, yaw))
        if margin > best:
            best, worst = margin, (pitch, yaw)
    return worst
