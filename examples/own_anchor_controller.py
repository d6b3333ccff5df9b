#!/usr/bin/env python3
"""A reference anchor controller written against the protocol of docs/own_controller.md only.

It imports rclpy, bore_msgs and PyYAML, nothing else of the project, and replaces the FAM's (or
the BAM's) controller in a mission:

    bringup --cycles 1 --node-command "fam_controller=python3 examples/own_anchor_controller.py"

bringup appends ``--ros-args -r __node:=fam_controller -p module:=fam -p lockstep:=true ...``.

The control law is the project's anchor law, written out: force control of the mean pad force to the
anchoring force (a PID with clamping anti-windup and a filtered derivative on the measurement) plus
a P loop that keeps the pad travels equal (activation 1), a P loop to the retract position
(activation -1), zero velocity (activation 0). Its numbers come from the same files the project's
nodes read: gains.yaml (``anchor`` section, ``gait.anchoring_force``) and robot.yaml
(``transmission``, the module's stroke), ``$BORE_GAINS_CONFIG`` / ``$BORE_ROBOT_CONFIG`` when set (bringup
sets them to the run's files), else the installed ones.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

import rclpy
import rclpy.executors
import yaml
from bore_msgs.msg import Activation, AnchorState, VelocityCommand
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# The protocol's QoS (docs/own_controller.md): state and command reliable, volatile, keep last 1000;
# the activation reliable, transient local (a late joiner gets the current one), a reader queue of 10.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
ACTIVATION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def parameter_file(env: str, package: str, name: str) -> dict[str, Any]:
    """The YAML file ``$env``, else ``share/<package>/config/<name>`` of the installed package."""
    path = os.environ.get(env, "")
    if not path:
        from ament_index_python.packages import get_package_share_directory

        path = str(Path(get_package_share_directory(package)) / "config" / name)
    return yaml.safe_load(Path(path).read_text())


class ForcePID:
    """PID on the measurement's derivative (filtered), output limited, clamping anti-windup."""

    def __init__(self, kp: float, ki: float, kd: float, tau: float, limit: float) -> None:
        self.kp, self.ki, self.kd, self.tau, self.limit = kp, ki, kd, tau, limit
        self.reset(0.0)

    def reset(self, measurement: float) -> None:
        self.previous = measurement
        self.derivative = 0.0
        self.integral = 0.0

    def update(self, reference: float, measurement: float, dt: float) -> float:
        if self.kd != 0.0:
            change = measurement - self.previous
            self.derivative = (self.tau * self.derivative + change) / (self.tau + dt)
        self.previous = measurement
        error = reference - measurement
        raw = self.kp * error + self.integral - self.kd * self.derivative
        out = min(max(raw, -self.limit), self.limit)
        step = self.ki * error * dt
        if not ((raw > self.limit and step > 0.0) or (raw < -self.limit and step < 0.0)):
            self.integral += step
        self.integral = min(max(self.integral, -self.limit), self.limit)
        return out


