"""The lockstep controller base of the module controllers' nodes (:class:`LockstepController`).

For the anchor, propulsion and drill controller nodes (it imports rclpy); the node toolkit it builds on
is :mod:`bore_common.node_common`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

from bore_common.node_common import (
    WARN_THROTTLE,
    ConfigurationError,
    SimulationHold,
    activation_problem,
    declare,
    lean_node,
    no_pub_events,
    no_sub_events,
    seconds_range,
    steady_clock,
)
from bore_common.qos import ACTIVATION_SUB_QOS, LATCHED_QOS, STATE_QOS
from bore_common.stamps import stamp_seconds
from bore_common.timeouts import ACTIVATION_WAIT, LOST_ACTIVATION_WAIT, STARTUP_TIMEOUT
from bore_description.params import value_range
from rclpy.node import Node

from bore_control.module_controller import ACTIVATION_TIMEOUT, FROZEN_STATE_TICKS


class LockstepController(Node):
    """Base of the module controllers: the lockstep protocol of DESIGN.md, command publishing.

    On the module's state of tick k the controller computes its command with the latest activation
    of tick <= k-1 (HOLD if there is none, so always HOLD at k = 0): it keeps the activation before
    the newest, because the gait's activation of tick k may arrive before the controller's own state
    k (the gait and the controllers run in parallel) and must not be used before tick k+1 (see
    :class:`bore_control.module_controller.ActivationInbox`). If no activation of tick >= k-1 has
    arrived, the state waits (event-driven: the activation's arrival processes it) for at most
    ``activation_wait`` wall seconds (``first_activation_wait`` before the first activation since the
    start: the gait may not be discovered yet), after which the last known activation (or HOLD) is used and
    the wait counted; after such a timeout the gait counts as lost and each state waits only
    ``lost_activation_wait`` (short, not counted) until an activation arrives, so a missing gait
    costs one long wait, and the world runs on slowly (not at full speed) while it restarts. With
    ``lockstep`` false (the simulator's real-time mode) it never waits. States holding NaN or inf
    are dropped, counted, warned about (throttled), and answered with the module's hold command so
    lockstep does not stall.

    Watchdogs (docs/DESIGN.md, "Faults"): the gait counts as lost after a lockstep wait timed out
    (wall time, ``activation_wait``) or when the activation in use is older than
    ``activation_timeout`` seconds of sim time against the state being answered; while it is lost
    the controller acts on the SAFE_HOLD activation (anchors engage and keep their force, PMs stop,
    the drill stops), not on the last activation it had. Without any state for ``state_timeout``
    wall seconds (the simulator is gone) it sends its hold command once. Fault injection
    (:mod:`bore_common.faults`, parameter ``faults``): drop and delay of /gait/activation, NaN in
    its own command, a frozen /<module>/state.

    Parameters of every controller: ``module``, ``control_rate`` (gains.yaml's by default),
    ``activation_wait``, ``first_activation_wait``, ``lockstep``, ``activation_timeout``,
    ``state_timeout``, ``frozen_state_ticks``, ``faults``, ``fault_seed``; each subclass adds its
    gains section (``declare_section``) and its own.
    """

    #: subclasses set these
    MODULES: tuple[str, ...] = ()
    STATE_TYPE: Any = None
    KIND = "controller"

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        lean_node(self)
        from bore_msgs.msg import Activation, VelocityCommand

        from bore_control.config import load_gains, load_robot_params

        self._Activation = Activation
        self.robot = load_robot_params()
        self.gains = load_gains()
        module = declare(
            self, "module", self.MODULES[0], f"module this {self.KIND} drives", choices=self.MODULES
        )
        self.module = module
        gains_meta = {f.name: dict(f.metadata) for f in dataclasses.fields(type(self.gains))}
        rate = declare(
            self,
            "control_rate",
            self.gains.control_rate,
            "control rate (Hz): dt = 1/control_rate",
            meta=gains_meta["control_rate"],
        )
        self.dt = 1.0 / rate
        self.activation_wait = declare(
            self,
            "activation_wait",
            ACTIVATION_WAIT,
            "wall seconds to wait for the activation of tick k-1",
            meta=seconds_range(60.0),
        )
        self.first_activation_wait = declare(
            self,
            "first_activation_wait",
            STARTUP_TIMEOUT,
            "wall seconds to wait for the first activation after a (re)start (discovery of the gait)",
            meta=seconds_range(3600.0),
        )
        self.lost_activation_wait = declare(
            self,
            "lost_activation_wait",
            LOST_ACTIVATION_WAIT,
            "wall seconds to wait per tick for an activation while the gait is lost (0: none)",
            meta={"lo": 0.0, "hi": 60.0},
        )
        self.lockstep = declare(self, "lockstep", True, "lockstep protocol (false: simulator real-time mode)")
        self.activation_timeout = declare(
            self,
            "activation_timeout",
            ACTIVATION_TIMEOUT,
            "sim s: an activation older than this (against the state's stamp) means the gait is lost",
            meta=seconds_range(),
        )
        self.state_timeout = declare(
            self,
            "state_timeout",
            2.0,
            "wall s without a module state before the hold command is sent (simulator lost)",
            meta=seconds_range(),
        )
        self.frozen_limit = declare(
            self,
            "frozen_state_ticks",
            FROZEN_STATE_TICKS,
            "ticks of a bit-identical state while commanding motion before the state counts as frozen "
            "(a stuck sensor: hold until it changes; 0: off)",
            meta=value_range(0, 1000000),
        )
        fault_text = declare(self, "faults", "", "injected faults, ';'-separated (bore_common.faults)")
        seed = declare(
            self, "fault_seed", 0, "seed of the dropped-message choice", meta=value_range(0, 2**31 - 1)
        )
        self.configure()  # subclass: parameters and control law
        self._setup_faults(fault_text, seed)
        self.live = self.live_gains()
        self.live.install()

        from bore_control.module_controller import ActivationInbox, FrozenStateWatch

        self.dropped_states = 0
        self.stale_states = 0
        self.dropped_activations = 0
        self.commands_sent = 0
        self.state_timeouts = 0
        safe = self._safe_activation(Activation)
        self.inbox = ActivationInbox(safe, lockstep=self.lockstep, activation_timeout=self.activation_timeout)
        self.frozen_watch = FrozenStateWatch(self.frozen_limit)
        self._last_state_tick = -1
        self._last_state_wall = -math.inf
        self._pending: Any = None
        self._cmd = VelocityCommand()
        self._cmd.module = module
        self._cmd.joint_names = list(self.controller.joint_names)
        self._pub = self.create_publisher(
            VelocityCommand, f"/{module}/command", STATE_QOS, event_callbacks=no_pub_events()
        )
        self._wait_timer = self.create_timer(
            self.activation_wait, self._on_wait_timeout, clock=steady_clock(), autostart=False
        )
        self._first_wait_timer = self.create_timer(
            self.first_activation_wait, self._on_wait_timeout, clock=steady_clock(), autostart=False
        )
        self._lost_wait_timer = self.create_timer(
            max(self.lost_activation_wait, 1e-3),
            self._on_lost_wait_timeout,
            clock=steady_clock(),
            autostart=False,
        )
        self.create_subscription(
            Activation,
            "/gait/activation",
            self._on_activation,
            ACTIVATION_SUB_QOS,
            event_callbacks=no_sub_events(),
        )
        self.create_subscription(
            self.STATE_TYPE, f"/{module}/state", self._on_state, STATE_QOS, event_callbacks=no_sub_events()
        )
        self._sim_hold = SimulationHold(self)
        self._state_watchdog = self.create_timer(
            self.state_timeout / 2.0, self._on_state_watchdog, clock=steady_clock()
        )
        from diagnostic_msgs.msg import DiagnosticArray

        self._diag_pub = self.create_publisher(
            DiagnosticArray, "/diagnostics", LATCHED_QOS, event_callbacks=no_pub_events()
        )
        self._publish_diagnostics()
        faults = f", faults {'; '.join(f.text for f in self.faults)}" if self.faults else ""
        self.get_logger().info(
            f"{module} {self.KIND} ready (dt {self.dt:g} s, lockstep {self.lockstep}{faults})"
        )

    # ---------------------------------------------------------------- safety and faults

    @staticmethod
    def _safe_activation(activation_type: Any) -> Any:
        """The SAFE_HOLD activation of the gait's table: both anchors engage, nothing else moves."""
        from bore_control.conversions import fill_activation
        from bore_control.module_controller import safe_hold_activation

        return fill_activation(activation_type(), safe_hold_activation(), 0)

    def _setup_faults(self, text: str, seed: int) -> None:
        from bore_common.faults import (
            ACTIVATION_TOPIC,
            CommandFaults,
            DelayLine,
            LinkFaults,
            SensorFreeze,
            max_delay_ticks,
            parse_faults,
        )

        faults, problems = parse_faults(t for t in text.split(";") if t.strip())
        if problems:
            raise ConfigurationError(f"parameter faults = {text!r}: " + "; ".join(problems))
        self.faults = [
            f
            for f in faults
            if f.target in (ACTIVATION_TOPIC, f"/{self.module}/command", f"/{self.module}/state")
        ]
        self._act_link = LinkFaults(self.faults, ACTIVATION_TOPIC, self.dt, seed)
        self._act_delay = DelayLine(max_delay_ticks(self.faults, self.dt)) if self._act_link.delays else None
        self._nan = CommandFaults(self.faults, f"/{self.module}/command")
        self._freeze = SensorFreeze(self.faults, f"/{self.module}/state")

    def _publish_diagnostics(self) -> None:
        """/diagnostics (latched): the counters of rejected inputs, on every change (rare: no timer)."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        counters = {
            "dropped_states": self.dropped_states,  # NaN or inf
            "stale_states": self.stale_states,  # older tick than one already answered
            "dropped_activations": self.dropped_activations,  # non-finite or out-of-range fields
        }
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK if not any(counters.values()) else DiagnosticStatus.WARN,
            name=self.get_name(),
            message="inputs rejected" if any(counters.values()) else "ok",
            hardware_id=self.module,
            values=[KeyValue(key=k, value=str(v)) for k, v in counters.items()],
        )
        self._diag_pub.publish(DiagnosticArray(status=[status]))

    def _on_state_watchdog(self) -> None:
        if self._last_state_tick < 0 or self._pending is not None:
            return
        if self._sim_hold.held:  # paused on purpose: the silence counts from the play
            self._last_state_wall = time.monotonic()
            return
        silent = time.monotonic() - self._last_state_wall
        if silent < self.state_timeout or self.commands_sent == 0:
            return
        self.state_timeouts += 1
        # Real time: the simulator applies the latest command, so the hold command is what it must
        # see. Lockstep: it applies nothing without a state of its own tick (and gives its own hold
        # command on a timeout), so a repeated tick would only add a duplicate to the record.
        action = "sent the hold command" if not self.lockstep else "nothing to command in lockstep"
        self.get_logger().warn(
            f"no /{self.module}/state for {silent:.1f} s (wall): simulator lost, {action} "
            f"({self.state_timeouts} times so far)",
            throttle_duration_sec=WARN_THROTTLE,
        )
        if not self.lockstep:
            self.hold()
            self._pub.publish(self._cmd)
        self._last_state_wall = time.monotonic()  # once per state_timeout, not at every check

    # ---------------------------------------------------------------- subclass interface

    def configure(self) -> None:
        """Declare the module's own parameters and set ``self.controller`` (a ModuleController)."""
        raise NotImplementedError

    #: the gains section whose fields are live parameters, and further live ones (name -> gains key)
    LIVE_SECTION = ""
    LIVE_EXTRA: dict[str, str] = {}

    def build_controller(self, gains: Any) -> Any:
        """The module controller with these gains (what ``configure`` built; live parameters
        build it again to find what a change touches)."""
        raise NotImplementedError

    def live_gains(self) -> Any:
        """The live parameters (:class:`bore_control.live_params.LiveGains`): the gains section's
        fields and ``LIVE_EXTRA``; every other parameter is read-only."""
        from bore_control.live_params import LiveGains

        live = LiveGains(self, self.gains, self.build_controller, lambda: self.controller)
        live.bind_section(self.LIVE_SECTION)
        for name, key in self.LIVE_EXTRA.items():
            live.bind(name, key)
        return live

    @property
    def activation_timeouts(self) -> int:
        return self.inbox.activation_timeouts

    @property
    def safe_hold_ticks(self) -> int:
        """Ticks answered with the SAFE_HOLD activation (gait lost)."""
        return self.inbox.safe_hold_ticks

    @property
    def frozen_detections(self) -> int:
        return self.frozen_watch.detections

    def compute(self, msg: Any, activation: Any) -> None:
        """Fill the command from the control law (activation None = HOLD)."""
        self._cmd.joint_velocity, self._cmd.motor_velocity = self.controller.update(msg, activation)

    def hold(self) -> None:
        """Fill the command with the module's hold command (zero velocity)."""
        self._cmd.joint_velocity, self._cmd.motor_velocity = self.controller.hold()

    # ---------------------------------------------------------------- callbacks

    def _on_activation(self, msg: Any) -> None:
        problem = activation_problem(msg)
        if problem:
            self.dropped_activations += 1
            self.get_logger().warn(
                f"dropped activation of tick {msg.tick}: {problem} ({self.dropped_activations} so far)",
                throttle_duration_sec=WARN_THROTTLE,
            )
            self._publish_diagnostics()
            return
        inbox = self.inbox
        tick = msg.tick
        if tick < inbox.newest_tick:
            return
        st = msg.header.stamp
        stamp = stamp_seconds(st)
        link = self._act_link
        if link.enabled and tick > inbox.newest_tick:
            if link.drop(tick, stamp):
                inbox.arrived_lost(tick)  # lost on the way: no lockstep wait, its content is gone
                self._release_pending(tick)
                return
            if self._act_delay is not None:
                self._act_delay.push(tick, msg)
        was_lost = inbox.gait_lost
        inbox.receive(tick, stamp, msg)
        if was_lost:
            self.get_logger().info(f"activation of tick {tick} arrived: gait back")
        self._release_pending(tick)

    def _release_pending(self, tick: int) -> None:
        pending = self._pending
        if pending is not None and self.inbox.releases(tick, pending.tick):
            self._cancel_waits()
            self._pending = None
            self._answer(pending)

    def _on_state(self, msg: Any) -> None:
        if self._pending is not None:  # only outside lockstep: a newer state overtook the wait
            self._cancel_waits()
            pending, self._pending = self._pending, None
            self._answer(pending)
        if not self.controller.state_finite(msg):
            self.dropped_states += 1
            self.get_logger().warn(
                f"dropped /{self.module}/state of tick {msg.tick} holding NaN or inf; sent hold "
                f"({self.dropped_states} dropped so far)",
                throttle_duration_sec=WARN_THROTTLE,
            )
            self._publish_diagnostics()
            self.hold()
            self._publish(msg)
            return
        tick = msg.tick
        if tick < self._last_state_tick:
            if tick != 0:
                # a stale or out-of-order state: nobody waits for its command any more
                self.stale_states += 1
                self.get_logger().warn(
                    f"dropped /{self.module}/state of tick {tick} older than tick {self._last_state_tick} "
                    f"({self.stale_states} so far)",
                    throttle_duration_sec=WARN_THROTTLE,
                )
                self._publish_diagnostics()
                return
            # ticks went back to 0 (/sim/reset): forget the old activations
            self.inbox.reset()
            if self._act_delay is not None:
                self._act_delay.clear()
        self._last_state_tick = tick
        self._last_state_wall = time.monotonic()
        if self._freeze.enabled:
            st = msg.header.stamp
            msg = self._freeze.apply(msg, stamp_seconds(st))
        if self.inbox.must_wait(tick):
            self._pending = msg
            # before any activation arrived the gait may not be discovered yet: the start-up wait
            (self._wait_timer if self.inbox.has_activation else self._first_wait_timer).reset()
            return
        if self.lost_activation_wait > 0.0 and self.inbox.lost_wait(tick):
            self._pending = msg
            self._lost_wait_timer.reset()
            return
        self._answer(msg)

    def _cancel_waits(self) -> None:
        self._wait_timer.cancel()
        self._first_wait_timer.cancel()
        self._lost_wait_timer.cancel()

    def _on_lost_wait_timeout(self) -> None:
        """The gait is still lost: answer on SAFE_HOLD (expected while it restarts, not counted)."""
        self._cancel_waits()
        pending, self._pending = self._pending, None
        if pending is not None:
            self._answer(pending)

    def _on_wait_timeout(self) -> None:
        first = not self._first_wait_timer.is_canceled()
        self._cancel_waits()
        pending, self._pending = self._pending, None
        if pending is None:
            return
        self.inbox.wait_timed_out()
        waited = self.first_activation_wait if first else self.activation_wait
        self.get_logger().warn(
            f"no activation of tick >= {pending.tick - 1} within {waited:g} s (wall): gait "
            f"lost, acting on SAFE_HOLD ({self.inbox.activation_timeouts} timeouts so far)",
            throttle_duration_sec=WARN_THROTTLE,
        )
        self._answer(pending)

    def _select(self, msg: Any) -> Any:
        """The activation to act on at ``msg``'s tick (None: HOLD; the SAFE_HOLD one: gait lost)."""
        tick = msg.tick
        st = msg.header.stamp
        now = stamp_seconds(st)
        chosen: Any = False
        if self._act_delay is not None:
            late = self._act_link.delay_ticks(now)
            act = self._act_delay.newest_at_most(tick - 1 - late if self.lockstep else tick - late)
            if act is None:
                chosen = None
            else:
                at = act.header.stamp
                chosen = (act.tick, stamp_seconds(at), act)
        activation, event = self.inbox.select(tick, now, chosen)
        if event == "lost":
            self.get_logger().warn(
                f"tick {tick}: gait lost (activation older than {self.activation_timeout:g} s of "
                f"sim time or a timed-out wait): acting on SAFE_HOLD until it is back"
            )
        return activation

    def _answer(self, msg: Any) -> None:
        if self._state_frozen(msg):
            self.hold()
        else:
            self.compute(msg, self._select(msg))
        self._publish(msg)

    def _state_frozen(self, msg: Any) -> bool:
        """Stuck-sensor watchdog (:class:`bore_control.module_controller.FrozenStateWatch`)."""
        watch = self.frozen_watch
        if not watch.limit:
            return False
        moving = any(abs(v) > 1e-9 for v in self._cmd.motor_velocity)
        frozen, event = watch.check(self.controller.state_signature(msg), moving)
        if event == "resumed":
            self.get_logger().info(f"tick {msg.tick}: /{self.module}/state changes again: control resumed")
        elif event == "frozen":
            self.get_logger().warn(
                f"tick {msg.tick}: /{self.module}/state unchanged for {watch.repeated_ticks} ticks while "
                f"commanding motion: sensor frozen, holding until it changes ({watch.detections} so far)"
            )
        return frozen

    def _publish(self, msg: Any) -> None:
        cmd = self._cmd
        cmd.header.stamp = msg.header.stamp
        cmd.tick = msg.tick
        if self._nan.enabled:
            st = msg.header.stamp
            if self._nan.corrupt(stamp_seconds(st)):
                n = len(cmd.joint_names)
                cmd.joint_velocity = [math.nan] * n
                cmd.motor_velocity = [math.nan] * n
        self._pub.publish(cmd)
        self.commands_sent += 1
