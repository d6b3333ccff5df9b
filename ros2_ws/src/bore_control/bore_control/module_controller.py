"""The controller side of the lockstep protocol, as a pure core (no rclpy; time is passed in).

- :class:`ModuleController` and its three kinds: a module's control law behind one call,
  ``update(state, activation) -> (joint_velocity, motor_velocity)``. ``state`` and ``activation``
  are read by attribute, so the bore_msgs messages (the nodes) and the world's state dataclasses
  with :class:`ActivationView` (the in-process loop) go through the same code.
- :class:`ActivationInbox`: which activation a module state of tick k is answered with (the latest
  of tick <= k-1, HOLD before the first), whether the state must wait for the gait, and the
  sim-time watchdog that switches to SAFE_HOLD when the gait is lost (docs/DESIGN.md, lockstep
  protocol and "Faults").
- :class:`FrozenStateWatch`: the stuck-sensor watchdog.

Used by ``bore_control.lockstep_controller.LockstepController`` (every controller node, in processes or
composed) and by ``bore_bringup.inprocess``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from bore_control.config import Gains, RobotParams
from bore_control.control_laws import AnchorControl, DrillControl, PropulsionControl
from bore_control.gait import ACTIVATION_TABLE, GaitState

ANCHOR_MODULES = ("fam", "bam")
PROPULSION_MODULES = ("dpm", "bpm")
DRILL_MODULES = ("ehm",)
_DRILLING = int(GaitState.DRILLING)
_SAFE_HOLD = int(GaitState.SAFE_HOLD)
#: States in which the DPM's speed is limited to Activation.feed_rate: the feed while drilling, and
#: the contraction that follows the BPM (x_DPM + x_BPM held) while it elongates.
_DPM_LIMITED_STATES = (_DRILLING, int(GaitState.ELONGATING_BPM))
#: Defaults of the controllers' lockstep watchdogs (node parameters ``activation_timeout``, sim s,
#: and ``frozen_state_ticks``).
ACTIVATION_TIMEOUT = 0.25
FROZEN_STATE_TICKS = 25


@dataclass
class ActivationView:
    """The fields of bore_msgs/Activation a controller reads (what the in-process loop passes)."""

    tick: int
    state: int
    cycle: int
    dpm: int
    fam: int
    bpm: int
    bam: int
    drill_on: bool
    propulsion_enabled: bool
    feed_rate: float
    fam_force: float = 0.0  # N per pad, anchoring force targets (0: the controller's own)
    bam_force: float = 0.0


def safe_hold_activation() -> ActivationView:
    """The SAFE_HOLD row of the gait's table: both anchors engage, nothing else moves."""
    dpm, fam, bpm, bam, drill_on = ACTIVATION_TABLE[GaitState.SAFE_HOLD]
    return ActivationView(-1, int(GaitState.SAFE_HOLD), 0, dpm, fam, bpm, bam, drill_on, False, 0.0)


class ModuleController:
    """One module's control law behind ``update(state, activation)`` (activation None = HOLD)."""

    module: str
    joint_names: tuple[str, ...]

    def update(self, state: Any, activation: Any) -> tuple[list[float], list[float]]:
        raise NotImplementedError

    def state_finite(self, state: Any) -> bool:
        raise NotImplementedError

    def state_signature(self, state: Any) -> tuple[float, ...] | None:
        """Measured values a live sensor never repeats bit for bit while the module moves (None:
        no frozen-state check)."""
        return None

    def hold(self) -> tuple[list[float], list[float]]:
        n = len(self.joint_names)
        return [0.0] * n, [0.0] * n


