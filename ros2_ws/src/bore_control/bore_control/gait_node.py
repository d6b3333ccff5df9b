"""``gait_state_machine``: the centralized gait state machine as a node.

Subscribes the five module states (``/ehm/state``, ``/dpm/state``, ``/fam/state``, ``/bpm/state``,
``/bam/state``); once it holds all five of tick k it steps :class:`bore_control.gait.GaitStateMachine`
once and publishes ``/gait/activation`` (reliable, transient local, keep last 1) with tick k. If
some module's state lags the newest by more than ``stale_timeout`` (sim time), it steps on what it
has and the core enters SAFE_HOLD. ``/gait/status`` is published on every transition and at
``status_rate`` Hz of sim time. Services (std_srvs/Trigger): ``/gait/start``, ``/gait/pause``
(SAFE_HOLD, published at once), ``/gait/resume`` (lifts only the causes safe to lift: not a
time limit or stale inputs beyond the resume policy; ``GaitStatus.hold_cause``). Parameters: the
gait section of gains.yaml
(``cycles``, ``anchoring_force``, ``mission_feed_rate``, the hysteresis and the ``<state>_time_limit``
of every running state, ...: declared from the dataclass, so a new gains.yaml entry is a parameter
too; a time-limit SAFE_HOLD is published at once with its reason in ``GaitStatus.reason``),
``autostart`` (false), ``status_rate`` (10 Hz). States holding NaN or inf are dropped, counted
(``GaitStatus.dropped_inputs``) and warned about (throttled).

Watchdogs and restart (docs/DESIGN.md, "Faults"): with no module state at all for
``input_wall_timeout`` wall seconds (``first_tick_wall_timeout`` before tick 1: the simulator
may wait for discovery at tick 0) a running gait enters SAFE_HOLD. ``resume_state`` and
``resume_cycle`` start a gait that replaces one that died: in SAFE_HOLD, with that many cycles
done, and ``/gait/resume`` returns to ``resume_state`` (``GaitStatus.resume_state_name``). With
``resume_when_fresh`` such a gait resumes by itself at its first tick whose inputs are all fresh
(the check ``/gait/resume`` makes), once: the world runs on while a supervisor would still be
discovering the new gait's service.
"""

from __future__ import annotations

import math
import time
from typing import Any

from bore_common.node_common import (
    WARN_THROTTLE,
    ConfigurationError,
    SimulationHold,
    declare,
    declare_section,
    lean_node,
    no_pub_events,
    no_sub_events,
    run,
    seconds_range,
    steady_clock,
)
from bore_common.qos import ACTIVATION_QOS, LATCHED_QOS, STATE_QOS
from bore_common.stamps import stamp_seconds
from bore_common.timeouts import INPUT_WALL_TIMEOUT, STARTUP_TIMEOUT
from bore_description.params import value_range
from bore_msgs.msg import Activation, AnchorState, DrillState, GaitStatus, PropulsionState
from rclpy.node import Node
from std_srvs.srv import Trigger

from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_control.conversions import fill_activation
from bore_control.gait import MODULES, RUNNING_STATES, GaitInputs, GaitState, GaitStateMachine, HoldCause
from bore_control.live_params import LiveGains
from bore_control.tick_sync import TickSynchroniser

_EHM, _DPM, _FAM, _BPM, _BAM = range(5)


