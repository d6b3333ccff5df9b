"""Launch-less bringup of the whole graph: the paper's mission, recorded, summarised, plotted.

``bringup`` starts the simulator, the gait state machine and the five control modules, each as
its own process through the executables ``ros2 run`` uses (``--composed``: all of them as nodes
of this process, sharing one executor, still talking over ROS topics), waits until the graph is
connected, starts the gait, runs the mission until DONE and writes into the output folder:

- ``bag/``: a rosbag2 (MCAP) of every topic, written with rosbags by a recorder node;
- ``summary.json``: the mission summary computed from the bag (:mod:`bore_sim.mission.summary`),
  also printed as a table;
- ``module_positions.png``, ``anchors.png``, ``propulsion.png``: the paper's Unity figures;
- ``logs/``: stdout and stderr of every node process;
- ``config/``: the effective ``robot.yaml``, ``gains.yaml`` and ``plant.yaml`` (``--soil-config``
  merged in) every node of the run loaded (``--robot-config``, ``--gains-config``, ``--plant-config``;
  :mod:`bore_sim.mission.config_files`).

Start order (what makes two lockstep runs identical): the simulator and the gait first; once the
gait listens to the module states and /gait/start answers, the gait is started (ENGAGING, no
states seen yet); then the five controllers. The simulator's lockstep waits for the five
command publishers, so the gait's first step is tick 0 of the simulation, in every run.

Ctrl-C / SIGTERM stop every process started (process groups, SIGINT then SIGTERM then SIGKILL)
and leave none behind. If a node dies, the robot is put in SAFE_HOLD where that is possible
(/gait/pause), the node's name, exit code and last stderr lines are reported, and bringup exits
with a non-zero code. Exit codes: 0 mission DONE, 1 error, 2 bad parameters or configuration
files (nothing started, every bad entry named), 3 a node died,
4 wall-time limit, 5 the graph did not connect, 130/143 interrupted by SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import gc
import inspect
import json
import math
import os
import shlex
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bore_sim.mission.processes import NodeSpec, Supervisor, cpu_seconds, describe_exit, vm_hwm_kb

EXIT_OK, EXIT_ERROR, EXIT_BAD_PARAMETERS, EXIT_NODE_DIED, EXIT_WALL_TIME, EXIT_NOT_CONNECTED = (
    0,
    1,
    2,
    3,
    4,
    5,
)
# The gait stopped the mission in SAFE_HOLD (a state's time limit); a tick came with no held anchor.
EXIT_STOPPED, EXIT_ANCHORAGE = 6, 7
# A SAFE_HOLD the gait entered itself on a stale input (an input that came late, e.g. while a
# restarted node was being discovered) is resumed by bringup once the inputs are fresh again; if they
# stay stale this long (s of sim time; the world keeps stepping on hold), the mission stops (exit 6).
STALE_HOLD_LIMIT_S = 30.0
STALE_REASON = "stale input"


def stale_hold_action(
    state: int, reason: str, tick: int, stale_since: int | None, dt: float, limit: float = STALE_HOLD_LIMIT_S
) -> tuple[str, int | None]:
    """What bringup does about the gait's status: ("none" | "resume" | "stop", tick the stale hold
    began). Only a SAFE_HOLD the gait entered on a stale input counts; a requested or time-limit one
    does not."""
    from bore_sim.mission.record import STATE_SAFE_HOLD

    if state != STATE_SAFE_HOLD or not reason.startswith(STALE_REASON):
        return "none", None
    since = tick if stale_since is None else stale_since
    return ("stop" if (tick - since) * dt > limit else "resume"), since
MODULES = ("ehm", "dpm", "fam", "bpm", "bam")
CONTROLLER_OF = {
    "ehm": ("drill_controller", "bore_control.drill_node"),
    "dpm": ("propulsion_controller", "bore_control.propulsion_node"),
    "bpm": ("propulsion_controller", "bore_control.propulsion_node"),
    "fam": ("anchor_controller", "bore_control.anchor_node"),
    "bam": ("anchor_controller", "bore_control.anchor_node"),
}
NODE_CLASSES = {
    "bore_sim.simulator_node": "SimulatorNode",
    "bore_control.gait_node": "GaitStateMachineNode",
    "bore_control.anchor_node": "AnchorControllerNode",
    "bore_control.propulsion_node": "PropulsionControllerNode",
    "bore_control.drill_node": "DrillControllerNode",
}
SIMULATOR = "simulator"
GAIT = "gait_state_machine"


def controller_name(module: str) -> str:
    return f"{module}_controller"


# --------------------------------------------------------------------------- mission configuration


@dataclass
class MissionConfig:
    """What a mission is run with. ``None`` = the parameter files' value."""

    cycles: int | None = None
    anchoring_force: float | None = None
    youngs_modulus: float | None = None
    friction: float | None = None
    feed_rate: float | None = None
    clock_mode: str = "lockstep"
    control_rate: float | None = None
    physics_rate: float | None = None
    command_timeout: float | None = None
    faults: list[str] = field(default_factory=list)  # bore_control.faults strings
    fault_seed: int = 0
    restart: str | None = None  # never | on-failure; None: on-failure if a kill fault is given
    max_restarts: int = 3  # per node
    extra_parameters: dict[str, dict[str, Any]] = field(default_factory=dict)  # node name -> params
    node_commands: dict[str, list[str]] = field(default_factory=dict)  # node name -> command (wrappers)

    def validate(self) -> list[str]:
        """Problems with the values (names the option, the value and the valid range)."""
        from bore_control.config import load_gains, load_robot_params

        from bore_sim.plant import load_plant_params

        problems = []
        try:
            robot, gains = load_robot_params(), load_gains()
            load_plant_params(robot=robot)
        except ValueError as exc:  # ParameterError
            return [str(exc)]
        if self.clock_mode not in ("lockstep", "realtime"):
            problems.append(f"--clock-mode {self.clock_mode!r}: expected lockstep or realtime")
        checks = [
            ("--cycles", self.cycles, 1, 1000),
            ("--anchoring-force", self.anchoring_force, 1.0, robot.transmission.anchor_max_force),
            ("--youngs-modulus", self.youngs_modulus, 1e3, 1e10),
            ("--friction", self.friction, 0.0, 5.0),
            ("--feed-rate", self.feed_rate, 1e-7, 0.01),
            ("--control-rate", self.control_rate, 1.0, 10000.0),
            ("--physics-rate", self.physics_rate, 1.0, 100000.0),
            ("--command-timeout", self.command_timeout, 0.001, 3600.0),
        ]
        for name, value, lo, hi in checks:
            if value is None:
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                problems.append(f"{name} {value!r}: out of range, valid range [{lo:g}, {hi:g}]")
        from bore_control.faults import parse_faults

        faults, fault_problems = parse_faults(self.faults)
        problems += fault_problems
        killable = {GAIT, *(controller_name(m) for m in MODULES)}
        for f in faults:
            if f.kind == "kill" and f.target not in killable:
                problems.append(
                    f"--fault {f.text!r}: node {f.target!r} cannot be killed and restarted; one of "
                    f"{', '.join(sorted(killable))} (the simulator stands in for the hardware)"
                )
        if self.restart not in (None, "never", "on-failure"):
            problems.append(f"--restart {self.restart!r}: expected never or on-failure")
        if not 0 <= self.max_restarts <= 100:
            problems.append(f"--max-restarts {self.max_restarts}: out of range, valid range [0, 100]")
        if not 0 <= self.fault_seed <= 2**31 - 1:
            problems.append(f"--fault-seed {self.fault_seed}: out of range, valid range [0, 2147483647]")
        if self.anchoring_force is not None and self.anchoring_force < gains.gait.holding_force:
            problems.append(
                f"--anchoring-force {self.anchoring_force:g}: below the holding force "
                f"{gains.gait.holding_force:g} N of gains.yaml, the anchors could never count as held"
            )
        if not problems:
            problems += self._combination_problems(robot, gains)
        return problems

    def _combination_problems(self, robot: Any, gains: Any) -> list[str]:
        """The files' cross checks with the options applied (each option alone is in range)."""
        from bore_control.config import ParameterError, mission_problems, with_overrides

        changes = {
            f"gait__{key}": value
            for key, value in (
                ("cycles", self.cycles),
                ("anchoring_force", self.anchoring_force),
                ("mission_feed_rate", self.feed_rate),
            )
            if value is not None
        }
        if self.control_rate is not None:
            changes["control_rate"] = float(self.control_rate)
        from bore_sim.dynamics.drilling import DrillingModel
        from bore_sim.mission.feasibility import drilling_problems
        from bore_sim.plant import load_plant_params

        # The soil's cutting law as the simulator's world builds it (the plant file's soil).
        drilling = DrillingModel.for_soil(robot, load_plant_params(robot=robot))
        try:
            gains = with_overrides(gains, **changes) if changes else gains
        except ParameterError as exc:
            return [f"with the options applied: {p}" for p in exc.problems]
        problems = mission_problems(robot, gains) or drilling_problems(robot, gains, drilling)
        return [f"with the options applied: {p}" for p in problems]

    def restart_policy(self) -> str:
        if self.restart is not None:
            return self.restart
        return "on-failure" if any(f.kind == "kill" for f in self.fault_list()) else "never"

    def fault_list(self) -> list[Any]:
        from bore_control.faults import parse_faults

        return parse_faults(self.faults)[0]

    def resolved(self) -> dict[str, Any]:
        """Every figure of the mission, the files' values filled in."""
        from bore_control.config import load_gains, load_robot_params

        from bore_sim.plant import load_plant_params

        robot, gains = load_robot_params(), load_gains()
        plant = load_plant_params(robot=robot)
        return {
            "cycles": self.cycles if self.cycles is not None else gains.gait.cycles,
            "anchoring_force_n": self.anchoring_force
            if self.anchoring_force is not None
            else gains.gait.anchoring_force,
            "feed_force_n": plant.drilling.feed_force,
            "feed_rate_m_s": self.feed_rate if self.feed_rate is not None else gains.gait.mission_feed_rate,
            "youngs_modulus_pa": self.youngs_modulus
            if self.youngs_modulus is not None
            else plant.soil.youngs_modulus_composite,
            "friction_coefficient": self.friction
            if self.friction is not None
            else plant.soil.friction_coefficient,
            "holding_force_n": gains.gait.holding_force,
            "bpm_stroke_max_m": robot.bpm.stroke_max,
            "pad_tangential_stiffness_n_m": plant.soil.friction_stiffness,
            "control_rate_hz": self.control_rate if self.control_rate is not None else gains.control_rate,
            "physics_rate_hz": self.physics_rate,
            "clock_mode": self.clock_mode,
        }

    def feed_limits(self) -> dict[str, float]:
        """The load-aware feed's figures of this mission (for the summary's ``feed``)."""
        from bore_control.config import load_gains, load_robot_params, with_overrides
        from bore_control.gait import feed_limits

        gains = load_gains()
        if self.feed_rate is not None:
            gains = with_overrides(gains, gait__mission_feed_rate=float(self.feed_rate))
        return feed_limits(load_robot_params(), gains)