class AnchorController(ModuleController):
    """Force control of an anchor's two pads (``AnchorControl``)."""

    def __init__(
        self, robot: RobotParams, gains: Gains, module: str, dt: float, anchoring_force: float | None = None
    ) -> None:
        if module not in ANCHOR_MODULES:
            raise ValueError(f"module = {module!r}: not an anchor, valid values {', '.join(ANCHOR_MODULES)}")
        self.module = module
        self.joint_names = (f"{module}_pad_right_joint", f"{module}_pad_left_joint")
        self.law = AnchorControl(robot, gains, module, anchoring_force=anchoring_force)
        self.dt = dt
        self._pos = [0.0, 0.0]
        self._force = [0.0, 0.0]
        self.own_force = self.law.anchoring_force
        self._target_field = f"{module}_force"
        self._gait_target = 0.0  # the last target the gait sent (0: none, the paper's gait)

    def update(self, state: Any, activation: Any) -> tuple[list[float], list[float]]:
        act = 0 if activation is None else getattr(activation, self.module)
        pos, force = self._pos, self._force
        pos[0], pos[1] = float(state.pad_position[0]), float(state.pad_position[1])
        force[0], force[1] = float(state.normal_force[0]), float(state.normal_force[1])
        law = self.law
        # The gait's target (load-aware gait) within the pads' force range, else the own anchoring force.
        # On the SAFE_HOLD fallback of a lost gait (no target in it) the last target the gait sent is
        # kept: the pads go on holding the load they held, without a step in force.
        target = 0.0 if activation is None else float(getattr(activation, self._target_field, 0.0))
        if target > 0.0:
            self._gait_target = min(target, law.max_force)
            law.anchoring_force = self._gait_target
        elif self._gait_target > 0.0 and activation is not None and activation.state == _SAFE_HOLD:
            law.anchoring_force = self._gait_target
        else:
            law.anchoring_force = self.own_force
        law.update(act, pos, force, self.dt)
        return list(law.joint_velocity), list(law.motor_velocity)

    def state_finite(self, state: Any) -> bool:
        p0, p1 = state.pad_position
        f0, f1 = state.normal_force
        return math.isfinite(p0 + p1 + f0 + f1)

    def state_signature(self, state: Any) -> tuple[float, ...]:
        p0, p1 = state.pad_position
        f0, f1 = state.normal_force
        return (p0, p1, f0, f1)


class PropulsionController(ModuleController):
    """Position control of a propulsion module (``PropulsionControl``); the DPM's speed is limited
    to the gait's ``feed_rate`` while DRILLING (the feed) and ELONGATING_BPM (following the BPM)."""

    def __init__(
        self,
        robot: RobotParams,
        gains: Gains,
        module: str,
        dt: float,
        tilt: tuple[float, float] | None = None,
    ) -> None:
        """``tilt``: (pitch, yaw) rad that independent screws hold (``bore_control.steering``)."""
        if module not in PROPULSION_MODULES:
            raise ValueError(
                f"module = {module!r}: not a propulsion module, valid values {', '.join(PROPULSION_MODULES)}"
            )
        self.module = module
        # Independent screws (robot.yaml) are commanded each on its own, here all three at the law's
        # speed: the plate moves as the coupled joint and stays level.
        self.screws = robot.propulsion(module).screws == "independent"
        if self.screws:
            self.joint_names = tuple(f"{module}_screw_{i}_joint" for i in (1, 2, 3))
        else:
            self.joint_names = (f"{module}_joint",)
        self.law = PropulsionControl(robot, gains, module)
        self.dt = dt
        self._limit_feed = module == "dpm"
        self._ratio = robot.transmission.propulsion_ratio
        self.robot = robot
        self.tilt_hold = None
        if tilt is not None and any(tilt):
            self.set_tilt(*tilt)

    def set_tilt(self, pitch: float, yaw: float) -> None:
        """Hold the plate at this tilt (rad) from now on (a steering command; independent screws only)."""
        if not self.screws:
            raise ValueError(
                f"{self.module}: a tilt needs independent screws ({self.module}.screws = 'coupled')"
            )
        from bore_description.screw_platform import ScrewPlatform

        from bore_control.steering import TiltHold

        self.tilt_hold = TiltHold(ScrewPlatform.from_params(self.robot, self.module), pitch, yaw)

    def update(self, state: Any, activation: Any) -> tuple[list[float], list[float]]:
        law = self.law
        if activation is None:
            law.update(0, False, state.position, self.dt)
        else:
            limited = self._limit_feed and activation.state in _DPM_LIMITED_STATES
            limit = activation.feed_rate if limited else None
            act = getattr(activation, self.module)
            law.update(act, activation.propulsion_enabled, state.position, self.dt, limit)
        if self.tilt_hold is not None:
            speeds = self.tilt_hold.velocities(law.joint_velocity, state.screw_position)
            return speeds, [v / self._ratio for v in speeds]
        if self.screws:
            return [law.joint_velocity] * 3, [law.motor_velocity] * 3
        return [law.joint_velocity], [law.motor_velocity]

    def state_finite(self, state: Any) -> bool:
        return math.isfinite(state.position)

    def state_signature(self, state: Any) -> tuple[float, ...]:
        return (state.position, state.velocity, state.actuator_force)


