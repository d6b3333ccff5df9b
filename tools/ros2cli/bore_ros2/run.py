"""``ros2 run``: the executable ros2run would start, in place of this process.

The look-up is the bringup's (:func:`bore_bringup.processes.find_executable`), so ``ros2 run``
and the bringup start the same file.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from typing import Any


def cmd_run(args: argparse.Namespace) -> int | str:
    from ament_index_python.packages import PackageNotFoundError
    from bore_bringup.processes import find_executable

    try:
        candidates = find_executable(args.package_name, args.executable_name)
    except PackageNotFoundError:
        return f"Package '{args.package_name}' not found"
    if not candidates:
        return "No executable found"
    if len(candidates) > 1:
        return "Multiple executables found:\n" + "\n".join(f"- {p}" for p in candidates)
    cmd = [str(candidates[0]), *args.argv]
    if args.prefix:
        cmd = shlex.split(args.prefix) + cmd
    sys.stdout.flush()
    sys.stderr.flush()
    # Replace this process: the node keeps the pid, so every signal reaches it unchanged.
    os.execvp(cmd[0], cmd)
    return 1  # not reached


def add_parser(commands: Any) -> Any:
    """The ``run`` command."""
    run = commands.add_parser("run", help="Run a package specific executable")
    run.add_argument("--prefix", help="Prefix command, which should go before the executable")
    run.add_argument("package_name", help="Name of the ROS package")
    run.add_argument("executable_name", help="Name of the executable")
    run.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")
    run.set_defaults(func=cmd_run)
    return run
