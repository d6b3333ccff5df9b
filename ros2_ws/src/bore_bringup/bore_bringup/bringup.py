"""Launch-less bringup of the whole graph: the paper's mission, recorded, summarised, plotted.

``bringup`` starts the simulator, the gait state machine and the five control modules, each as
its own process through the executables ``ros2 run`` uses (``--composed``: all of them as nodes
of this process, sharing one executor, still talking over ROS topics), waits until the graph is
connected, starts the gait, runs the mission until DONE and writes into the output folder:

- ``bag/``: a rosbag2 (MCAP) of every topic, written with rosbags by a recorder node;
- ``summary.json``: the mission summary computed from the bag (:mod:`bore_bringup.summary`),
  also printed as a table;
- ``module_positions.png``, ``anchors.png``, ``propulsion.png``: the paper's Unity figures, and
  ``drill.png``: the excavation head's speed (with its command), face force and cutting torque;
- ``logs/``: stdout and stderr of every node process;
- ``config/``: the effective ``robot.yaml``, ``gains.yaml`` and ``plant.yaml`` (``--soil-config``
  merged in) every node of the run loaded (``--robot-config``, ``--gains-config``, ``--plant-config``;
  :mod:`bore_bringup.config_files`).

Start order (what makes two lockstep runs identical): the simulator and the gait first; once the
gait listens to the module states and /gait/start answers, the gait is started (ENGAGING, no
states seen yet); then the five controllers. The simulator's lockstep waits for the five
command publishers, so the gait's first step is tick 0 of the simulation, in every run.

When the mission ends (DONE, a stop, the wall-time limit) the simulation is paused
(/sim/set_simulation_state) and the bag is let settle before any node is stopped, so every
per-tick topic ends at the same tick.
Ctrl-C / SIGTERM stop every process started (process groups, SIGINT then SIGTERM then SIGKILL)
and leave none behind. If a node dies, the robot is put in SAFE_HOLD where that is possible
(/gait/pause), the node's name, exit code and last stderr lines are reported, and bringup exits
with a non-zero code. Exit codes: 0 mission DONE, 1 error, 2 bad parameters or configuration
files (nothing started, every bad entry named), 3 a node died,
4 wall-time limit, 5 the graph did not connect, 130/143 interrupted by SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import datetime
import os
import shlex
import sys
from pathlib import Path
from typing import Any

from bore_bringup.exit_codes import EXIT_BAD_PARAMETERS
from bore_bringup.options import MissionConfig
from bore_bringup.runner import Bringup


def parser() -> argparse.ArgumentParser:
    from bore_common.timeouts import COMMAND_TIMEOUT, STARTUP_TIMEOUT

    from bore_bringup.inprocess import add_engine_option, add_gait_option, add_steer_options

    p = argparse.ArgumentParser(
        prog="bringup",
        description="Start the whole bore propagator graph (simulator, gait, five controllers), run the "
        "mission until DONE, record an MCAP bag, write summary.json and the figures.",
        epilog=node_command_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--cycles", type=int, help="gait cycles (default and range: gains.yaml gait.cycles)")
    p.add_argument(
        "--anchoring-force",
        type=float,
        help="pad normal force target, N (default and range: gains.yaml gait.anchoring_force)",
    )
    add_gait_option(p)
    p.add_argument(
        "--youngs-modulus",
        type=float,
        help="soil composite Young's modulus E*, Pa "
        "(default and range: plant.yaml soil.youngs_modulus_composite)",
    )
    p.add_argument(
        "--friction",
        type=float,
        help="pad-soil friction coefficient (default and range: plant.yaml soil.friction_coefficient)",
    )
    p.add_argument(
        "--feed-rate",
        type=float,
        help="mission feed rate, m/s (default and range: gains.yaml gait.mission_feed_rate)",
    )
    add_steer_options(p)
    add_engine_option(p)
    p.add_argument(
        "--plan",
        metavar="FILE",
        help="bore along this plan (docs/plans/*.yaml): bore_plan, bore_estimator and steering_controller "
        "join the graph, the steering sets the tilts once per cycle from the estimate; independent screws, "
        "the swept bore, as many cycles as the plan needs (--cycles caps them)",
    )
    p.add_argument(
        "--max-tilt", type=float, metavar="DEG", help="with --plan: the largest head tilt (default 3)"
    )
    p.add_argument("--clock-mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument(
        "--control-rate", type=float, help="control rate, Hz (default and range: gains.yaml control_rate)"
    )
    p.add_argument("--physics-rate", type=float, help="physics rate, Hz (default: the simulator's)")
    p.add_argument(
        "--command-timeout",
        type=float,
        help=f"lockstep: wall s the simulator waits for a command of a tick and a controller for the "
        f"activation of the tick before (default {COMMAND_TIMEOUT:g}; discovery at start-up and after a "
        f"restart waits up to {STARTUP_TIMEOUT:g} s)",
    )
    p.add_argument(
        "--domain-id",
        type=int,
        help="ROS_DOMAIN_ID of this graph (default: the environment's); two graphs on one domain mix",
    )
    p.add_argument("--out", type=Path, help="output folder (default runs/<timestamp>)")
    p.add_argument("--quiet", action="store_true", help="no progress, no table (the output path is printed)")
    p.add_argument(
        "--composed",
        action="store_true",
        help="all nodes in this process, one executor, still over ROS topics",
    )
    p.add_argument(
        "--foxglove",
        type=int,
        nargs="?",
        const=8765,
        metavar="PORT",
        help="serve the running graph to Foxglove over WebSocket on 127.0.0.1:PORT (default 8765;"
        " 0: any free port)",
    )
    p.add_argument("--max-wall-time", type=float, help="give up after this many wall seconds (exit 4)")
    p.add_argument("--connect-timeout", type=float, default=60.0, help="wall seconds to wait for the graph")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures (and the video)")
    p.add_argument(
        "--no-video", action="store_true", help="skip <out>/mission.mp4 (mission.gif without imageio-ffmpeg)"
    )
    p.add_argument(
        "--profile",
        type=Path,
        metavar="FILE",
        help="cProfile the executor thread of this process (composed: every node) into FILE",
    )
    p.add_argument(
        "--node-command",
        action="append",
        default=[],
        metavar="NODE=COMMAND",
        help="start NODE with COMMAND instead of its executable (your own node, a wrapper; the ROS "
        "arguments listed below are appended; docs/own_controller.md)",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="inject a fault (repeatable): kill:NODE@T, kill:NODE@STATE[/CYCLE][+DT], "
        "drop:TOPIC=FRACTION[@T0-T1], delay:TOPIC=SECONDS[@T0-T1], nan:/<module>/command[@T0-T1], "
        "freeze:/<module>/state[@T0-T1]; times in sim seconds (docs/DESIGN.md, Faults)",
    )
    p.add_argument("--fault-seed", type=int, default=0, help="seed of the dropped-message choice (default 0)")
    p.add_argument(
        "--restart",
        choices=("never", "on-failure"),
        help="what to do when a node dies: never (stop, exit 3) or on-failure (restart it, resume the gait);"
        " default: on-failure if a kill fault is given, else never",
    )
    p.add_argument(
        "--max-restarts", type=int, default=3, help="restarts per node before giving up (default 3)"
    )
    p.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME:=VALUE",
        help="extra node parameter, e.g. simulator:command_timeout:=2.0 (repeatable)",
    )
    p.add_argument(
        "--robot-config",
        type=Path,
        metavar="FILE",
        help="robot parameter file instead of the packaged robot.yaml (default $BORE_ROBOT_CONFIG)",
    )
    p.add_argument(
        "--gains-config",
        type=Path,
        metavar="FILE",
        help="gains and gait parameter file instead of the packaged gains.yaml (default $BORE_GAINS_CONFIG)",
    )
    p.add_argument(
        "--plant-config",
        type=Path,
        metavar="FILE",
        help="soil and plant parameter file instead of bore_sim's plant.yaml (default $BORE_PLANT_CONFIG)",
    )
    p.add_argument(
        "--soil-config",
        type=Path,
        metavar="FILE",
        help="soil file: a soil: mapping (and optionally drilling:) overriding those sections of plant.yaml",
    )
    return p


def node_command_help() -> str:
    """The --help epilog: the node names --node-command takes and the arguments appended to COMMAND."""
    from bore_bringup.names import NODE_NAMES

    return (
        "--node-command NODE=COMMAND: NODE is one of " + ", ".join(NODE_NAMES) + ". COMMAND (split\n"
        "like a shell line) is started with these arguments appended:\n"
        "  --ros-args -r __node:=NODE -p NAME:=VALUE ...\n"
        "with the parameters bringup gives that node (e.g. module:=fam lockstep:=true for a\n"
        "controller, and those of -p NODE:NAME:=VALUE); the run's files are in the environment\n"
        "(BORE_ROBOT_CONFIG, BORE_GAINS_CONFIG, BORE_PLANT_CONFIG). summary.json, run.nodes, records\n"
        "the command that ran for each node. The protocol a node must keep: docs/own_controller.md."
    )


def node_command_problems(items: list[str]) -> tuple[dict[str, list[str]], list[str]]:
    """``--node-command`` items as {node: command}, and what is wrong with them (unknown node names,
    the valid ones listed; a missing command)."""
    from bore_bringup.names import NODE_NAMES

    commands: dict[str, list[str]] = {}
    problems: list[str] = []
    for item in items:
        node, sep, command = item.partition("=")
        if not sep or not command.strip():
            problems.append(f"--node-command {item!r}: expected NODE=COMMAND")
        elif node not in NODE_NAMES:
            problems.append(f"--node-command {item!r}: unknown node {node!r}, valid: {', '.join(NODE_NAMES)}")
        else:
            commands[node] = shlex.split(command)
    return commands, problems


def _parse_extra(items: list[str]) -> dict[str, dict[str, Any]]:
    import yaml

    out: dict[str, dict[str, Any]] = {}
    for item in items:
        node, _, rest = item.partition(":")
        name, sep, value = rest.partition(":=")
        if not node or not name or not sep:
            raise ValueError(f"-p {item!r}: expected NODE:NAME:=VALUE")
        out.setdefault(node, {})[name] = yaml.safe_load(value)
    return out


def default_out_dir() -> Path:
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / stamp


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        extra = _parse_extra(args.param)
    except ValueError as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    commands, problems = node_command_problems(args.node_command)
    steer = None
    if args.steer is not None:
        from bore_sim.mission.steer import parse_steer

        try:
            steer = parse_steer(args.steer)
        except ValueError as exc:
            problems.append(str(exc))
    if args.composed and commands:
        problems.append("--node-command: needs the nodes in processes (drop --composed)")
    if args.composed and args.plan is not None:
        problems.append("--plan: needs the nodes in processes (drop --composed)")
    if problems:
        print("bringup: " + "\nbringup: ".join(problems), file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    cfg = MissionConfig(
        cycles=args.cycles,
        anchoring_force=args.anchoring_force,
        youngs_modulus=args.youngs_modulus,
        friction=args.friction,
        feed_rate=args.feed_rate,
        gait=args.gait,
        engine=args.engine,
        clock_mode=args.clock_mode,
        control_rate=args.control_rate,
        physics_rate=args.physics_rate,
        command_timeout=args.command_timeout,
        faults=list(args.fault),
        fault_seed=args.fault_seed,
        restart=args.restart,
        max_restarts=args.max_restarts,
        screws=args.screws,
        steer=steer,
        plan=args.plan,
        max_tilt=args.max_tilt,
        extra_parameters=extra,
        node_commands=commands,
    )
    out = args.out if args.out is not None else default_out_dir()
    if (out / "bag").exists():
        print(f"bringup: {out}/bag exists already; choose a fresh --out", file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 101:
            print(f"bringup: --domain-id {args.domain_id}: out of range, valid [0, 101]", file=sys.stderr)
            return EXIT_BAD_PARAMETERS
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)  # this process and every node it starts
    # The configuration files before anything reads them (cfg.validate() does) and before any node or
    # ROS context exists: every bad entry of every file is named, nothing is started. Only good files
    # are written, into <out>/config/, which then records what the run used.
    from bore_bringup.config_files import CONFIG_SUBDIR, option_overrides, prepare_config

    fresh = [d for d in (out, out / CONFIG_SUBDIR) if not d.exists()]  # removed again on a refusal

    def write_config(gains_overrides: dict | None, plant_overrides: dict | None = None) -> list[str]:
        env, problems = prepare_config(
            args.robot_config,
            args.gains_config,
            args.soil_config,
            out,
            args.plant_config,
            gains_overrides=gains_overrides,
            plant_overrides=plant_overrides,
            robot_overrides=cfg.robot_overrides(),
        )
        # this process (validate, resolved, composed nodes) and every node started
        os.environ.update(env)
        return problems

    from bore_control.config import profile_overrides

    problems = write_config(profile_overrides(args.gait) if args.gait else None)
    if problems:
        print("bringup: refusing to start, bad configuration:\n  " + "\n  ".join(problems), file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    problems = cfg.validate()
    if args.composed and any(f.kind == "kill" for f in cfg.fault_list()):
        problems.append("--fault kill:...: needs the nodes in processes (drop --composed)")
    if args.composed and cfg.restart == "on-failure":
        problems.append("--restart on-failure: needs the nodes in processes (drop --composed)")
    # One configuration path: the options that set a file's entry go into the effective files, which
    # every node reads; no node parameter repeats them. Each option was checked alone and with the
    # others by validate(), so writing them is not expected to fail.
    changes = {f: option_overrides(f, **cfg.file_options()) for f in ("gains", "plant")}
    if not problems and cfg.steer is not None:
        # --steer: the PMs' stroke ends moved in for the tilted screws, the swept bore (as in-process)
        changes["gains"].update(cfg.steer_setup()[1])
        changes["plant"].update(cfg.steer_plant_overrides())
    if not problems and cfg.plan is not None:
        # --plan: the stroke ends moved in for the steering's largest tilt, the plan's cycles, the swept bore
        changes["gains"].update(cfg.plan_setup()[1])
        changes["plant"].update(cfg.steer_plant_overrides())
    if not problems and any(changes.values()):
        problems = write_config(changes["gains"], changes["plant"])
    if problems:
        import shutil

        for d in reversed(fresh):
            shutil.rmtree(d, ignore_errors=True)
        print("bringup: refusing to start, bad parameters:\n  " + "\n  ".join(problems), file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    b = Bringup(
        cfg,
        out,
        composed=args.composed,
        quiet=args.quiet,
        max_wall_time=args.max_wall_time,
        connect_timeout=args.connect_timeout,
        plots=not args.no_plots,
        video=not args.no_video,
        foxglove_port=args.foxglove,
    )
    b.profile_path = args.profile
    b.install_signal_handlers()
    return b.run()


if __name__ == "__main__":
    sys.exit(main())