class OwnAnchorController(Node):
    def __init__(self) -> None:
        super().__init__("own_anchor_controller")
        gains = parameter_file("BORE_GAINS_CONFIG", "bore_control", "gains.yaml")
        robot = parameter_file("BORE_ROBOT_CONFIG", "bore_description", "robot.yaml")
        self.module = self.declare_parameter("module", "fam").value
        if self.module not in ("fam", "bam"):
            raise ValueError(f"parameter module = {self.module!r}: valid values fam, bam")
        self.lockstep = self.declare_parameter("lockstep", True).value
        self.activation_wait = self.declare_parameter("activation_wait", 0.5).value
        self.first_activation_wait = self.declare_parameter("first_activation_wait", 30.0).value
        anchor, gait, tx = gains["anchor"], gains["gait"], robot["transmission"]
        self.dt = 1.0 / float(gains["control_rate"])
        self.anchoring_force = float(
            self.declare_parameter("anchoring_force", float(gait["anchoring_force"])).value
        )
        self.ratio = float(tx["anchor_ratio"])  # m/rad
        self.vmax = float(tx["anchor_motor_max_speed"])  # rad/s
        self.max_force = float(tx["anchor_max_force"])  # N per pad
        self.stroke = (float(robot[self.module]["stroke_min"]), float(robot[self.module]["stroke_max"]))
        self.retract_position = float(anchor["retract_position"])
        self.retract_gain = float(anchor["retract_gain"])
        self.centring_gain = float(anchor["centring_gain"])
        self.pid = ForcePID(
            float(anchor["kp"]),
            float(anchor["ki"]),
            float(anchor["kd"]),
            float(anchor["derivative_filter_tau"]),
            self.vmax,
        )
        self.mode: int | None = None
        self.gait_target = 0.0
        # The two newest activations (tick, message): state k is answered with the latest of tick <= k-1.
        self.newest: tuple[int, Activation] | None = None
        self.previous: tuple[int, Activation] | None = None
        self.gait_lost = False
        self.pending: AnchorState | None = None
        self.safe_hold = Activation(state=Activation.STATE_SAFE_HOLD, fam=1, bam=1)
        self.cmd = VelocityCommand(module=self.module)
        self.cmd.joint_names = [f"{self.module}_pad_right_joint", f"{self.module}_pad_left_joint"]
        self.pub = self.create_publisher(VelocityCommand, f"/{self.module}/command", STATE_QOS)
        self.create_subscription(Activation, "/gait/activation", self.on_activation, ACTIVATION_QOS)
        self.create_subscription(AnchorState, f"/{self.module}/state", self.on_state, STATE_QOS)
        # one-shot waits: per tick, and the long one before the first activation
        self.wait_timer = self.create_timer(self.activation_wait, self.on_wait_timeout, autostart=False)
        self.first_wait_timer = self.create_timer(
            self.first_activation_wait, self.on_wait_timeout, autostart=False
        )
        self.get_logger().info(f"{self.module} own anchor controller ready (dt {self.dt:g} s)")

    # ------------------------------------------------------------------ lockstep
    def on_activation(self, msg: Activation) -> None:
        if self.newest is not None and msg.tick < self.newest[0]:
            return
        if self.newest is None or msg.tick > self.newest[0]:
            self.previous = self.newest
        self.newest = (msg.tick, msg)
        self.gait_lost = False
        if self.pending is not None and msg.tick + 1 >= self.pending.tick:
            self.cancel_waits()
            state, self.pending = self.pending, None
            self.answer(state, self.select(state.tick))

    def cancel_waits(self) -> None:
        self.wait_timer.cancel()
        self.first_wait_timer.cancel()

    def select(self, tick: int) -> Activation | None:
        """The activation for a state of ``tick``: the latest of tick <= k-1 (None: HOLD)."""
        if self.gait_lost:
            return self.safe_hold
        for entry in (self.newest, self.previous):
            if entry is not None and (entry[0] < tick or not self.lockstep):
                return entry[1]
        return None

    def on_state(self, msg: AnchorState) -> None:
        newest = -1 if self.newest is None else self.newest[0]
        if self.lockstep and msg.tick > 0 and newest + 1 < msg.tick and not self.gait_lost:
            # activation k-1 not in yet: wait for it (long before the first, the gait may be undiscovered)
            self.pending = msg
            (self.wait_timer if self.newest is not None else self.first_wait_timer).reset()
            return
        self.answer(msg, self.select(msg.tick))

    def on_wait_timeout(self) -> None:
        self.cancel_waits()
        if self.pending is None:
            return
        self.gait_lost = True  # until an activation arrives: act on SAFE_HOLD (engage and hold)
        self.get_logger().warn(f"no activation of tick {self.pending.tick - 1}: gait lost, SAFE_HOLD")
        state, self.pending = self.pending, None
        self.answer(state, self.safe_hold)

    # ------------------------------------------------------------------ control law
    def answer(self, state: AnchorState, activation: Activation | None) -> None:
        pos = [float(state.pad_position[0]), float(state.pad_position[1])]
        force = [float(state.normal_force[0]), float(state.normal_force[1])]
        act = 0 if activation is None else int(getattr(activation, self.module))
        target_field = 0.0 if activation is None else float(getattr(activation, f"{self.module}_force"))
        if target_field > 0.0:
            self.gait_target = min(target_field, self.max_force)  # the load-aware gait's target
            target = self.gait_target
        elif (
            activation is not None
            and activation.state == Activation.STATE_SAFE_HOLD
            and self.gait_target > 0.0
        ):
            target = self.gait_target  # gait lost: keep the force the pads held
        else:
            target = self.anchoring_force
        mean = 0.5 * (force[0] + force[1])
        if act != self.mode and act == 1:
            self.pid.reset(mean)  # bumpless: the integral restarts at zero output
        self.mode = act
        motor = [0.0, 0.0]
        if act == 1:
            diff = -0.5 * self.centring_gain * (pos[0] - pos[1]) / self.ratio
            diff = min(max(diff, -self.vmax), self.vmax)
            room = self.vmax - abs(diff)
            common = min(max(self.pid.update(target, mean, self.dt), -room), room)
            motor = [common + diff, common - diff]
        elif act == -1:
            for i in range(2):
                v = self.retract_gain * (self.retract_position - pos[i]) / self.ratio
                motor[i] = min(max(v, -self.vmax), self.vmax)
        for i in range(2):  # never beyond the stroke
            if (motor[i] > 0.0 and pos[i] >= self.stroke[1]) or (motor[i] < 0.0 and pos[i] <= self.stroke[0]):
                motor[i] = 0.0
        cmd = self.cmd
        cmd.header.stamp = state.header.stamp  # the stamp and tick of the state answered
        cmd.tick = state.tick
        cmd.motor_velocity = motor
        cmd.joint_velocity = [m * self.ratio for m in motor]
        if not all(math.isfinite(v) for v in cmd.joint_velocity):
            cmd.motor_velocity = cmd.joint_velocity = [0.0, 0.0]
        self.pub.publish(cmd)


def main() -> int:
    rclpy.init(args=sys.argv)
    node = OwnAnchorController()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
