"""Entry point of the ``ros2`` shim: the command parser in ros2cli's shape; each command is its own module.

Errors are returned as strings, as ros2cli's verbs do: they are printed to stderr and the exit code is 1.
"""

from __future__ import annotations

import argparse
import os
import sys

from . import interface, node, param, pkg, run, service, topic
from .common import DEFAULT_SPIN_TIME, LOOKUP_TIME, add_strategy_args


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2",
        description="ros2 is an extensible command-line tool for ROS 2. (The bore propagator project's "
        "shim for PyPI-wheel installs; a real ros2cli is used instead when one is installed.)",
    )
    commands = parser.add_subparsers(
        title="Commands", dest="command", metavar="Call `ros2 <command> -h` for more detailed usage."
    )
    run.add_parser(commands)
    with_verbs = [
        topic.add_parser(commands),
        param.add_parser(commands, add_strategy_args),
        node.add_parser(commands),
        service.add_parser(commands),
        interface.add_parser(commands),
        pkg.add_parser(commands),
    ]
    for sub, verbs in with_verbs:
        sub.set_defaults(func=None, verbs_parser=sub, verbs=verbs)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.func is None:  # command without a verb, like `ros2 topic`
        args.verbs_parser.print_help()
        return 0
    if getattr(args, "spin_time", 0) is None:
        args.spin_time = DEFAULT_SPIN_TIME if args.verb == "list" else LOOKUP_TIME
    try:
        rc = args.func(args)
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # e.g. `ros2 topic echo /x | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if type(exc).__name__ == "ExternalShutdownException":  # rclpy shut down by SIGINT/SIGTERM
            return 0
        raise
    if isinstance(rc, str):
        print(rc, file=sys.stderr)
        return 1
    return int(rc or 0)