def node_specs(cfg: MissionConfig) -> list[NodeSpec]:
    """The seven nodes of the graph with their parameters (only values that differ from the files)."""
    lockstep = cfg.clock_mode == "lockstep"
    # The simulator waits for /sim/start: bringup calls it once its recorder is connected to every
    # publisher, so the bag holds the run from tick 0 (commands of the first ticks included).
    sim: dict[str, Any] = {"clock_mode": cfg.clock_mode, "autostart": False}
    if cfg.control_rate is not None:
        sim["control_rate"] = float(cfg.control_rate)
    if cfg.physics_rate is not None:
        sim["physics_rate"] = float(cfg.physics_rate)
    # Per-tick lockstep waits (wall s): the simulator for a command, a controller for the activation
    # of tick k-1; the nodes' defaults (bore_control.timeouts) unless --command-timeout is given.
    # Discovery at start-up and after a restart has its own long waits in the nodes.
    wait = float(cfg.command_timeout) if cfg.command_timeout is not None else None
    if wait is not None:
        sim["command_timeout"] = wait
    if cfg.youngs_modulus is not None:
        sim["youngs_modulus"] = float(cfg.youngs_modulus)
    if cfg.friction is not None:
        sim["friction_coefficient"] = float(cfg.friction)
    # Faults the nodes inject themselves (link, NaN, freeze); each node keeps the ones on its topics.
    node_faults = ";".join(f.text for f in cfg.fault_list() if f.kind != "kill")
    if node_faults:
        sim["faults"] = node_faults
        if cfg.fault_seed:
            sim["fault_seed"] = int(cfg.fault_seed)
    # The gait's wall-time watchdog must not fire while the lockstep graph waits out a dead node.
    gait: dict[str, Any] = {"input_wall_timeout": 2.0 * wait + 1.0} if lockstep and wait is not None else {}
    if cfg.cycles is not None:
        gait["cycles"] = int(cfg.cycles)
    if cfg.anchoring_force is not None:
        gait["anchoring_force"] = float(cfg.anchoring_force)
    if cfg.feed_rate is not None:
        gait["mission_feed_rate"] = float(cfg.feed_rate)
    specs = [
        NodeSpec(SIMULATOR, "bore_sim", "simulator", "bore_sim.simulator_node", sim),
        NodeSpec(GAIT, "bore_control", "gait_state_machine", "bore_control.gait_node", gait),
    ]
    for m in MODULES:
        exe, module = CONTROLLER_OF[m]
        params: dict[str, Any] = {"lockstep": lockstep}
        if lockstep and wait is not None:
            params["activation_wait"] = wait
        if m != "ehm":
            params = {"module": m, **params}
        if m in ("fam", "bam") and cfg.anchoring_force is not None:
            params["anchoring_force"] = float(cfg.anchoring_force)
        if cfg.control_rate is not None:
            params["control_rate"] = float(cfg.control_rate)
        if node_faults:
            params["faults"] = node_faults
            if cfg.fault_seed:
                params["fault_seed"] = int(cfg.fault_seed)
        specs.append(NodeSpec(controller_name(m), "bore_control", exe, module, params))
    for spec in specs:
        spec.parameters.update(cfg.extra_parameters.get(spec.name, {}))
        if spec.name in cfg.node_commands:
            spec.command = list(cfg.node_commands[spec.name])
    return specs


