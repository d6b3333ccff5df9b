"""Compile the numba kernels into their on-disk cache: ``python -m bore_tools.warm_kernels``.

The kernels (``@njit(cache=True)``) compile on their first call, about 4 s for the world's and
longer for the module simulations', and then load from the cache next to their source in a few
tens of ms. ``scripts/setup.sh`` runs this once per build, so the first simulator, mission or
test of a fresh clone does not pay the compile, and processes started side by side do not all
compile at once.
"""

from __future__ import annotations

import sys
import time


def main() -> int:
    t0 = time.perf_counter()
    from bore_control.config import load_gains, load_robot_params
    from bore_description.params import with_overrides
    from bore_sim.engines import ENGINES
    from bore_sim.plant import load_plant_params
    from bore_sim.world import BoreWorld

    from bore_tools.module_sim import simulate_am, simulate_ehm, simulate_pm

    robot, gains = load_robot_params(), load_gains()
    for engine in ENGINES:  # each engine's own kernels too (MuJoCo's whole-tick call)
        plant = with_overrides(load_plant_params(robot=robot), world__engine=engine)
        world = BoreWorld(robot, plant, initial_pad_force=gains.gait.anchoring_force)
        # drilling against the face, pads moving off and back onto the wall: every kernel path is typed
        for k in range(30):
            pad = -0.01 if 10 <= k < 20 else 0.01
            world.step({"ehm": [robot.drilling.drilling_speed], "dpm": [1e-3], "fam": [pad, pad]})
            world.module_states()
        world.close()
    # the paper's module simulations as they are (a few seconds once compiled): each one's summary
    # needs every phase of its schedule
    for simulate in (simulate_am, simulate_pm, simulate_ehm):
        simulate(robot, gains)
    print(f"warm_kernels: numba kernels compiled or loaded in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