class GaitStateMachineNode(Node):
    """The gait state machine node (see the module docstring)."""

    def __init__(self, node_name: str = "gait_state_machine", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        lean_node(self)
        robot = load_robot_params()
        gains = load_gains()
        changes = declare_section(self, gains.gait)
        if changes:
            gains = with_overrides(gains, **{f"gait__{k}": v for k, v in changes.items()})
        self.autostart = declare(self, "autostart", False, "start the gait at once (else call /gait/start)")
        rate = declare(
            self,
            "status_rate",
            10.0,
            "GaitStatus rate (Hz of sim time), besides transitions",
            meta=value_range(0.0, 1000.0, lo_open=True),
        )
        self.status_period = 1.0 / rate
        self.input_wall_timeout = declare(
            self,
            "input_wall_timeout",
            INPUT_WALL_TIMEOUT,
            "wall s without any module state before a running gait enters SAFE_HOLD (simulator lost)",
            meta=seconds_range(),
        )
        self.first_tick_wall_timeout = declare(
            self,
            "first_tick_wall_timeout",
            STARTUP_TIMEOUT + INPUT_WALL_TIMEOUT,
            "the same before tick 1 (the simulator may wait its first_command_timeout at tick 0 for a "
            "controller to be discovered)",
            meta=seconds_range(),
        )
        running = tuple(s.name for s in RUNNING_STATES)
        resume_state = declare(
            self,
            "resume_state",
            "",
            "restart of a gait that died: start in SAFE_HOLD, resume returns to this state",
            choices=("", *sorted(running)),
        )
        resume_cycle = declare(
            self, "resume_cycle", 0, "restart: cycles already done", meta=value_range(0, 1000)
        )
        resume_when_fresh = declare(
            self,
            "resume_when_fresh",
            False,
            "restart: resume by itself at the first tick with fresh inputs (else wait for /gait/resume)",
        )
        self._resume_pending = bool(resume_state) and resume_when_fresh
        self.core = GaitStateMachine(robot, gains)
        if resume_state:
            try:
                self.core.restore(GaitState[resume_state], resume_cycle)
            except ValueError as exc:
                raise ConfigurationError(f"parameter resume_cycle = {resume_cycle}: {exc}") from None
        self.inputs = GaitInputs()
        self._feed_limited_by = ""  # the last feed limit logged
        self._apply = (self._apply_ehm, self._apply_dpm, self._apply_fam, self._apply_bpm, self._apply_bam)
        self.sync = TickSynchroniser(
            self.inputs.stamps, self._apply_row, self._step, stale_limit=gains.gait.stale_timeout
        )
        self.dropped_inputs = 0
        self._next_status = 0.0
        self.live = self._live_gains(robot, gains)

        self._act = Activation()
        self._status = GaitStatus()
        self._status.cycles_target = self.core.cycles
        pe = no_pub_events
        self._act_pub = self.create_publisher(
            Activation, "/gait/activation", ACTIVATION_QOS, event_callbacks=pe()
        )
        self._status_pub = self.create_publisher(
            GaitStatus, "/gait/status", LATCHED_QOS, event_callbacks=pe()
        )
        for kind, topic, cb in (
            (DrillState, "/ehm/state", self._on_ehm),
            (PropulsionState, "/dpm/state", self._on_dpm),
            (AnchorState, "/fam/state", self._on_fam),
            (PropulsionState, "/bpm/state", self._on_bpm),
            (AnchorState, "/bam/state", self._on_bam),
        ):
            self.create_subscription(kind, topic, cb, STATE_QOS, event_callbacks=no_sub_events())
        self.create_service(Trigger, "/gait/start", self._srv_start)
        self.create_service(Trigger, "/gait/pause", self._srv_pause)
        self.create_service(Trigger, "/gait/resume", self._srv_resume)
        # A plan's end reached (steering_controller): DONE at the end of the cycle under way.
        self.create_service(Trigger, "/gait/finish_after_cycle", self._srv_finish)
        self._stamp = None  # header stamp of the newest state
        self._last_input_wall = time.monotonic()
        self._sim_hold = SimulationHold(self)
        self.create_timer(
            min(0.5, self.input_wall_timeout / 2.0), self._on_input_watchdog, clock=steady_clock()
        )
        if self.autostart and not resume_state:
            self.core.start()
        self._publish_status()
        self.live.install()
        self.get_logger().info(
            f"gait ready: {self.core.cycles} cycles, anchoring force {self.core.params.anchoring_force:g} N, "
            f"feed {self.core.feed_rate:g} m/s, {'autostart' if self.autostart else 'wait for /gait/start'}"
        )

    def _live_gains(self, robot: Any, gains: Any) -> LiveGains:
        """The gait section as live parameters (all but ``mode``: a gait is not switched mid-run)."""

        def applied(new: Any, _changed: list[str]) -> None:
            self._status.cycles_target = self.core.cycles
            self.sync.stale_limit = new.gait.stale_timeout
            self._publish_status()  # the new cycles target at once

        live = LiveGains(self, gains, lambda g: GaitStateMachine(robot, g), lambda: self.core, applied)
        live.bind_section("gait", read_only=("mode",))
        return live

    # ---------------------------------------------------------------- inputs

    def _drop(self, index: int, msg: Any) -> None:
        """A state holding NaN or inf: its values are not used, but its tick counts as arrived (lockstep
        goes on with the last valid values); its stamp does not advance, so a module that keeps sending
        bad states goes stale and the gait enters SAFE_HOLD."""
        self.dropped_inputs += 1
        self.get_logger().warn(
            f"dropped /{MODULES[index]}/state of tick {msg.tick} holding NaN or inf "
            f"({self.dropped_inputs} dropped so far)",
            throttle_duration_sec=WARN_THROTTLE,
        )

    # Applying one state to the inputs (at step time, see _arrived): False when it holds NaN or inf.
    def _apply_ehm(self, msg: DrillState) -> bool:
        speed, torque, force = msg.speed, msg.cutting_torque, msg.feed_force
        if not math.isfinite(speed + torque + force):
            return False
        inputs = self.inputs
        inputs.drill_speed = speed
        inputs.cutting_torque = torque
        inputs.feed_force = force
        return True

    def _apply_dpm(self, msg: PropulsionState) -> bool:
        if not math.isfinite(msg.position + msg.actuator_force):
            return False
        self.inputs.dpm_position = msg.position
        self.inputs.dpm_force = msg.actuator_force
        return True

    def _apply_bpm(self, msg: PropulsionState) -> bool:
        if not math.isfinite(msg.position + msg.actuator_force):
            return False
        self.inputs.bpm_position = msg.position
        self.inputs.bpm_force = msg.actuator_force
        return True

    @staticmethod
    def _apply_anchor(forces: list[float], msg: AnchorState) -> bool:
        f0, f1 = float(msg.normal_force[0]), float(msg.normal_force[1])
        if not math.isfinite(f0 + f1):
            return False
        forces[0] = f0
        forces[1] = f1
        return True

    def _apply_fam(self, msg: AnchorState) -> bool:
        if not self._apply_anchor(self.inputs.fam_force, msg):
            return False
        self.inputs.fam_slipping = bool(msg.slipping[0] or msg.slipping[1])
        return True

    def _apply_bam(self, msg: AnchorState) -> bool:
        if not self._apply_anchor(self.inputs.bam_force, msg):
            return False
        self.inputs.bam_slipping = bool(msg.slipping[0] or msg.slipping[1])
        return True

    def _on_ehm(self, msg: DrillState) -> None:
        self._arrived(_EHM, msg)

    def _on_dpm(self, msg: PropulsionState) -> None:
        self._arrived(_DPM, msg)

    def _on_fam(self, msg: AnchorState) -> None:
        self._arrived(_FAM, msg)

    def _on_bpm(self, msg: PropulsionState) -> None:
        self._arrived(_BPM, msg)

    def _on_bam(self, msg: AnchorState) -> None:
        self._arrived(_BAM, msg)

    def _on_input_watchdog(self) -> None:
        """Wall-time watchdog: a running gait that got module states and then none for
        ``input_wall_timeout`` (the simulator is gone or stalled) enters SAFE_HOLD; the sim-time
        check of the core cannot fire without states."""
        if not self.sync.started:
            return  # no state yet: the simulator has not started (bringup starts the gait first)
        if self._sim_hold.held:  # paused on purpose (simulation_interfaces): the silence counts from the play
            self._last_input_wall = time.monotonic()
            return
        silent = time.monotonic() - self._last_input_wall
        limit = self.input_wall_timeout if self.last_tick >= 1 else self.first_tick_wall_timeout
        if silent < limit or not self.core.running:
            return
        self.core.pause(f"no module state for {silent:.1f} s (wall)", HoldCause.INPUT_SILENT)
        self.get_logger().warn(f"SAFE_HOLD: {self.core.reason}")
        self.core.refresh_output(self.inputs if self.last_tick >= 0 else None)
        self._publish_activation(self.last_tick, self._stamp)
        self._publish_status()

    @property
    def last_tick(self) -> int:
        """Tick of the last step (-1: none yet)."""
        return self.sync.last_tick

    def _arrived(self, index: int, msg: Any) -> None:
        """Stage the state under its tick (:class:`bore_control.tick_sync.TickSynchroniser`)."""
        self._last_input_wall = time.monotonic()
        st = msg.header.stamp
        self.sync.arrive(index, msg.tick, stamp_seconds(st), msg)

    def _apply_row(self, row: list[Any]) -> None:
        apply = self._apply
        stamps = self.inputs.stamps
        for i, m in enumerate(row):
            if m is None:
                continue
            if apply[i](m):
                st = m.header.stamp
                stamps[i] = stamp_seconds(st)
            else:
                self._drop(i, m)

    # ---------------------------------------------------------------- step and publish

    def _step(self, tick: int, now: float, state: Any) -> None:
        stamp = state.header.stamp
        self._stamp = stamp
        out = self.core.step(self.inputs, now)
        if self._resume_pending:
            self._resume_if_fresh(tick)
        self._publish_activation(tick, stamp)
        if out.feed_limited_by != self._feed_limited_by:
            self._feed_limited_by = out.feed_limited_by
            if out.feed_limited_by:
                self.get_logger().info(
                    f"tick {tick}: feed limited by {out.feed_limited_by} to {out.feed_rate:.3g} m/s"
                )
        if out.transition:
            self.get_logger().info(f"tick {tick}: {GaitState(out.state).name} ({out.transition})")
            self._publish_status()
        elif now >= self._next_status:
            self._publish_status()

    def _resume_if_fresh(self, tick: int) -> None:
        """A restarted gait's own resume, refused (and tried again next tick) while inputs are stale."""
        if self.core.state != GaitState.SAFE_HOLD:
            self._resume_pending = False  # resumed on request meanwhile
            return
        ok, message = self.core.resume()
        if ok:
            self._resume_pending = False  # in force from the next tick, as a /gait/resume is
            self.get_logger().info(f"tick {tick}: {message} (restarted, inputs fresh)")
            self._publish_status()

    def _publish_activation(self, tick: int, stamp: Any) -> None:
        out = self.core.output
        act = self._act
        if stamp is not None:
            act.header.stamp = stamp
        fill_activation(act, out, max(tick, 0))
        self._act_pub.publish(act)

    def _publish_status(self) -> None:
        core = self.core
        st = self._status
        if self._stamp is not None:
            st.header.stamp = self._stamp
        st.tick = max(self.last_tick, 0)
        st.state = int(core.state)
        st.state_name = core.state.name
        st.cycle = core.cycle
        st.time_in_state = core.time_in_state()
        st.running = core.running
        st.reason = core.reason
        st.resume_state_name = core.resume_state.name if core.state == GaitState.SAFE_HOLD else ""
        st.hold_cause = int(core.hold_cause)
        st.dropped_inputs = self.dropped_inputs
        self._status_pub.publish(st)
        self._next_status = (math.floor(core.now / self.status_period) + 1) * self.status_period

    # ---------------------------------------------------------------- services

    def _reply(self, response: Trigger.Response, ok: bool, message: str) -> Trigger.Response:
        response.success = ok
        response.message = message
        self.get_logger().info(f"request: {message}")
        self._publish_status()
        return response

    def _srv_start(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        ok, message = self.core.start()
        return self._reply(response, ok, message)

    def _srv_pause(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        ok, message = self.core.pause()
        if ok:
            # Safety first: publish SAFE_HOLD now rather than at the next tick.
            self.core.refresh_output(self.inputs if self.last_tick >= 0 else None)
            self._publish_activation(self.last_tick, self._stamp)
        return self._reply(response, ok, message)

    def _srv_resume(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        ok, message = self.core.resume()
        return self._reply(response, ok, message)

    def _srv_finish(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.core.finish_after_cycle()
        self._status.cycles_target = self.core.cycles
        self._publish_status()
        return self._reply(response, True, f"DONE after cycle {self.core.cycles}")


def main(args: list[str] | None = None) -> int:
    return run(lambda: GaitStateMachineNode(), "gait_state_machine", args)


if __name__ == "__main__":
    raise SystemExit(main())

__all__ = ["MODULES", "GaitStateMachineNode", "main"]
