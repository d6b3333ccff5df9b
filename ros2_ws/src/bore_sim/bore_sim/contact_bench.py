"""Benchmark: CPU cost of the wall-contact kernels per control tick, the straight tunnel against a
curved (swept) bore. Not a test; ``bench`` puts it in its JSON (``contact_cost``).

One world stands with both anchors engaged (every pad point and the bit's rim in contact, the kernels'
full path); its link states are taken once, and the two kernels (:func:`substep_kinematics`,
:func:`substep_forces`) are timed on them for ``ticks`` x substeps calls, first against the world's
straight bore, then against a bore bent to ``radius`` (an arc from 0.2 m behind the BAM base: every
point's nearest section lies on the curve). The kernels' arithmetic per point does not depend on the
radius; the default 1000 m keeps the robot's points within 0.4 mm of their straight-bore depths, so the
same points are in contact and the two figures compare the same work. The curved bore's figure includes
the gauge's side cut (:func:`substep_gauge_cut`, the swept bore's third kernel) with the bit turning at
the drilling speed, as a steered run drills. ``python -m bore_sim.contact_bench``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np


def _bent(world, radius: float):
    """A copy of the world's bore whose sections from 0.2 m behind the BAM base on turn down on a
    circle of ``radius`` (m) in the x-z plane."""
    from bore_sim.dynamics.bore_path import BorePath

    bore = BorePath(-1.0, -0.2, world.bore.spacing)
    end = float(world.bore.last[0])
    for s in np.arange(world.bore.spacing, end + 0.2 + world.bore.spacing / 2, world.bore.spacing):
        angle = s / radius
        bore.append(
            (-0.2 + radius * math.sin(angle), 0.0, -radius * (1.0 - math.cos(angle))),
            (math.cos(angle), 0.0, -math.sin(angle)),
        )
    return bore


def _kernels(world, a, bore, ps, ws, hint, frame, kin, depth, arc, normal, gauge) -> None:  # noqa: ANN001
    """One substep's contact kernels, as BoreWorld calls them (``gauge``: the bit's speed of the side
    cut, None: no side cut, the straight bore)."""
    from bore_sim.dynamics.substep import substep_forces, substep_gauge_cut, substep_kinematics

    link, geo = world._pts.link, world._geo
    due = substep_kinematics(
        a, link, geo, ws, world.n_pad_points, world.n_body_points, False, kin, depth, *arc,
        bore.sections, bore.count, hint, frame,
    )  # fmt: skip
    substep_forces(
        a, kin, depth, *arc, due, link, geo, world._prm, ps, ws, world.n_pad_points, world.n_body_points,
        world._drill_row, 0.0, world._point_link, world._out_force, world._out_point, world._out_link,
        normal, frame,
    )  # fmt: skip
    if gauge is not None:
        substep_gauge_cut(
            bore.sections, bore.count, hint, frame, ps, world._gauge_first, world._gauge_spans,
            world._gauge_force_per_feed, 1.0, gauge, world.dt,
        )  # fmt: skip


def contact_cost(ticks: int = 2000, radius: float = 1000.0) -> dict[str, float]:
    """CPU microseconds per control tick of the contact kernels: ``straight_us_per_tick``,
    ``curved_us_per_tick`` (bore of ``radius`` m) and their ratio."""
    from bore_description.params import load_robot_params

    from bore_sim.world import BoreWorld

    # Pads pressed 0.5 mm into the wall: every pad point in contact, the kernels' full path.
    robot = load_robot_params()
    clearance = 0.5 * (robot.geometry.drill_diameter - robot.geometry.module_diameter)
    world = BoreWorld(robot, initial_pad_travel=clearance + 5e-4)
    try:
        for _ in range(5):
            world.step({})
        world._read_state()
        a = world._a
        out = {}
        for name, bore in (("straight", world.bore), ("curved", _bent(world, radius))):
            ps, ws = world._ps.copy(), world._ws.copy()
            hint = np.full_like(world._hint, bore.count - 1)
            frame = np.zeros_like(world._frame)
            kin, depth = np.zeros_like(world._kin), np.zeros_like(world._depth)
            arc = (np.zeros_like(world._arc_args[0]), np.zeros_like(world._arc_args[1]))
            normal = world._face_normal.copy()

            gauge = None if name == "straight" else robot.drilling.drilling_speed
            state = (a, bore, ps, ws, hint, frame, kin, depth, arc, normal, gauge)
            _kernels(world, *state)  # compiled, hints settled
            calls = ticks * world.substeps
            start = time.process_time()
            for _ in range(calls):
                _kernels(world, *state)
            out[f"{name}_us_per_tick"] = round(1e6 * (time.process_time() - start) / ticks, 2)
        out["curved_over_straight"] = round(out["curved_us_per_tick"] / out["straight_us_per_tick"], 3)
        out["radius_m"] = radius
        out["ticks"] = ticks
        return out
    finally:
        world.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="contact_bench", description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=2000)
    p.add_argument("--radius", type=float, default=1000.0, help="m, the curved bore's radius")
    args = p.parse_args(argv)
    print(json.dumps(contact_cost(args.ticks, args.radius)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
