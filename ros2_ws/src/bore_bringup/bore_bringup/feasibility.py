"""What makes a mission impossible once the soil is known: checks of the mission layer, before
anything starts. Pure Python.

The controllers never read the plant's parameters (the load-aware feed measures the load); the
mission layer may, so it can refuse what the gait's limits would only find out after minutes of
sim time. :func:`bore_control.config.mission_problems` covers what the two control files alone rule
out; this adds what the soil's cutting law rules out.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bore_control.config import Gains, RobotParams


def drilling_problems(robot: RobotParams, gains: Gains, drilling: Any) -> list[str]:
    """Problems of drilling the DPM's stroke in this soil (``drilling``: the world's
    :class:`bore_sim.dynamics.drilling.DrillingModel`) at ``gait.mission_feed_rate``.

    At the drilling speed the cutting moment and the feed force grow with the feed per revolution.
    The load-aware feed keeps them within ``gait.feed_torque_fraction x transmission.drill_max_torque``
    and ``gait.feed_force_limit``: the steady feed it can keep is the mission feed scaled down to
    the tighter one. Refused: a steady feed below ``gait.feed_scale_min`` of the mission feed (the
    gait never scales lower, so the bit would be overloaded), or one at which the stroke takes
    longer than ``gait.drilling_time_limit`` (the mission could only stop on it).
    """
    from bore_control.config import pm_threshold

    g = gains.gait
    tx = robot.transmission
    speed = robot.drilling.drilling_speed
    feed = g.mission_feed_rate
    moment = float(drilling.cutting_moment(feed, speed))
    force = float(drilling.feed_force(feed, speed))
    torque_limit = g.feed_torque_fraction * tx.drill_max_torque
    scale = min(
        1.0, torque_limit / moment if moment > 0 else 1.0, g.feed_force_limit / force if force > 0 else 1.0
    )
    by = (
        "drill torque"
        if moment > 0 and torque_limit / moment <= g.feed_force_limit / max(force, 1e-300)
        else "feed force"
    )
    load = (
        f"steady cutting moment {moment:.3g} N m and feed force {force:.3g} N at gait.mission_feed_rate = "
        f"{feed:g} m/s and drilling.drilling_speed = {speed:g} rad/s (k_c = "
        f"{drilling.specific_cutting_force:.4g} N/mm^2); limits gait.feed_torque_fraction x "
        f"transmission.drill_max_torque = {g.feed_torque_fraction:g} x {tx.drill_max_torque:g} = "
        f"{torque_limit:g} N m, gait.feed_force_limit = {g.feed_force_limit:g} N"
    )
    problems: list[str] = []
    if scale < g.feed_scale_min:
        problems.append(
            f"gait.mission_feed_rate = {feed!r}: the {by} limit allows only {scale:.3g} of it, below "
            f"gait.feed_scale_min = {g.feed_scale_min:g} ({load})"
        )
        return problems
    travel = (robot.dpm.stroke_max - robot.dpm.stroke_min) - 2.0 * pm_threshold(g) - g.position_tolerance
    steady = feed * scale
    need = travel / steady
    if need > g.drilling_time_limit:
        problems.append(
            f"gait.drilling_time_limit = {g.drilling_time_limit!r}: the DPM's {travel * 1e3:.4g} mm at the "
            f"{steady:.3g} m/s the {by} limit allows need {need:.4g} s ({load})"
        )
    return problems
