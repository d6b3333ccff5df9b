"""Benchmark: wall time of the paper's 20 s AM module simulation (target < 2 s). Not a test."""

from __future__ import annotations

import argparse
import sys
import time

from bore_control.config import load_gains, load_robot_params

from .module_sim import simulate_am


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(prog="dynamics_bench", description=__doc__).parse_args(argv)
    robot, gains = load_robot_params(), load_gains()
    start = time.perf_counter()
    result = simulate_am(robot, gains)
    wall = time.perf_counter() - start
    print(
        f"AM module simulation: {result.data[-1, 0]:.1f} s simulated in {wall:.2f} s wall time "
        f"({result.data.shape[0] - 1} physics steps, {1e6 * wall / (result.data.shape[0] - 1):.0f} us/step)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