class DrillController(ModuleController):
    """Speed control of the drill (``DrillControl``)."""

    def __init__(self, robot: RobotParams, gains: Gains, dt: float) -> None:
        self.module = "ehm"
        self.joint_names = ("drill_joint",)
        self.law = DrillControl(robot, gains)
        self.dt = dt

    def update(self, state: Any, activation: Any) -> tuple[list[float], list[float]]:
        law = self.law
        law.update(activation is not None and activation.drill_on, state.speed, self.dt)
        return [law.joint_velocity], [law.motor_velocity]

    def state_finite(self, state: Any) -> bool:
        return math.isfinite(state.speed)

    def state_signature(self, state: Any) -> tuple[float, ...]:
        # The motor torque and the face load move with every physics step of a turning bit, even
        # when its speed settles on the target exactly.
        return (state.speed, state.motor_torque, state.cutting_torque, state.feed_force)


def make_module_controller(
    module: str,
    robot: RobotParams,
    gains: Gains,
    dt: float,
    anchoring_force: float | None = None,
    tilt: tuple[float, float] | None = None,
) -> ModuleController:
    """The controller of ``module`` (ehm, dpm, fam, bpm, bam) with these parameters (``tilt``: a PM's
    held (pitch, yaw), rad)."""
    if module in ANCHOR_MODULES:
        return AnchorController(robot, gains, module, dt, anchoring_force)
    if module in PROPULSION_MODULES:
        return PropulsionController(robot, gains, module, dt, tilt)
    if module in DRILL_MODULES:
        return DrillController(robot, gains, dt)
    valid = ", ".join(DRILL_MODULES + PROPULSION_MODULES + ANCHOR_MODULES)
    raise ValueError(f"module = {module!r}: unknown, valid values {valid}")


