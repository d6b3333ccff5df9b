"""The sweep's command line: ``ros2 run bore_tools sweep STUDY.yaml --out DIR`` (or ``python -m
bore_tools.sweep``); bad input is refused before anything runs (exit 2)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from bore_bringup.inprocess import add_gait_option

from bore_tools.sweep.cluster import (
    DEFAULT_NO_WORKER_TIMEOUT,
    EXIT_BAD_INPUT,
    EXIT_ERROR,
    SweepError,
    run_sweep,
)
from bore_tools.sweep.runner import DEFAULT_DOMAINS
from bore_tools.sweep.study import Study, StudyError, load_study, valid_sections


def _domain_range(text: str) -> tuple[int, int]:
    lo, sep, hi = text.partition("-")
    try:
        a, b = int(lo), int(hi if sep else lo)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LO-HI, e.g. 80-101") from None
    if not 0 <= a <= b <= 101:
        raise argparse.ArgumentTypeError(f"{text!r}: out of range, valid ROS domain ids 0 <= LO <= HI <= 101")
    return a, b


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number of seconds") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: out of range, valid (0, inf)")
    return v


def _workers(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: out of range, valid [1, inf)")
    return v


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sweep",
        description="Run a parameter study (grid or Latin hypercube) of missions on Dask; write "
        "DIR/results.csv, one folder per point and the figures.",
        epilog=f"Dotted keys: the section decides the file ({valid_sections()}); "
        "a robot., gains. or plant. prefix is accepted.",
    )
    p.add_argument("study", type=Path, help="study YAML file (cycles, grid or random, plots)")
    p.add_argument(
        "--out", type=Path, required=True, help="output folder (reused: finished points are skipped)"
    )
    p.add_argument(
        "--mode",
        choices=("inprocess", "graph"),
        default="inprocess",
        help="inprocess: the mission without middleware (default); graph: the ROS graph via bringup",
    )
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--workers", type=_workers, help="local worker processes (default: one per core)")
    p.add_argument(
        "--point-timeout", type=_positive, help="wall seconds after which a point is recorded as an error"
    )
    p.add_argument("--bags", action="store_true", help="keep each point's bag (graph mode only)")
    p.add_argument("--retry-failed", action="store_true", help="run the points that ended in an error again")
    p.add_argument(
        "--robot-config", type=Path, help="base robot file (default $BORE_ROBOT_CONFIG or packaged)"
    )
    p.add_argument(
        "--gains-config", type=Path, help="base gains file (default $BORE_GAINS_CONFIG or packaged)"
    )
    p.add_argument(
        "--plant-config", type=Path, help="base plant file (default $BORE_PLANT_CONFIG or packaged)"
    )
    p.add_argument(
        "--domain-ids",
        type=_domain_range,
        default=DEFAULT_DOMAINS,
        metavar="LO-HI",
        help="graph mode: ROS domain ids the points may use, one per running point (default 80-101)",
    )
    p.add_argument(
        "--no-worker-timeout",
        type=_positive,
        default=DEFAULT_NO_WORKER_TIMEOUT,
        metavar="S",
        help="wall seconds with no Dask worker after which the sweep stops as failed, exit 3 "
        f"(default {DEFAULT_NO_WORKER_TIMEOUT:g})",
    )
    p.add_argument("--no-dashboard", action="store_true", help="do not print the dashboard link")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_gait_option(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    problems = []
    if args.bags and args.mode != "graph":
        problems.append("--bags: in-process points record no bag; use it with --mode graph")
    if args.workers is not None and args.scheduler:
        problems.append(
            "--workers: sets the local cluster's size; an existing cluster (--scheduler) has its own"
        )
    if args.out.exists() and not args.out.is_dir():
        problems.append(f"--out {args.out}: exists and is not a folder")
    try:
        study = load_study(args.study, args.robot_config, args.gains_config, args.plant_config, args.gait)
    except StudyError as exc:
        problems.extend(exc.problems)
        study = None
    if study is not None and study.plan is not None and args.mode == "graph":
        problems.append("plan: a planned study runs in-process only (--mode inprocess)")
    if problems or study is None:
        print("sweep: refusing to start, bad input:\n  " + "\n  ".join(problems), file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return _run_cli(args, study)
    except SweepError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return EXIT_ERROR


def _run_cli(args: argparse.Namespace, study: Study) -> int:
    return run_sweep(
        study,
        args.out,
        mode=args.mode,
        scheduler=args.scheduler,
        workers=args.workers,
        point_timeout=args.point_timeout,
        bags=args.bags,
        retry_failed=args.retry_failed,
        dashboard=not args.no_dashboard,
        progress=not args.no_progress,
        domains=args.domain_ids,
        no_worker_timeout=args.no_worker_timeout,
    )


if __name__ == "__main__":
    sys.exit(main())
