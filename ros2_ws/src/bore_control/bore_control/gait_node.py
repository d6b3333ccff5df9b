"""``gait_state_machine``: the centralized gait state machine as a node.

Subscribes the five module states (``/ehm/state``, ``/dpm/state``, ``/fam/state``, ``/bpm/state``,
``/bam/state``); once it holds all five of tick k it steps :class:`bore_control.gait.GaitStateMachine`
once and publishes ``/gait/activation`` (reliable, transient local, keep last 1) with tick k. If
some module's state lags the newest by more than ``stale_timeout`` (sim time), it steps on what it
has and the core enters SAFE_HOLD. ``/gait/status`` is published on every transition and at
``status_rate`` Hz of sim time. Services (std_srvs/Trigger): ``/gait/start``, ``/gait/pause``
(SAFE_HOLD, published at once), ``/gait/resume``. Parameters: the gait section of gains.yaml
(``cycles``, ``anchoring_force``, ``mission_feed_rate``, ...), ``autostart`` (false),
``status_rate`` (10 Hz). States holding NaN or inf are dropped, counted
(``GaitStatus.dropped_inputs``) and warned about (throttled).
"""

from __future__ import annotations

import math
from typing import Any

from bore_msgs.msg import Activation, AnchorState, DrillState, GaitStatus, PropulsionState
from rclpy.node import Node
from std_srvs.srv import Trigger

from bore_control._node_common import LATCHED_QOS, STATE_QOS, WARN_THROTTLE, declare, declare_section, run
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_control.gait import MODULES, GaitInputs, GaitState, GaitStateMachine

_EHM, _DPM, _FAM, _BPM, _BAM = range(5)


class GaitStateMachineNode(Node):
    """The gait state machine node (see the module docstring)."""

    def __init__(self, node_name: str = "gait_state_machine", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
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
            meta={"lo": 0.0, "hi": 1000.0, "lo_open": True, "hi_open": False},
        )
        self.status_period = 1.0 / rate
        self.core = GaitStateMachine(robot, gains)
        self.inputs = GaitInputs()
        self.ticks = [-1, -1, -1, -1, -1]
        self.last_tick = -1  # tick of the last step
        self.dropped_inputs = 0
        self._next_status = 0.0
        self._stale_limit = gains.gait.stale_timeout

        self._act = Activation()
        self._status = GaitStatus()
        self._status.cycles_target = self.core.cycles
        self._act_pub = self.create_publisher(Activation, "/gait/activation", LATCHED_QOS)
        self._status_pub = self.create_publisher(GaitStatus, "/gait/status", LATCHED_QOS)
        self.create_subscription(DrillState, "/ehm/state", self._on_ehm, STATE_QOS)
        self.create_subscription(PropulsionState, "/dpm/state", self._on_dpm, STATE_QOS)
        self.create_subscription(AnchorState, "/fam/state", self._on_fam, STATE_QOS)
        self.create_subscription(PropulsionState, "/bpm/state", self._on_bpm, STATE_QOS)
        self.create_subscription(AnchorState, "/bam/state", self._on_bam, STATE_QOS)
        self.create_service(Trigger, "/gait/start", self._srv_start)
        self.create_service(Trigger, "/gait/pause", self._srv_pause)
        self.create_service(Trigger, "/gait/resume", self._srv_resume)
        self._stamp = None  # header stamp of the newest state
        if self.autostart:
            self.core.start()
        self._publish_status()
        self.get_logger().info(
            f"gait ready: {self.core.cycles} cycles, anchoring force {self.core.params.anchoring_force:g} N, "
            f"feed {self.core.feed_rate:g} m/s, {'autostart' if self.autostart else 'wait for /gait/start'}"
        )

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
        self._arrived(index, msg, valid=False)

    def _on_ehm(self, msg: DrillState) -> None:
        speed = msg.speed
        if not math.isfinite(speed):
            self._drop(_EHM, msg)
            return
        self.inputs.drill_speed = speed
        self._arrived(_EHM, msg)

    def _on_dpm(self, msg: PropulsionState) -> None:
        if not math.isfinite(msg.position):
            self._drop(_DPM, msg)
            return
        self.inputs.dpm_position = msg.position
        self._arrived(_DPM, msg)

    def _on_bpm(self, msg: PropulsionState) -> None:
        if not math.isfinite(msg.position):
            self._drop(_BPM, msg)
            return
        self.inputs.bpm_position = msg.position
        self._arrived(_BPM, msg)

    def _anchor(self, index: int, forces: list[float], msg: AnchorState) -> None:
        f0, f1 = float(msg.normal_force[0]), float(msg.normal_force[1])
        if not math.isfinite(f0 + f1):
            self._drop(index, msg)
            return
        forces[0] = f0
        forces[1] = f1
        self._arrived(index, msg)

    def _on_fam(self, msg: AnchorState) -> None:
        self._anchor(_FAM, self.inputs.fam_force, msg)

    def _on_bam(self, msg: AnchorState) -> None:
        self._anchor(_BAM, self.inputs.bam_force, msg)

    def _arrived(self, index: int, msg: Any, valid: bool = True) -> None:
        tick = msg.tick
        stamp = msg.header.stamp
        now = stamp.sec + stamp.nanosec * 1e-9
        self.ticks[index] = tick
        if valid:
            self.inputs.stamps[index] = now
        if tick <= self.last_tick:
            return
        if min(self.ticks) == tick:
            self._step(tick, now, stamp)
        elif min(self.inputs.stamps) < now - self._stale_limit and min(self.ticks) >= 0:
            self._step(tick, now, stamp)  # the core sees the stale module and enters SAFE_HOLD

    # ---------------------------------------------------------------- step and publish

    def _step(self, tick: int, now: float, stamp: Any) -> None:
        self.last_tick = tick
        self._stamp = stamp
        out = self.core.step(self.inputs, now)
        self._publish_activation(tick, stamp)
        if out.transition:
            self.get_logger().info(f"tick {tick}: {GaitState(out.state).name} ({out.transition})")
            self._publish_status()
        elif now >= self._next_status:
            self._publish_status()

    def _publish_activation(self, tick: int, stamp: Any) -> None:
        out = self.core.output
        act = self._act
        if stamp is not None:
            act.header.stamp = stamp
        act.tick = max(tick, 0)
        act.state = int(out.state)
        act.cycle = out.cycle
        act.dpm = out.dpm
        act.fam = out.fam
        act.bpm = out.bpm
        act.bam = out.bam
        act.drill_on = out.drill_on
        act.propulsion_enabled = out.propulsion_enabled
        act.feed_rate = out.feed_rate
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


def main(args: list[str] | None = None) -> int:
    return run(lambda: GaitStateMachineNode(), "gait_state_machine", args)


if __name__ == "__main__":
    raise SystemExit(main())

__all__ = ["MODULES", "GaitStateMachineNode", "main"]