# --------------------------------------------------------------------------- graph checks


def missing_connections(node: Any, specs: list[NodeSpec], phase: str) -> list[str]:
    """What is not connected yet, from ``node``'s view of the graph (empty: connected).

    phase "gait": the simulator publishes the states and the gait subscribes to them;
    phase "all": also every controller subscribes to its state and /gait/activation and publishes
    its command, to which the simulator subscribes.
    """
    names = {s.name for s in specs}
    missing: list[str] = []

    def subs(topic: str) -> set[str]:
        return {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}

    def pubs(topic: str) -> set[str]:
        return {i.node_name for i in node.get_publishers_info_by_topic(topic)}

    for m in MODULES:
        topic = f"/{m}/state"
        if SIMULATOR in names and SIMULATOR not in pubs(topic):
            missing.append(f"{SIMULATOR} -> {topic}")
        if GAIT in names and GAIT not in subs(topic):
            missing.append(f"{topic} -> {GAIT}")
    if phase == "all":
        act_subs = subs("/gait/activation")
        for m in MODULES:
            c = controller_name(m)
            if c not in names:
                continue
            if c not in subs(f"/{m}/state"):
                missing.append(f"/{m}/state -> {c}")
            if c not in act_subs:
                missing.append(f"/gait/activation -> {c}")
            if c not in pubs(f"/{m}/command"):
                missing.append(f"{c} -> /{m}/command")
            if SIMULATOR in names and SIMULATOR not in subs(f"/{m}/command"):
                missing.append(f"/{m}/command -> {SIMULATOR}")
    return missing


# --------------------------------------------------------------------------- the bringup


class NodeDied(RuntimeError):
    def __init__(self, name: str, code: int | None, stderr: list[str], pid: int | None = None) -> None:
        self.name, self.code, self.stderr, self.pid = name, code, stderr, pid
        what = describe_exit(code) if code is not None else "raised an exception"
        super().__init__(f"node {name}" + (f" (pid {pid})" if pid else "") + f" died: {what}")


class GraphBusy(RuntimeError):
    """Nodes of our names already exist on this ROS domain."""


