"""``ros2 run bore_sim simulator``: the PyBullet world (:mod:`bore_sim.world`) as a ROS 2 node.

Publishes /clock, /joint_states, /<module>/state (five modules), /sim/module_positions,
/sim/status; subscribes /<module>/command (bore_msgs/VelocityCommand); services /sim/start and,
through :class:`~bore_sim.simulation_services.SimulationServices`, /sim/reset and the
simulation_interfaces set (play, pause, step, stop, reset, features).
Robot model and bore, through :class:`~bore_sim.sim_visuals.SimVisuals`: /robot_description (the URDF
it loaded), /tf_static (fixed joints), /sim/markers (the bore's wall and the soil face, redrawn as the
face recedes) and /bore/path (the bored axis, when a section was cut) latched; /tf (base pose and
moving joints, :mod:`bore_sim.robot_tf`) every ``control_rate / tf_rate``-th tick.

Lockstep (default, DESIGN.md): publish tick k, wait for the five commands of tick k, step. The
wait is event-driven: each command callback checks completion; a one-shot wall-clock timer
(``command_timeout``; ``first_command_timeout`` while a module has never answered: discovery)
gives every module that did not answer its last command (for up to ``command_repeat_ticks`` ticks
in a row, counted in /sim/status.repeated_commands) or else its hold command (zero velocity),
counts it and reports it in /sim/status. Before tick 0 the node waits (wall timer, startup only)
until every command subscription has matched a publisher and every state publisher a subscriber,
and the graph has stayed so for ``GRAPH_SETTLE_S`` (the controllers' writers match this node's readers
a moment later on their side), so tick 0 is the first state every controller sees and its commands
arrive. Real time: a wall timer at the control rate steps with the
latest command of each module (older than ``command_timeout``: hold).

Watchdogs (docs/DESIGN.md, "Faults"): a module that missed the lockstep wait is *lost*; later
ticks wait only ``lost_command_wait`` wall seconds for it (so a dead controller costs one long
wait, and sim time goes on with its hold command while it is restarted), and it is waited for
in full again once it answers a tick in time. In real time a command older than
``command_timeout`` wall seconds or ``command_max_age`` sim seconds is replaced by the hold
command. Injected faults (parameter ``faults``, :mod:`bore_common.faults`): drop and delay of
/<module>/command, applied here as their receiver.

Bad commands (NaN/inf, wrong joint names or counts) are rejected, commands beyond the motor speed
are clamped (:func:`bore_sim.world.check_command`), counted in /sim/status and warned about
(throttled); a rejected command counts as that module's answer with its hold command, so a bad
controller does not stall lockstep, and nothing non-finite reaches the physics.

Parameters (each declared with its description and valid range; ``ros2 param describe``):
``clock_mode`` (lockstep | realtime), ``physics_rate``, ``control_rate`` (100 Hz; bringup sets gains.yaml's),
``command_timeout``, ``first_command_timeout``, ``command_repeat_ticks``, ``lost_command_wait``,
``command_max_age`` (real time), ``faults``, ``fault_seed``, ``robot_file``, ``plant_file`` (empty:
the environment's or packaged files), ``youngs_modulus`` (0) and ``friction_coefficient`` (< 0:
the plant file's soil), ``max_sim_time`` (0: never), ``initial_pad_travel`` (< 0: at
``initial_pad_force``), ``initial_pad_force`` (0 N: the pads touch the wall; bringup sets the gait's
anchoring force), ``face_gap``, ``disturbance``, ``tf_rate``, ``bore_path_period`` (/bore/path at most this
often, sim s), ``stop_on_jam`` (a steered run: stop stepping on a jam, /sim/status.stopped_reason),
``wait_for_controllers``, ``autostart`` (false: wait for /sim/start) and ``startup_timeout`` (0: wait for
the graph forever). The simulator reads
no controller's file: the values of gains.yaml it needs come as these parameters.

Hot path: messages are built once and refilled in place; no per-tick logging. ``main`` spins the
project's WaitSetExecutor (one wait set over the command subscriptions, the services, the parameter
services and the timeout timers, callbacks called directly) until ``max_sim_time`` (a future).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
from bore_common.node_common import (
    WARN_THROTTLE,
    ConfigurationError,
    declare,
    lean_node,
    no_pub_events,
    no_sub_events,
    run,
    steady_clock,
)
from bore_common.qos import CLOCK_QOS, STATE_QOS
from bore_common.stamps import stamp_seconds, to_stamp
from bore_common.timeouts import COMMAND_REPEAT_TICKS, COMMAND_TIMEOUT, LOST_COMMAND_WAIT, STARTUP_TIMEOUT
from bore_description.params import MODULES, load_robot_params, value_range, with_overrides
from bore_description.urdf import independent_modules, screw_joint_names
from bore_msgs.msg import (
    AnchorState,
    DrillState,
    ModulePositions,
    PropulsionState,
    SimStatus,
    VelocityCommand,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from bore_sim.imu_publisher import ImuPublisher
from bore_sim.lockstep_barrier import COMPLETE, LOST_ONLY, STARTUP, LockstepBarrier
from bore_sim.mission.steer import jam_reason
from bore_sim.plant import load_plant_params
from bore_sim.sim_visuals import SimVisuals
from bore_sim.simulation_services import SimulationServices
from bore_sim.world import BoreWorld, check_command, joint_speed_limits

INF = math.inf
#: wall s the graph must stay complete (every command and state matched here) before tick 0.
GRAPH_SETTLE_S = 0.3


class SimulatorNode(Node):
    """The simulator; ``**kwargs`` go to ``Node`` (e.g. ``parameter_overrides`` in-process)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("simulator", **kwargs)
        lean_node(self)
        self.clock_mode = declare(
            self, "clock_mode", "lockstep", "lockstep or realtime", choices=("lockstep", "realtime")
        )
        physics_rate = declare(self, "physics_rate", 1000.0, "physics rate, Hz", value_range(1.0, 100000.0))
        control_rate = declare(
            self,
            "control_rate",
            100.0,
            "control rate, Hz: one lockstep tick per control period (bringup sets gains.yaml's)",
            value_range(1.0, 10000.0),
        )
        self.command_timeout = declare(
            self,
            "command_timeout",
            COMMAND_TIMEOUT,
            "lockstep: wall s to wait for a module's command of one tick",
            value_range(0.0, 3600.0, lo_open=True),
        )
        self.first_command_timeout = declare(
            self,
            "first_command_timeout",
            STARTUP_TIMEOUT,
            "lockstep: wall s to wait for a module's first command (discovery at start-up)",
            value_range(0.0, 3600.0, lo_open=True),
        )
        repeat_ticks = declare(
            self,
            "command_repeat_ticks",
            COMMAND_REPEAT_TICKS,
            "ticks a module's last command is applied again when its command is missing, before the "
            "hold command (counted in /sim/status.repeated_commands; 0: hold at once)",
            value_range(0, 1000),
        )
        self.lost_wait = declare(
            self,
            "lost_command_wait",
            LOST_COMMAND_WAIT,
            "lockstep: wall s to wait for a module that missed a wait (lost), until it answers again",
            value_range(0.0, 3600.0, lo_open=True),
        )
        self.command_max_age = declare(
            self,
            "command_max_age",
            0.1,
            "real time: sim s after which a module's latest command is stale (hold)",
            value_range(0.0, 3600.0, lo_open=True),
        )
        fault_text = declare(self, "faults", "", "injected faults, ';'-separated (bore_common.faults)")
        fault_seed = declare(
            self, "fault_seed", 0, "seed of the dropped-message choice", value_range(0, 2**31 - 1)
        )
        robot_file = declare(self, "robot_file", "", "robot parameter file (empty: the packaged robot.yaml)")
        plant_file = declare(
            self, "plant_file", "", "soil and plant parameter file (empty: $BORE_PLANT_CONFIG or plant.yaml)"
        )
        youngs = declare(
            self, "youngs_modulus", 0.0, "soil E*, Pa (0: from the file)", value_range(0.0, 1e12)
        )
        friction = declare(
            self, "friction_coefficient", -1.0, "pad friction mu (<0: from the file)", value_range(-1.0, 2.0)
        )
        self.max_sim_time = declare(
            self, "max_sim_time", 0.0, "stop after this sim time, s (0: never)", value_range(0.0, 1e9)
        )
        travel = declare(
            self,
            "initial_pad_travel",
            -1.0,
            "initial pad travel, m (<0: at the anchoring force)",
            value_range(-1.0, 0.025),
        )
        pad_force = declare(
            self,
            "initial_pad_force",
            0.0,
            "initial normal force per pad, N, when initial_pad_travel < 0 (bringup sets the gait's "
            "anchoring force of gains.yaml)",
            value_range(0.0, 1e4),
        )
        face_gap = declare(
            self, "face_gap", 0.0, "initial gap between bit and soil face, m", value_range(0.0, 10.0)
        )
        disturbance = declare(self, "disturbance", True, "rotating lateral drilling disturbance on/off")
        tf_rate = declare(
            self,
            "tf_rate",
            50.0,
            "/tf rate, Hz of sim time (decimated from the control rate; 0: no /tf)",
            value_range(0.0, 10000.0),
        )
        bore_path_period = declare(
            self,
            "bore_path_period",
            0.1,
            "/bore/path: sim s at least between two messages (one goes out when a section was cut)",
            value_range(0.0, 3600.0),
        )
        self.stop_on_jam = declare(
            self,
            "stop_on_jam",
            False,
            "stop stepping when a hull is pressed on the bore wall harder than the PMs can drag it "
            "(/sim/status.stopped_reason; bringup --steer sets it, as the in-process loop checks it)",
        )
        self.wait_for_graph = declare(
            self, "wait_for_controllers", True, "lockstep: publish tick 0 once all command publishers exist"
        )
        self.autostart = declare(
            self,
            "autostart",
            True,
            "start stepping on its own; false: wait for /sim/start (bringup uses it so its recorder "
            "is connected to every publisher before tick 0)",
        )
        self.startup_timeout = declare(
            self,
            "startup_timeout",
            0.0,
            "wall s to wait for the graph before starting anyway (0: forever)",
            value_range(0.0, 3600.0),
        )
        robot = load_robot_params(robot_file) if robot_file else load_robot_params()
        plant = load_plant_params(plant_file or None, robot)
        if friction >= 0.0:
            plant = with_overrides(plant, soil__friction_coefficient=float(friction))
        self.world = BoreWorld(
            robot,
            plant,
            physics_rate=physics_rate,
            control_rate=control_rate,
            youngs_modulus=youngs if youngs > 0.0 else None,
            initial_pad_force=pad_force if travel < 0.0 else None,
            initial_pad_travel=travel if travel >= 0.0 else None,
            face_gap=face_gap,
            disturbance=disturbance,
        )
        for line in self.world.damping_report:
            self.get_logger().info(line)
        self.limits = joint_speed_limits(robot)
        # /robot_description, /tf_static, /tf, /sim/markers and /bore/path: a collaborator of their own.
        self.visuals = SimVisuals(self, self.world, tf_rate, control_rate, bore_path_period)
        # The joints each module's command names (a PM with independent screws: its three screws).
        self.hold = {m: (0.0,) * len(self.world.module_joints[m]) for m in MODULES}
        self._setup_faults(fault_text, fault_seed, 1.0 / control_rate)
        # Publishers and prebuilt messages.
        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS, event_callbacks=no_pub_events())
        self.pub_joints = self.create_publisher(
            JointState, "/joint_states", STATE_QOS, event_callbacks=no_pub_events()
        )
        self.pub_state = {
            "ehm": self.create_publisher(
                DrillState, "/ehm/state", STATE_QOS, event_callbacks=no_pub_events()
            ),
            "dpm": self.create_publisher(
                PropulsionState, "/dpm/state", STATE_QOS, event_callbacks=no_pub_events()
            ),
            "fam": self.create_publisher(
                AnchorState, "/fam/state", STATE_QOS, event_callbacks=no_pub_events()
            ),
            "bpm": self.create_publisher(
                PropulsionState, "/bpm/state", STATE_QOS, event_callbacks=no_pub_events()
            ),
            "bam": self.create_publisher(
                AnchorState, "/bam/state", STATE_QOS, event_callbacks=no_pub_events()
            ),
        }
        self.pub_positions = self.create_publisher(
            ModulePositions, "/sim/module_positions", STATE_QOS, event_callbacks=no_pub_events()
        )
        self.pub_status = self.create_publisher(
            SimStatus, "/sim/status", STATE_QOS, event_callbacks=no_pub_events()
        )
        self.imu = ImuPublisher(self, self.world, control_rate)  # /ehm/imu, the head's IMU
        self.msg_clock = Clock()
        self.msg_joints = JointState()
        # /joint_states: the URDF's joints (what robot_state_publisher needs for /tf: with independent
        # screws the serial chain's extension, yaw and pitch) and, beside them, each independent PM's
        # three screws (length m, rate m/s, axial force N), which are no URDF joint and which
        # robot_state_publisher skips; coupled screws: the URDF's joints only, as before.
        self.screw_modules = independent_modules(robot)
        self.msg_joints.name = list(self.world.joint_states().name) + [
            n for m in self.screw_modules for n in screw_joint_names(m)
        ]
        self.msg_state = {
            "ehm": DrillState(),
            "dpm": PropulsionState(module="dpm"),
            "fam": AnchorState(module="fam"),
            "bpm": PropulsionState(module="bpm"),
            "bam": AnchorState(module="bam"),
        }
        for m, msg in self.msg_state.items():
            msg.header.frame_id = f"{m}_link"
        self.msg_positions = ModulePositions()
        self.msg_positions.header.frame_id = "tunnel"
        self.msg_status = SimStatus()
        self.msg_status.clock_mode = (
            SimStatus.MODE_LOCKSTEP if self.clock_mode == "lockstep" else SimStatus.MODE_REAL_TIME
        )
        # Counters.
        self.rejected = 0
        self.clamped = 0
        self.timeouts = 0
        self._last_warn: dict[str, float] = {}
        self._rtf = 0.0
        self._rtf_mark = (time.monotonic(), 0.0)
        self.finished = False
        self.stopped_reason = ""  # a jam (stop_on_jam): the world stands, the node stays up
        self.done = Future()  # completed when max_sim_time is reached
        # Commands: the lockstep barrier, and the latest command of each module in real time.
        self.barrier = LockstepBarrier(MODULES, self.hold, repeat_ticks)
        self.answers = self.barrier.answers  # real time fills it directly
        self.latest: dict[str, tuple[tuple[float, ...], float, int]] = {}  # velocities, wall s, tick
        self.sub_cmd: dict[str, Any] = {}
        for m in MODULES:
            self.sub_cmd[m] = self.create_subscription(
                VelocityCommand,
                f"/{m}/command",
                lambda msg, m=m: self._on_command(m, msg),
                STATE_QOS,
                event_callbacks=no_sub_events(),
            )
        self.create_service(Trigger, "/sim/start", self._on_start_request)
        self.sim = SimulationServices(self)  # play, pause, step, stop, reset (simulation_interfaces)
        self._clock = steady_clock()
        self.control_rate = control_rate
        self.started = False
        self.start_requested = False
        if self.clock_mode == "lockstep":
            self._timeout = self.create_timer(
                self.command_timeout, self._on_timeout, clock=self._clock, autostart=False
            )
            self._lost_timer = self.create_timer(
                self.lost_wait, self._on_timeout, clock=self._clock, autostart=False
            )
            self._first_timer = self.create_timer(
                self.first_command_timeout, self._on_timeout, clock=self._clock, autostart=False
            )
        self._preview = False  # re-publishing tick 0 while waiting for the graph
        if self.autostart:
            self.begin(preview=True)
        self.get_logger().info(
            f"simulator ready: {self.clock_mode}, physics {physics_rate:g} Hz, control {control_rate:g} Hz, "
            f"{self.world.substeps} substeps per tick, command_timeout {self.command_timeout:g} s"
        )

    def _setup_faults(self, text: str, seed: int, dt: float) -> None:
        from bore_common.faults import COMMAND_TOPICS, DelayLine, LinkFaults, max_delay_ticks, parse_faults

        faults, problems = parse_faults(t for t in text.split(";") if t.strip())
        if problems:
            raise ConfigurationError(f"parameter faults = {text!r}: " + "; ".join(problems))
        self.faults = [f for f in faults if f.target in COMMAND_TOPICS]
        self.links = {m: LinkFaults(self.faults, f"/{m}/command", dt, seed) for m in MODULES}
        self.delay_lines = {
            m: DelayLine(max_delay_ticks(self.faults, dt)) for m in MODULES if self.links[m].delays
        }
        if self.faults:
            self.get_logger().warning(f"fault injection: {'; '.join(f.text for f in self.faults)}")

    def dropped_commands(self) -> int:
        return sum(link.dropped for link in self.links.values())

    # ------------------------------------------------------------------ start-up and reset

    def begin(self, preview: bool = False) -> None:
        """Start stepping: in lockstep once the graph is complete (or at once), else on the wall clock.

        ``preview`` (a simulator started on its own, not by /sim/start): publish tick 0 while waiting.
        After /sim/start (bringup) nothing is published before the start, so a recorder connected
        before it gets every tick once from tick 0."""
        self.start_requested = True
        if self.clock_mode == "lockstep":
            self._startup_t0 = time.monotonic()
            self._complete_since: float | None = None
            if self.wait_for_graph:
                self._startup = self.create_timer(0.05, self._check_graph, clock=self._clock)
                # Until the graph is complete, tick 0 as it stands (nobody is waited for), so a
                # simulator started alone shows the robot; all of tick 0 is published at the start.
                self._preview = preview
                self._preview_mark = time.monotonic()
                if preview:
                    self._publish([], arm=False)
            else:
                self._start()
        else:
            self._timer = self.create_timer(
                1.0 / self.control_rate, self._on_realtime_tick, clock=self._clock
            )
            self._start()

    def _on_start_request(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.start_requested:
            response.success = True
            response.message = "already started" if self.started else "starting once the graph is complete"
            return response
        self.begin()
        response.success = True
        response.message = "started" if self.started else "starting once the graph is complete"
        return response

    def _check_graph(self) -> None:
        # Matched on this side (the readers' and writers' own counts, not the graph cache). The other
        # side may match a moment later, and what a controller sends before its writer knows this
        # reader is never delivered (volatile): the graph must stay complete GRAPH_SETTLE_S first.
        missing = [m for m in MODULES if self.sub_cmd[m].get_publisher_count() == 0]
        missing += [m for m in MODULES if self.pub_state[m].get_subscription_count() == 0]
        now = time.monotonic()
        waited = now - self._startup_t0
        timed_out = self.startup_timeout > 0.0 and waited >= self.startup_timeout
        if missing:
            self._complete_since = None
        elif self._complete_since is None:
            self._complete_since = now
        settling = not missing and now - self._complete_since < GRAPH_SETTLE_S
        if (missing or settling) and not timed_out:
            if self._preview and now - self._preview_mark >= 0.5:  # late subscribers (topic echo) too
                self._preview_mark = now
                self._publish([], arm=False)
            return
        self._startup.cancel()
        self.destroy_timer(self._startup)
        if missing:
            self.get_logger().warning(f"starting without {sorted(set(missing))} after {waited:.1f} s")
        self._start()

    def _start(self) -> None:
        self.started = True
        self.sim.announce()
        self._rtf_mark = (time.monotonic(), self.world.time)
        self._publish([])

    def reset(self) -> None:
        """Back to tick 0 (the simulation services' reset and stop)."""
        self.sim.clear()
        self.world.reset()
        self.imu.reset()
        self.barrier.reset()
        self.latest.clear()
        for line in self.delay_lines.values():
            line.clear()
        self.finished = False
        self.stopped_reason = ""
        if self.done.done():
            self.done = Future()
        self.visuals.reset()
        if self.started:
            self._publish([])

    def finish(self) -> None:
        """End the run here (SetSimulationState QUITTING): ``done`` completes."""
        self.finished = True
        if not self.done.done():
            self.done.set_result(self.world.tick)

    # ------------------------------------------------------------------ commands

    def _warn(self, kind: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(kind, -INF) >= WARN_THROTTLE:
            self._last_warn[kind] = now
            self.get_logger().warning(text)

    def _checked(self, module: str, msg: VelocityCommand) -> tuple[float, ...]:
        joints = self.world.module_joints
        check = check_command(module, msg.joint_names, msg.joint_velocity, self.limits, joints)
        if msg.module and msg.module != module:
            self.rejected += 1
            self._warn("rejected", f"/{module}/command names module {msg.module!r}: rejected (hold)")
            return self.hold[module]
        if check.rejected:
            self.rejected += 1
            self._warn("rejected", f"/{module}/command rejected (hold applied): {check.reason}")
            return self.hold[module]
        if check.clamped:
            self.clamped += 1
            self._warn("clamped", f"/{module}/command clamped to the motor speed")
        return check.velocities

    def _received(self, module: str, msg: VelocityCommand) -> tuple[float, ...] | None:
        """The velocities this command carries to the physics after the injected link faults
        (None: lost on the way; the hold command in lockstep, the previous one in real time)."""
        link = self.links[module]
        if not link.enabled:
            return self._checked(module, msg)
        t = stamp_seconds(msg.header.stamp)
        if link.drop(msg.tick, t):
            return None
        velocities = self._checked(module, msg)
        line = self.delay_lines.get(module)
        if line is None:
            return velocities
        line.push(msg.tick, velocities)
        late = link.delay_ticks(t)
        if late == 0:
            return velocities
        older = line.newest_at_most(msg.tick - late)
        return older if older is not None else self.hold[module]

    def _on_command(self, module: str, msg: VelocityCommand) -> None:
        if self.clock_mode != "lockstep":
            velocities = self._received(module, msg)
            if velocities is not None:
                self.latest[module] = (velocities, time.monotonic(), msg.tick)
            return
        if not self.started or self.finished:
            return
        ok, back = self.barrier.accepts(module, msg.tick, self.world.tick)
        if back:
            self._warn("back", f"tick {self.world.tick}: /{module}/command answers again")
        if not ok:
            return  # stale, early or duplicate
        outcome, back = self.barrier.answer(module, self._received(module, msg))
        if back:
            self._warn("back", f"tick {self.world.tick}: /{module}/command answers again")
        if outcome == COMPLETE:
            self._cancel_waits()
            self.advance([])
        elif outcome == LOST_ONLY:
            # only lost modules are missing: give them the short wait
            self._timeout.cancel()
            self._first_timer.cancel()
            if self._lost_timer.is_canceled():
                self._lost_timer.reset()

    def _cancel_waits(self) -> None:
        self._timeout.cancel()
        self._lost_timer.cancel()
        self._first_timer.cancel()

    def _on_timeout(self) -> None:
        first = not self._first_timer.is_canceled()
        self._cancel_waits()
        if self.finished:
            return
        missing, newly_lost = self.barrier.time_out()
        self.timeouts += 1
        if newly_lost:
            waited = self.first_command_timeout if first else self.command_timeout
            self.get_logger().warning(
                f"tick {self.world.tick}: no command from {newly_lost} within {waited:g} s (wall): last "
                f"command for up to {self.barrier.repeat_ticks} ticks, then hold; waiting at most "
                f"{self.lost_wait:g} s for them from now on"
            )
        self.advance(missing)

    def _on_realtime_tick(self) -> None:
        if self.finished or self.sim.waiting():
            return
        now = time.monotonic()
        stale = []
        oldest_tick = self.world.tick - int(round(self.command_max_age * self.control_rate))
        for m in MODULES:
            entry = self.latest.get(m)
            if entry is None or now - entry[1] > self.command_timeout or entry[2] < oldest_tick:
                stale.append(m)
                self.answers[m] = self.hold[m]
            else:
                self.answers[m] = entry[0]
        if stale and self.world.tick > 0:
            self.timeouts += 1
        self.advance(stale if self.world.tick > 0 else [])

    def advance(self, timed_out: list[str]) -> None:
        """Step the tick whose commands are in (``timed_out``: the modules it timed out for), unless
        the simulation is paused (then play or a step makes it), and publish the next."""
        if self.sim.hold_tick(timed_out):
            return
        self.world.step(self.barrier.take())
        self.answers = self.barrier.answers
        if self.max_sim_time > 0.0 and self.world.time >= self.max_sim_time - 1e-12:
            self.finished = True
        if self.stop_on_jam:
            self.stopped_reason = jam_reason(
                self.world, self.world.robot, self.world.plant.soil.body_friction_coefficient
            )
            if self.stopped_reason:
                # The bore jams: nothing more would move. Stepping stops, the node stays up for the
                # bringup that reads the reason in /sim/status and ends the mission (exit 6).
                self.finished = True
                self.get_logger().error(f"stopped at tick {self.world.tick}: {self.stopped_reason}")
        self._publish(timed_out)
        self.sim.tick_done(self.world.tick, self.finished)
        if self.finished and not self.stopped_reason and not self.done.done():
            self.done.set_result(self.world.tick)

    # ------------------------------------------------------------------ publishing

    def _publish(self, timed_out: list[str], arm: bool = True) -> None:
        """The state of the current tick; ``arm`` False: a preview of tick 0 before the start, without
        the module states (they trigger the controllers and the gait, which answer a tick once)."""
        w = self.world
        s = w.module_states()
        sec, nsec = to_stamp(s.time)
        tick = s.tick
        c = self.msg_clock
        c.clock.sec, c.clock.nanosec = sec, nsec
        self.pub_clock.publish(c)
        js = self.msg_joints
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        if self.screw_modules:
            screws = [getattr(s, m) for m in self.screw_modules]
            js.position = s.joints.position + [v for p in screws for v in p.screw_position]
            js.velocity = s.joints.velocity + [v for p in screws for v in p.screw_velocity]
            js.effort = s.joints.effort + [v for p in screws for v in p.screw_force]
        else:
            js.position = s.joints.position
            js.velocity = s.joints.velocity
            js.effort = s.joints.effort
        d = self.msg_state["ehm"]
        d.header.stamp.sec, d.header.stamp.nanosec = sec, nsec
        d.tick = tick
        e = s.ehm
        d.speed, d.cutting_torque, d.motor_torque = e.speed, e.cutting_torque, e.motor_torque
        d.feed_force, d.face_position, d.feed_rate, d.axial_position = (
            e.feed_force,
            e.face_position,
            e.feed_rate,
            e.axial_position,
        )
        for m, st in (("dpm", s.dpm), ("bpm", s.bpm)):
            p = self.msg_state[m]
            p.header.stamp.sec, p.header.stamp.nanosec = sec, nsec
            p.tick = tick
            p.position, p.velocity, p.actuator_force, p.axial_position = (
                st.position,
                st.velocity,
                st.actuator_force,
                st.axial_position,
            )
            p.screw_position, p.screw_velocity, p.screw_force = (
                st.screw_position,
                st.screw_velocity,
                st.screw_force,
            )
            p.pitch, p.yaw = st.pitch, st.yaw
        for m, st in (("fam", s.fam), ("bam", s.bam)):
            a = self.msg_state[m]
            a.header.stamp.sec, a.header.stamp.nanosec = sec, nsec
            a.tick = tick
            a.pad_position = st.pad_position
            a.pad_velocity = st.pad_velocity
            a.normal_force = st.normal_force
            a.axial_friction = st.axial_friction
            a.lateral_friction = st.lateral_friction
            a.slipping = st.slipping
            a.axial_position = st.axial_position
        pos = self.msg_positions
        pos.header.stamp.sec, pos.header.stamp.nanosec = sec, nsec
        pos.tick = tick
        q = s.positions
        pos.ehm, pos.dpm, pos.fam, pos.bpm, pos.bam, pos.face, pos.lateral_offset = (
            q.ehm,
            q.dpm,
            q.fam,
            q.bpm,
            q.bam,
            q.face,
            q.lateral_offset,
        )
        now = time.monotonic()
        mark_wall, mark_sim = self._rtf_mark
        if now - mark_wall >= 1.0:
            self._rtf = (s.time - mark_sim) / (now - mark_wall)
            self._rtf_mark = (now, s.time)
        st = self.msg_status
        st.header.stamp.sec, st.header.stamp.nanosec = sec, nsec
        st.tick = tick
        st.body_wall_contact_ticks = s.body_wall_contact_ticks
        st.rejected_commands = self.rejected
        st.clamped_commands = self.clamped
        st.command_timeouts = self.timeouts
        st.timed_out_modules = timed_out
        st.lost_modules = sorted(self.barrier.lost)
        st.dropped_commands = self.dropped_commands()
        st.repeated_commands = self.barrier.repeated
        st.real_time_factor = self._rtf
        st.stopped_reason = self.stopped_reason
        if arm:
            self.imu.publish(tick, sec, nsec)  # before the states: the estimate of tick k is out first
        # States first (they trigger the controllers), then the rest.
        if arm:
            for m in MODULES:
                self.pub_state[m].publish(self.msg_state[m])
        self.pub_joints.publish(js)
        self.pub_positions.publish(pos)
        self.pub_status.publish(st)
        self.visuals.publish(tick, s.time, sec, nsec, s.joints.position)
        if arm and self.clock_mode == "lockstep" and not self.finished:
            kind = self.barrier.wait_kind()
            if kind == LOST_ONLY:
                self._lost_timer.reset()  # nobody to wait for in full
            elif kind == STARTUP:
                self._first_timer.reset()  # a module not discovered yet: the start-up wait
            else:
                self._timeout.reset()


def _spin_until_done(executor: Any, node: SimulatorNode) -> None:
    try:
        executor.spin_until_future_complete(node.done)
        if node.sim.quitting:
            node.get_logger().info(f"quitting (SetSimulationState) at tick {node.world.tick}")
        elif node.finished:
            node.get_logger().info(f"max_sim_time {node.max_sim_time:g} s reached at tick {node.world.tick}")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGTERM shuts the context down under a running callback, whose next publish then
        # fails; that is a normal stop, not an error to report.
        if rclpy.ok():
            raise


def main(args: list[str] | None = None) -> int:
    return run(SimulatorNode, "simulator", args, spin=_spin_until_done, close=lambda node: node.world.close())


if __name__ == "__main__":
    sys.exit(main())