class ActivationInbox:
    """The activations a controller has received, and the one a state of tick k is answered with.

    In lockstep the gait's activation of tick k may arrive before the controller's own state k (the
    gait runs beside the controllers) and must not be used before tick k+1, so the inbox keeps the
    newest activation and the one before it: :meth:`select` returns the latest of tick <= k-1 (None,
    i.e. HOLD, if there is none). A state whose activation k-1 has not arrived must wait for it
    (:meth:`must_wait`); when that wait times out (:meth:`wait_timed_out`) the gait counts as lost
    and the SAFE_HOLD activation is used until an activation arrives again. The same happens when
    the activation in use is older than ``activation_timeout`` seconds of sim time against the state
    being answered. Outside lockstep (the simulator's real-time mode) the newest is used, never waited for.
    """

    def __init__(
        self, safe: Any, *, lockstep: bool = True, activation_timeout: float = ACTIVATION_TIMEOUT
    ) -> None:
        if not (math.isfinite(activation_timeout) and activation_timeout > 0.0):
            raise ValueError(
                f"activation_timeout = {activation_timeout!r}: out of range, valid range (0, inf) s"
            )
        self.safe = safe
        self.lockstep = lockstep
        self.activation_timeout = activation_timeout
        # (tick, stamp s, activation) of the newest activation stored and of the one before it
        self.newest: tuple[int, float, Any] | None = None
        self.previous: tuple[int, float, Any] | None = None
        self.newest_tick = -1  # newest tick that arrived (stored, or lost on the way)
        self.gait_lost = False
        self.safe_hold_ticks = 0  # states answered with SAFE_HOLD
        self.activation_timeouts = 0  # lockstep waits that timed out
        self._was_lost = False

    def receive(self, tick: int, stamp: float, activation: Any) -> bool:
        """An activation arrived; False if it is older than the newest (ignored). A second one of
        the same tick (a republish, e.g. /gait/pause's SAFE_HOLD) replaces the newest."""
        if tick < self.newest_tick:
            return False
        if tick > self.newest_tick:
            self.previous = self.newest
        self.newest = (tick, stamp, activation)
        self.newest_tick = tick
        self.gait_lost = False
        return True

    @property
    def has_activation(self) -> bool:
        """Whether any activation arrived (stored or lost on the way) since the start or a reset."""
        return self.newest_tick >= 0

    def arrived_lost(self, tick: int) -> None:
        """An activation lost on the way (an injected drop): its tick counts as arrived, so no state
        waits for it, but its content is gone."""
        self.newest_tick = max(self.newest_tick, tick)

    def must_wait(self, state_tick: int) -> bool:
        """Lockstep: the state of ``state_tick`` waits until the activation of tick >= k-1 arrives."""
        return self.lockstep and state_tick > 0 and self.newest_tick + 1 < state_tick and not self.gait_lost

    def lost_wait(self, state_tick: int) -> bool:
        """Lockstep, the gait lost: the state of ``state_tick`` waits (the short per-tick wait of a
        lost gait) for an activation of tick >= k-1, so a restarting gait finds the world little
        advanced; :meth:`must_wait` is the wait of a connected gait."""
        return self.lockstep and state_tick > 0 and self.newest_tick + 1 < state_tick and self.gait_lost

    @staticmethod
    def releases(tick: int, waiting_tick: int) -> bool:
        """Whether the arrival of tick ``tick`` ends the wait of the state of ``waiting_tick``."""
        return tick + 1 >= waiting_tick

    def wait_timed_out(self) -> None:
        self.activation_timeouts += 1
        self.gait_lost = True

    def reset(self) -> None:
        """Ticks went back (/sim/reset): forget the activations."""
        self.newest = self.previous = None
        self.newest_tick = -1

    def latest_for(self, state_tick: int) -> tuple[int, float, Any] | None:
        """The latest stored activation with tick <= k-1 (lockstep; the newest otherwise)."""
        newest, previous = self.newest, self.previous
        if not self.lockstep:
            return newest
        if newest is not None and newest[0] < state_tick:
            return newest
        if previous is not None and previous[0] < state_tick:
            return previous
        return None

    def select(self, state_tick: int, state_stamp: float, chosen: Any = False) -> tuple[Any, str | None]:
        """The activation to act on for a state (None: HOLD; ``safe``: the gait is lost) and an event
        to log (``"lost"`` when the gait is found lost, else None). ``chosen`` replaces the default
        choice: a delay line's (tick, stamp, activation), or None for HOLD."""
        entry = self.latest_for(state_tick) if chosen is False else chosen
        lost = self.gait_lost
        if not lost and state_tick > 0 and entry is not None:
            lost = state_stamp - entry[1] > self.activation_timeout
        if lost:
            event = None if self._was_lost else "lost"
            self._was_lost = True
            self.safe_hold_ticks += 1
            return self.safe, event
        self._was_lost = False
        return (None if entry is None else entry[2]), None


class FrozenStateWatch:
    """Stuck-sensor watchdog: a state repeated bit for bit for ``limit`` ticks while the module was
    commanded to move counts as frozen; it stays frozen until the state changes. Acting on a frozen
    force reading, an anchor would squeeze on up to its actuator's limit."""

    def __init__(self, limit: int) -> None:
        if limit < 0:
            raise ValueError(f"frozen_state_ticks = {limit!r}: out of range, valid range [0, inf)")
        self.limit = limit
        self.frozen = False
        self.detections = 0
        self._last: Any = None
        self._same = 0

    def check(self, signature: tuple[float, ...] | None, moving: bool) -> tuple[bool, str | None]:
        """(frozen now, event): event ``"frozen"`` when it starts, ``"resumed"`` when it ends."""
        if self.limit == 0 or signature is None:
            return False, None
        same = signature == self._last
        self._last = signature
        if self.frozen:
            if same:
                return True, None
            self.frozen = False
            self._same = 0
            return False, "resumed"
        self._same = self._same + 1 if same and moving else 0
        if self._same < self.limit:
            return False, None
        self.frozen = True
        self.detections += 1
        return True, "frozen"

    @property
    def repeated_ticks(self) -> int:
        return self._same