class Bringup:
    """One mission: start, connect, run, stop, summarise. Use :meth:`run`."""

    def __init__(
        self,
        cfg: MissionConfig,
        out_dir: Path,
        *,
        composed: bool = False,
        quiet: bool = False,
        max_wall_time: float | None = None,
        connect_timeout: float = 60.0,
        plots: bool = True,
        video: bool = True,
        stream: Any = None,
        foxglove_port: int | None = None,
    ) -> None:
        self.cfg = cfg
        self.foxglove_port = foxglove_port
        self.liveview: Any = None
        self.out = Path(out_dir)
        self.composed = composed
        self.quiet = quiet
        self.max_wall_time = max_wall_time
        self.connect_timeout = connect_timeout
        self.executor_kind = os.environ.get("BORE_EXECUTOR", "waitset")
        self.profile_path: Path | None = None
        self.plots = plots
        self.video = video
        self.stream = stream if stream is not None else sys.stdout
        self.specs = node_specs(cfg)
        self.stop_signal: int | None = None
        self._wake = threading.Event()
        self.supervisor: Supervisor | None = None
        self.recorder: Any = None
        self.control: Any = None
        self.context: Any = None
        self.executor: Any = None
        self._spin_thread: threading.Thread | None = None
        self._spin_error: BaseException | None = None
        self.composed_nodes: dict[str, Any] = {}
        self.t_start = time.monotonic()
        self.t_mission_start: float | None = None
        self.t_mission_end: float | None = None
        self._last_progress = 0.0
        self._progress_width = 0
        # Faults and recovery (issue 7): kills still to inject, what happened, restarts per node.
        self.restart_policy = cfg.restart_policy()
        self.pending_kills = [f for f in cfg.fault_list() if f.kind == "kill"]
        self.events: list[dict[str, Any]] = []
        self.stopped_reason = ""  # the gait's reason when it stopped the mission (EXIT_STOPPED)
        self.restarts: dict[str, int] = {}
        self._killed: set[int] = set()  # pids bringup killed on purpose

    # ------------------------------------------------------------------ output
    def say(self, text: str) -> None:
        if not self.quiet:
            self._end_progress_line()
            print(text, file=self.stream, flush=True)

    def error(self, text: str) -> None:
        self._end_progress_line()
        print(f"bringup: {text}", file=sys.stderr, flush=True)

    def _end_progress_line(self) -> None:
        if self._progress_width:
            print(file=self.stream, flush=True)
            self._progress_width = 0

    # ------------------------------------------------------------------ signals
    def _on_signal(self, signum: int, _frame: Any) -> None:
        if self.stop_signal is None:
            self.stop_signal = signum
        self._wake.set()

    def install_signal_handlers(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, self._on_signal)

    def _check_stop(self) -> None:
        if self.stop_signal is not None:
            raise KeyboardInterrupt

    # ------------------------------------------------------------------ ROS side of this process
    def _init_ros(self) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        from bore_sim.mission.recorder import BagRecorder

        # The recorder serves its subscriptions from its own thread (no executor, see
        # BagRecorder.start_take_loop); the service clients live on a small node of the executor.
        self.recorder = BagRecorder(self.out / "bag", context=self.context, discover_period=0.0)
        self.recorder.keep_latest("/gait/status")
        self.recorder.keep_latest("/sim/module_positions")
        self.recorder.keep_latest("/sim/status")
        if self.foxglove_port is not None:
            from bore_sim.mission.liveview import LiveView

            # Before the take loop starts: the latched robot model and /tf_static reach the view too.
            self.liveview = LiveView(self.foxglove_port)
            for topic in self.liveview.topics:
                self.recorder.tap(topic, self.liveview.log)
            self.say(f"Foxglove live view: ws://127.0.0.1:{self.liveview.port}")
        self.recorder.start_take_loop()
        self._next_discover = 0.0
        from rclpy.node import Node
        from std_srvs.srv import Trigger

        self._trigger = Trigger
        self.control = Node("bringup", context=self.context, start_parameter_services=False)
        self.start_client = self.control.create_client(Trigger, "/gait/start")
        self.sim_start_client = self.control.create_client(Trigger, "/sim/start")
        self.pause_client = self.control.create_client(Trigger, "/gait/pause")
        self.resume_client = self.control.create_client(Trigger, "/gait/resume")
        self.executor = self._make_executor()
        self.executor.add_node(self.control)

    def _preflight(self, settle: float = 1.2) -> None:
        """Refuse to start next to another graph on the same ROS domain (their topics would mix)."""
        ours = {s.name for s in self.specs}
        deadline = time.monotonic() + settle
        while time.monotonic() < deadline:
            self._check_stop()
            foreign = sorted(ours & set(self.recorder.get_node_names()))
            if foreign:
                domain = os.environ.get("ROS_DOMAIN_ID", "0")
                raise GraphBusy(
                    f"another graph runs on ROS_DOMAIN_ID={domain} (nodes {', '.join(foreign)} exist): "
                    f"stop it or pick another domain with --domain-id"
                )
            self._wake.wait(0.1)

    def _discover(self) -> None:
        """Record topics that appeared since the last scan (once a second)."""
        now = time.monotonic()
        if now >= self._next_discover:
            self._next_discover = now + 1.0
            self.recorder.discover()

    def _make_executor(self) -> Any:
        # rclpy's EventsExecutor (experimental in Jazzy) was tried: service clients never saw the
        # gait's services become ready, and shutdown() blocked while spin() ran in another thread.
        if os.environ.get("BORE_EXECUTOR", "waitset") == "single":
            from rclpy.executors import SingleThreadedExecutor

            return SingleThreadedExecutor(context=self.context)
        from bore_control.wait_set_executor import WaitSetExecutor

        return WaitSetExecutor(context=self.context)

    def _spin(self) -> None:
        prof = None
        if self.profile_path is not None:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        try:
            self.executor.spin()
        except BaseException as exc:  # noqa: BLE001 - reported by the main thread
            if self.context is not None and self.context.ok():
                self._spin_error = exc
        finally:
            if prof is not None:
                prof.disable()
                prof.dump_stats(str(self.profile_path))
            self._wake.set()

    def _start_spinning(self) -> None:
        self._spin_thread = threading.Thread(target=self._spin, name="bringup-executor", daemon=True)
        self._spin_thread.start()

    # ------------------------------------------------------------------ nodes
    def _start_nodes(self, names: list[str]) -> None:
        for spec in self.specs:
            if spec.name not in names:
                continue
            if self.composed:
                self._compose(spec)
            else:
                assert self.supervisor is not None
                child = self.supervisor.start(spec)
                self.say(f"started {spec.name:<20} pid {child.pid}: {' '.join(child.command[:1])} ...")

    def _compose(self, spec: NodeSpec) -> None:
        import importlib

        from rclpy.parameter import Parameter

        module = importlib.import_module(spec.module)
        cls = getattr(module, NODE_CLASSES[spec.module])
        params = [Parameter(k, value=v) for k, v in spec.parameters.items()]
        kwargs: dict[str, Any] = {"context": self.context, "parameter_overrides": params}
        if "node_name" in inspect.signature(cls.__init__).parameters:
            node = cls(spec.name, **kwargs)
        else:
            node = cls(cli_args=["--ros-args", "-r", f"__node:={spec.name}"], **kwargs)
        self.composed_nodes[spec.name] = node
        self.executor.add_node(node)
        self.say(f"composed {spec.name}")

    def _check_nodes(self) -> None:
        if self._spin_error is not None:
            import traceback

            lines = traceback.format_exception(self._spin_error)
            raise NodeDied("(composed executor)", None, "".join(lines).splitlines()[-15:])
        if self.supervisor is None:
            return
        for child, code in self.supervisor.dead():
            raise NodeDied(child.name, code, child.stderr_tail(), child.pid)

    def _wait_connected(self, phase: str, names: set[str]) -> None:
        specs = [s for s in self.specs if s.name in names]
        deadline = time.monotonic() + self.connect_timeout
        missing: list[str] = ["?"]
        while time.monotonic() < deadline:
            self._check_stop()
            self._check_nodes()
            self._discover()
            missing = missing_connections(self.recorder, specs, phase)
            if phase == "gait" and not self.start_client.service_is_ready():
                missing.append("/gait/start service")
            if phase == "all" and SIMULATOR in names:
                from bore_sim.mission.recorder import KNOWN_TOPICS as known_topics

                if not self.sim_start_client.service_is_ready():
                    missing.append("/sim/start service")
                if names >= {s.name for s in self.specs}:
                    missing += [
                        f"{topic} -> recorder"
                        for topic in known_topics
                        if self.recorder.publisher_count(topic) < 1
                    ]
            if not missing:
                return
            self._wake.wait(0.05)
        raise TimeoutError(
            f"graph not connected after {self.connect_timeout:.0f} s: missing {', '.join(missing)}"
        )

    def _call(self, client: Any, timeout: float) -> Any:
        future = client.call_async(self._trigger.Request())
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            return None
        return future.result()

    def pause_gait(self) -> str:
        """Ask the gait for SAFE_HOLD; returns what happened (for the report)."""
        if self.pause_client is None or not self.pause_client.service_is_ready():
            return "gait not reachable: SAFE_HOLD not requested"
        res = self._call(self.pause_client, 2.0)
        if res is None:
            return "/gait/pause did not answer within 2 s"
        return f"/gait/pause: {'ok' if res.success else 'refused'} ({res.message})"

    # ------------------------------------------------------------------ progress
    def _status(self) -> tuple[Any, Any]:
        from bore_msgs.msg import GaitStatus, ModulePositions

        return (
            self.recorder.latest("/gait/status", GaitStatus),
            self.recorder.latest("/sim/module_positions", ModulePositions),
        )

    def _progress(self, status: Any, positions: Any, x0: float | None, force: bool = False) -> None:
        now = time.monotonic()
        tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        period = 0.5 if tty else 5.0
        if self.quiet or (not force and now - self._last_progress < period):
            return
        self._last_progress = now
        sim_t = self.recorder.stamp_ns * 1e-9
        wall = now - (self.t_mission_start or now)
        rtf = sim_t / wall if wall > 0.5 else float("nan")
        state = status.state_name if status is not None else "?"
        cycle = f"{status.cycle}/{status.cycles_target}" if status is not None else "?"
        adv = (positions.bam - x0) * 1e3 if positions is not None and x0 is not None else float("nan")
        line = (
            f"t_sim {sim_t:7.2f} s | {state:<16} | cycle {cycle} | advance {adv:6.2f} mm | "
            f"wall {wall:6.1f} s | {rtf:5.1f}x real time"
        )
        if tty:
            pad = max(0, self._progress_width - len(line))
            print("\r" + line + " " * pad, end="", file=self.stream, flush=True)
            self._progress_width = len(line)
        else:
            print(line, file=self.stream, flush=True)

    # ------------------------------------------------------------------ the mission
    def _mission(self) -> int:
        from bore_control.gait import is_time_limit_stop

        from bore_sim.mission.record import STATE_DONE

        t_end = None if self.max_wall_time is None else self.t_start + self.max_wall_time
        x0: float | None = None
        next_sample = 0.0
        dt = 1.0 / self.cfg.resolved()["control_rate_hz"]
        stale_since: int | None = None  # tick at which the gait paused itself on a stale input
        next_resume = 0.0
        while True:
            self._check_stop()
            self._supervise()
            self._discover()
            status, positions = self._status()
            self._inject_kills(status)
            if x0 is None and positions is not None:
                x0 = positions.bam
            if status is not None and status.state == STATE_DONE:
                self.t_mission_end = time.monotonic()
                self.cpu_at_end = self._cpu_snapshot()
                self._await_tick(status.tick + 1)
                self._progress(status, positions, x0, force=True)
                self._end_progress_line()
                return EXIT_OK
            action = "none"
            if status is not None:
                action, stale_since = stale_hold_action(
                    status.state, status.reason, status.tick, stale_since, dt
                )
            if action != "none":
                if action == "stop":
                    self.t_mission_end = time.monotonic()
                    self.cpu_at_end = self._cpu_snapshot()
                    self._end_progress_line()
                    limit = f"{STALE_HOLD_LIMIT_S:g} s of sim time"
                    self.stopped_reason = f"SAFE_HOLD: {status.reason} did not recover within {limit}"
                    self.error(f"mission stopped: {self.stopped_reason}")
                    return EXIT_STOPPED
                if time.monotonic() >= next_resume:
                    next_resume = time.monotonic() + 1.0
                    ok, message = self._resume_gait(1.0)
                    if ok:
                        self.say(f"gait resumed after '{status.reason}': {message}")
                        stale_since = None
            # A pause bringup asked for (node restart) or a restarted gait resumes; a time-limit
            # SAFE_HOLD is the gait giving up: nothing more will happen, stop and report why.
            if status is not None and is_time_limit_stop(status.state, status.reason):
                self.t_mission_end = time.monotonic()
                self.cpu_at_end = self._cpu_snapshot()
                self._await_tick(status.tick + 1)
                self._progress(status, positions, x0, force=True)
                self._end_progress_line()
                self.stopped_reason = status.reason
                self.error(f"mission stopped in SAFE_HOLD: {status.reason}")
                return EXIT_STOPPED
            if self.supervisor is not None and time.monotonic() >= next_sample:
                self.supervisor.sample_memory()  # peak RSS and CPU of every node, every 2 s
                next_sample = time.monotonic() + 2.0
            self._progress(status, positions, x0)
            if t_end is not None and time.monotonic() > t_end:
                self.t_mission_end = time.monotonic()
                self._end_progress_line()
                self.error(
                    f"wall-time limit of {self.max_wall_time:g} s reached before DONE "
                    f"(state {status.state_name if status else '?'})"
                )
                return EXIT_WALL_TIME
            self._wake.wait(0.1)

    # ------------------------------------------------------------------ faults and recovery
    def _event(self, kind: str, node: str, **details: Any) -> dict[str, Any]:
        from bore_msgs.msg import ModulePositions

        pos = self.recorder.latest("/sim/module_positions", ModulePositions)
        status, _ = self._status()
        event = {
            "event": kind,
            "node": node,
            "sim_time_s": round(self.recorder.stamp_ns * 1e-9, 3),
            "tick": int(pos.tick) if pos is not None else None,
            "gait_state": status.state_name if status is not None else None,
            "cycle": int(status.cycle) if status is not None else None,
            "wall_s": round(time.monotonic() - (self.t_mission_start or self.t_start), 3),
            **details,
        }
        self.events.append(event)
        return event

    def _inject_kills(self, status: Any) -> None:
        """SIGKILL the nodes whose kill fault is due (at a sim time, or in a gait state)."""
        if not self.pending_kills or self.supervisor is None:
            return
        sim_t = self.recorder.stamp_ns * 1e-9
        for f in list(self.pending_kills):
            if f.phase:
                due = (
                    status is not None
                    and status.state_name == f.phase
                    and (f.phase_cycle < 0 or status.cycle == f.phase_cycle)
                    and status.time_in_state >= f.start
                )
            else:
                due = sim_t >= f.start
            if not due:
                continue
            self.pending_kills.remove(f)
            child = next((c for c in self.supervisor.children if c.name == f.target), None)
            if child is None or child.poll() is not None:
                continue
            self._killed.add(child.pid)
            child.signal_group(signal.SIGKILL)
            self._event("killed", f.target, fault=f.text, pid=child.pid)
            self.say(f"fault: killed {f.target} (pid {child.pid}) at t_sim {sim_t:.2f} s ({f.text})")

    def _supervise(self) -> None:
        """A dead node: restart it (policy on-failure, within --max-restarts) or end the mission."""
        if self.supervisor is None or self.restart_policy == "never":
            self._check_nodes()
            return
        if self._spin_error is not None:
            self._check_nodes()
        for child, code in self.supervisor.dead():
            count = self.restarts.get(child.name, 0)
            if count >= self.cfg.max_restarts:
                raise NodeDied(child.name, code, child.stderr_tail(), child.pid)
            self._recover(child, code)

    def _recover(self, child: Any, code: int) -> None:
        """Restart a dead node, wait until it rejoins, and resume the gait where it stopped."""
        from bore_control.gait import RUNNING_STATES

        name = child.name
        self.restarts[name] = self.restarts.get(name, 0) + 1
        injected = child.pid in self._killed
        assert self.supervisor is not None
        self.supervisor.sample_memory()
        self._event(
            "died",
            name,
            exit_code=code,
            injected=injected,
            stderr=[] if injected else child.stderr_tail(5),
            # the peak RSS of every node process at this moment: RSS growth over many restarts
            peak_rss_kb={c.name: sum(c.peak_kb.values()) for c in self.supervisor.children},
        )
        self.error(
            f"{name} (pid {child.pid}) died: {describe_exit(code)}; restarting it "
            f"({self.restarts[name]}/{self.cfg.max_restarts})"
        )
        if name != GAIT:
            self.error(self.pause_gait())
        spec = child.spec
        if name == GAIT:
            status, _ = self._status()
            if status is not None:
                state = status.resume_state_name if status.state_name == "SAFE_HOLD" else status.state_name
                if state in {s.name for s in RUNNING_STATES}:
                    params = {**spec.parameters, "resume_state": state, "resume_cycle": int(status.cycle)}
                    spec = dataclasses.replace(spec, parameters=params)
        assert self.supervisor is not None
        died_tick = self.events[-1]["tick"] or 0
        new = self.supervisor.restart(child, spec)
        self.say(f"restarted {name:<20} pid {new.pid}")
        t0 = time.monotonic()
        self._wait_connected("all", {s.name for s in self.specs})
        self.supervisor.sample_memory()  # its Fast DDS files, to remove them should it be killed too
        if name != GAIT:
            module = next(m for m in MODULES if controller_name(m) == name)
            self._await_rejoined(module, died_tick)
        # A restarted gait gets longer: a participant that replaces a SIGKILLed one was once not
        # discovered for over 20 s on a loaded machine (dead participants live on for the 10 s lease;
        # Fast DDS has open issues on shared memory after a kill -9), then it is replaced again.
        ok, message = self._resume_gait(25.0 if name == GAIT else 20.0)
        self._event(
            "restarted",
            name,
            pid=new.pid,
            rejoin_wall_s=round(time.monotonic() - t0, 3),
            resumed=ok,
            resume_message=message,
        )
        if not ok and name == GAIT and self.restarts[name] < self.cfg.max_restarts:
            # A restarted gait that stays unhealthy (its inputs never become fresh) is replaced again.
            self.error(f"restarted {name} did not resume within 25 s ({message}): restarting it again")
            new.signal_group(signal.SIGKILL)
            self._killed.add(new.pid)
            try:
                new.proc.wait(timeout=5.0)
            except Exception:  # noqa: BLE001, S110 - reaped by the next restart anyway
                pass
            self._recover(new, new.poll() if new.poll() is not None else -9)
            return
        if not ok:
            raise RuntimeError(f"gait did not resume after restarting {name}: {message}")
        self.say(f"{name} rejoined; gait {message}")

    def _await_rejoined(self, module: str, died_tick: int, timeout: float = 30.0) -> None:
        """Until the simulator has taken the restarted controller's commands: a few ticks past the
        death in which the module was answered in time (the dead process cannot answer any more)."""
        from bore_msgs.msg import SimStatus

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self._check_stop()
            self._check_nodes()
            st = self.recorder.latest("/sim/status", SimStatus)
            if (
                st is not None
                and st.tick >= died_tick + 3
                and module not in st.lost_modules
                and module not in st.timed_out_modules
            ):
                return
            self._wake.wait(0.05)
        raise TimeoutError(f"/{module}/command did not rejoin the lockstep within {timeout:g} s")

    def _resume_gait(self, timeout: float = 20.0) -> tuple[bool, str]:
        """/gait/resume until it succeeds (a restarted gait refuses while its inputs are stale)."""
        deadline = time.monotonic() + timeout
        message = "no answer"
        while time.monotonic() < deadline:
            self._check_stop()
            if self.resume_client.service_is_ready():
                res = self._call(self.resume_client, 2.0)
                if res is not None:
                    message = res.message
                    if res.success:
                        return True, message
                    if message.startswith("not in SAFE_HOLD"):
                        return True, message  # nothing to resume (e.g. the gait was not paused)
            self._wake.wait(0.1)
        return False, message

    def _await_tick(self, tick: int, timeout: float = 5.0) -> None:
        """Wait until the simulator's state of ``tick`` is recorded: the first tick with DONE in force
        (the summary's window ends there), whatever the mode and the scheduling."""
        from bore_msgs.msg import ModulePositions

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pos = self.recorder.latest("/sim/module_positions", ModulePositions)
            if pos is not None and pos.tick >= tick:
                return
            self._check_nodes()
            self._wake.wait(0.01)

    def run(self) -> int:
        """Run the mission; returns the process exit code."""
        self.out.mkdir(parents=True, exist_ok=True)
        code = EXIT_ERROR
        died: NodeDied | None = None
        try:
            self._init_ros()
            if not self.composed:
                self.supervisor = Supervisor(self.out / "logs")
            self._start_spinning()
            self._preflight()
            first = [SIMULATOR, GAIT]
            self._start_nodes(first)
            self._wait_connected("gait", set(first))
            res = self._call(self.start_client, 10.0)
            if res is None or not res.success:
                raise RuntimeError(f"/gait/start failed: {res.message if res is not None else 'no answer'}")
            self.say(f"gait started: {res.message}")
            self._start_nodes([s.name for s in self.specs if s.name not in first])
            self._wait_connected("all", {s.name for s in self.specs})
            res = self._call(self.sim_start_client, 10.0)
            if res is None or not res.success:
                raise RuntimeError(f"/sim/start failed: {res.message if res is not None else 'no answer'}")
            if self.supervisor is not None:
                self.supervisor.sample_memory()  # every node's Fast DDS files, known from the start
            gc.collect()
            gc.freeze()  # the recorder's and the supervisor's start-up objects: out of every full collection
            self.t_mission_start = time.monotonic()
            self.cpu_at_start = self._cpu_snapshot()
            self.say(
                f"graph connected after {self.t_mission_start - self.t_start:.1f} s; running the mission "
                f"({self.cfg.clock_mode})"
            )
            code = self._mission()
        except KeyboardInterrupt:
            sig = self.stop_signal or signal.SIGINT
            self.error(f"interrupted by {signal.Signals(sig).name}: stopping every node")
            code = 128 + int(sig)
        except NodeDied as exc:
            died = exc
            self.t_mission_end = time.monotonic()
            self.error(str(exc))
            if exc.stderr:
                self.error("last stderr lines of " + exc.name + ":\n    " + "\n    ".join(exc.stderr))
            if exc.name != GAIT:
                self.error(self.pause_gait())
            code = EXIT_NODE_DIED
        except (TimeoutError, GraphBusy) as exc:
            self.error(str(exc))
            code = EXIT_NOT_CONNECTED
        except Exception as exc:  # noqa: BLE001 - reported, then everything is stopped
            import traceback

            traceback.print_exc()
            self.error(f"{type(exc).__name__}: {exc}")
            code = EXIT_ERROR
        finally:
            exit_codes = self.shutdown()
        interrupted = code >= 128
        return self.finish(code, died, exit_codes, write_plots=self.plots and not interrupted)

    def _cpu_snapshot(self) -> dict[str, float]:
        """CPU seconds so far of this process (recorder, services, supervisor; in composed mode every
        node) and of each live node process, for the CPU-per-tick table of the mission."""
        from bore_sim.mission.processes import process_tree

        snap = {"bringup": cpu_seconds()}
        if self.supervisor is not None:
            for child in self.supervisor.alive():
                snap[child.name] = sum(cpu_seconds(pid) for pid in process_tree(child.pid))
        return snap

    def cpu_ms_per_tick(self, ticks: int) -> dict[str, float] | None:
        """CPU milliseconds per lockstep tick of every process, over the mission (start to DONE)."""
        start, end = getattr(self, "cpu_at_start", None), getattr(self, "cpu_at_end", None)
        if not start or not end or ticks <= 0:
            return None
        rows = {n: round(1000.0 * (end[n] - start[n]) / ticks, 3) for n in end if n in start}
        rows["total"] = round(sum(rows.values()), 3)
        return rows

    def shutdown(self) -> dict[str, int | None]:
        """Stop every node (processes: groups; composed: destroy) and close the bag."""
        exit_codes: dict[str, int | None] = {}
        if self.supervisor is not None:
            exit_codes = self.supervisor.stop_all()
        self.own_peak_kb = vm_hwm_kb()
        self.own_cpu_s = cpu_seconds()
        if self.executor is not None:
            try:
                self.executor.shutdown(timeout_sec=5.0)  # never block the exit on a stuck callback
            except Exception:  # noqa: BLE001, S110 - shutting down anyway
                pass
        if self.recorder is not None:
            self.recorder.stop_take_loop()
            self.recorder.close()
        if self.liveview is not None:
            try:
                self.liveview.stop()  # after the take loop: nothing logs to the channels any more
            except Exception as exc:  # noqa: BLE001 - the mission's results matter more
                self.error(f"stopping the Foxglove server: {exc}")
        if self._spin_thread is not None and self.context is not None:
            try:
                self.context.try_shutdown()
            except Exception:  # noqa: BLE001, S110
                pass
            self._spin_thread.join(timeout=5.0)
        for node in self.composed_nodes.values():
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001, S110
                pass
        for extra in (self.control, self.recorder):
            if extra is None:
                continue
            try:
                extra.destroy_node()
            except Exception:  # noqa: BLE001, S110
                pass
        return exit_codes

    def finish(
        self, code: int, died: NodeDied | None, exit_codes: dict[str, int | None], write_plots: bool = True
    ) -> int:
        """summary.json (from the bag), the table, the figures; returns the exit code: ``code``, or
        EXIT_ANCHORAGE if a mission that ended (DONE or stopped) had a tick with no held anchor."""
        bag = self.out / "bag"
        if not (bag / "metadata.yaml").exists():
            return code
        from bore_sim.mission.bagio import read_record, topic_counts
        from bore_sim.mission.summary import anchorage_broken, compute_summary, format_table

        resolved = self.cfg.resolved()
        dt = 1.0 / resolved["control_rate_hz"]
        try:
            rec = read_record(bag, dt)
            summary = compute_summary(
                rec,
                holding_force=resolved["holding_force_n"],
                cycles_target=resolved["cycles"],
                stroke_max=resolved["bpm_stroke_max_m"],
                pad_tangential_stiffness=resolved["pad_tangential_stiffness_n_m"],
                stopped_reason=self.stopped_reason
                if code == EXIT_STOPPED
                else ("" if code == EXIT_OK else f"bringup exit code {code}"),
                feed_limits=self.cfg.feed_limits(),
            )
        except Exception as exc:  # noqa: BLE001 - a summary of a broken run must not hide the cause
            self.error(f"could not summarise the bag: {type(exc).__name__}: {exc}")
            return code
        if code in (EXIT_OK, EXIT_STOPPED) and anchorage_broken(summary):
            self.error(
                f"anchorage invariant broken: {summary.get('ticks_without_held_anchor')} ticks without a "
                f"held anchor (exit {EXIT_ANCHORAGE})"
            )
            code = EXIT_ANCHORAGE
        now = time.monotonic()
        t0 = self.t_mission_start or now
        t1 = self.t_mission_end or now
        summary["mission_wall_time_s"] = round(t1 - t0, 3)
        summary["wall_time_s"] = round(t1 - t0, 3)
        summary["startup_wall_time_s"] = round(t0 - self.t_start, 3)
        sim_t = summary.get("sim_time_s") or 0.0
        summary["real_time_factor"] = round(sim_t / (t1 - t0), 3) if t1 > t0 else None
        peak = getattr(self, "own_peak_kb", vm_hwm_kb())
        if self.supervisor is not None:
            peak += self.supervisor.peak_rss_kb()
        summary["peak_rss_mb"] = round(peak / 1024.0, 1)
        summary["run"] = {
            "exit_code": code,
            "mode": "composed" if self.composed else "processes",
            "executor": self.executor_kind,
            "mission": resolved,
            "nodes": {
                s.name: {"executable": f"{s.package}/{s.executable}", "parameters": s.parameters}
                for s in self.specs
            },
            "node_exit_codes": exit_codes,
            "cpu_s": {
                "bringup": round(getattr(self, "own_cpu_s", cpu_seconds()), 2),
                **(self.supervisor.cpu_seconds() if self.supervisor is not None else {}),
            },
            "cpu_ms_per_tick": self.cpu_ms_per_tick(int(round(sim_t / dt))),
            "died": None
            if died is None
            else {"node": died.name, "exit_code": died.code, "stderr": died.stderr},
            "topic_counts": topic_counts(bag),
            "bag": str(bag),
        }
        summary["faults"] = self._fault_summary(bag, rec, summary)
        (self.out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n")
        if write_plots:
            try:
                from bore_sim.mission.plots import plot_all

                plot_all(
                    rec.slice(min(rec.n, (summary["mission_end_tick"] or rec.n) + 1 - int(rec.tick[0])))
                    if rec.n
                    else rec,
                    self.out,
                )
            except Exception as exc:  # noqa: BLE001
                self.error(f"could not plot: {type(exc).__name__}: {exc}")
        if write_plots and self.video and rec.n:
            try:
                from bore_sim.mission.video import render_video

                end = min(rec.n, (summary["mission_end_tick"] or rec.n) + 1 - int(rec.tick[0]))
                render_video(rec.slice(end), self.out)
            except Exception as exc:  # noqa: BLE001
                self.error(f"could not render the video: {type(exc).__name__}: {exc}")
        if not self.quiet:
            print(format_table(summary), file=self.stream, flush=True)
        print(f"output: {self.out.resolve()}", file=self.stream, flush=True)
        return code


    def _all_pids(self) -> list[int]:
        """Every node process started (restarted ones included), for a leak check after the run."""
        if self.supervisor is None:
            return []
        return sorted(c.pid for c in self.supervisor.children + self.supervisor.retired)

    def _fault_summary(self, bag: Path, rec: Any, summary: dict[str, Any]) -> dict[str, Any]:
        """What was injected, what happened, and the invariants of issue 7 (all must be 0)."""
        from bore_sim.mission.faultcheck import fault_invariants

        try:
            invariants = fault_invariants(bag, rec)
        except Exception as exc:  # noqa: BLE001 - reported, the rest of the summary stands
            invariants = {"error": f"{type(exc).__name__}: {exc}"}
        invariants["ticks_without_held_anchor"] = summary.get("ticks_without_held_anchor")
        return {
            "injected": list(self.cfg.faults),
            "seed": self.cfg.fault_seed,
            "restart_policy": self.restart_policy,
            "restarts": dict(self.restarts),
            "node_pids": self._all_pids(),
            "removed_shm": list(self.supervisor.removed_shm) if self.supervisor is not None else [],
            "leaked_shm": self.supervisor.leaked_shm() if self.supervisor is not None else [],
            "shm_files": self.supervisor.shm_files() if self.supervisor is not None else [],
            "kills_not_reached": [f.text for f in self.pending_kills],
            "events": self.events,
            "invariants": invariants,
        }


# --------------------------------------------------------------------------- command line


def parser() -> argparse.ArgumentParser:
    from bore_control.timeouts import COMMAND_TIMEOUT, STARTUP_TIMEOUT

    p = argparse.ArgumentParser(
        prog="bringup",
        description="Start the whole bore propagator graph (simulator, gait, five controllers), run the "
        "mission until DONE, record an MCAP bag, write summary.json and the figures.",
    )
    p.add_argument("--cycles", type=int, help="gait cycles (default: gains.yaml, 3 = the paper's scenario)")
    p.add_argument("--anchoring-force", type=float, help="pad normal force target, N (default 250)")
    p.add_argument(
        "--youngs-modulus", type=float, help="soil composite Young's modulus E*, Pa (default 2.188e6)"
    )
    p.add_argument("--friction", type=float, help="pad-soil friction coefficient (default plant.yaml)")
    p.add_argument("--feed-rate", type=float, help="mission feed rate, m/s (default 2e-4)")
    p.add_argument("--clock-mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--control-rate", type=float, help="control rate, Hz (default 100)")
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
        help="start NODE with COMMAND instead of its executable (ROS arguments are appended; "
        "for wrappers and fault injection)",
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
    commands: dict[str, list[str]] = {}
    for item in args.node_command:
        node, sep, command = item.partition("=")
        if not sep or not command.strip():
            print(f"bringup: --node-command {item!r}: expected NODE=COMMAND", file=sys.stderr)
            return EXIT_BAD_PARAMETERS
        commands[node] = shlex.split(command)
    cfg = MissionConfig(
        cycles=args.cycles,
        anchoring_force=args.anchoring_force,
        youngs_modulus=args.youngs_modulus,
        friction=args.friction,
        feed_rate=args.feed_rate,
        clock_mode=args.clock_mode,
        control_rate=args.control_rate,
        physics_rate=args.physics_rate,
        command_timeout=args.command_timeout,
        faults=list(args.fault),
        fault_seed=args.fault_seed,
        restart=args.restart,
        max_restarts=args.max_restarts,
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
    from bore_sim.mission.config_files import CONFIG_SUBDIR, prepare_config

    fresh = [d for d in (out, out / CONFIG_SUBDIR) if not d.exists()]  # removed again on a refusal
    env, problems = prepare_config(
        args.robot_config, args.gains_config, args.soil_config, out, args.plant_config
    )
    if problems:
        print("bringup: refusing to start, bad configuration:\n  " + "\n  ".join(problems), file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    os.environ.update(env)  # this process (validate, resolved, composed nodes) and every node started
    problems = cfg.validate()
    if args.composed and any(f.kind == "kill" for f in cfg.fault_list()):
        problems.append("--fault kill:...: needs the nodes in processes (drop --composed)")
    if args.composed and cfg.restart == "on-failure":
        problems.append("--restart on-failure: needs the nodes in processes (drop --composed)")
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
