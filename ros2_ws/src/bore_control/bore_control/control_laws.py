"""Module control laws: anchor (force), propulsion (position) and drill (speed).

Each law turns the gait's activation for its module and the module's measured state into motor
speed commands (rad/s, limited to the motor's speed, robot.yaml ``transmission``) and joint
velocities (motor speed times the transmission ratio). Every number comes from the parameter
files (``load_robot_params()``, ``load_gains()``); the paper's gains act on errors in

* anchor: pad normal force, N;
* propulsion: elongation, **mm** (gains.yaml explains why);
* drill: drill speed, rad/s.

Pure Python, no rclpy: the control nodes call these once per tick and the tests call them
directly. ``update`` methods allocate nothing per call beyond floats; results are written into
lists the law owns (``motor_velocity``, ``joint_velocity``), which the caller copies.
"""

from __future__ import annotations

from bore_control.config import AnchorGains, Gains, PropulsionGains, RobotParams, pm_threshold
from bore_control.pid import PID

FORWARD = 1
HOLD = 0
BACKWARD = -1

_M_TO_MM = 1000.0


def _motor_pid(g: AnchorGains | PropulsionGains, max_motor_speed: float) -> PID:
    """The paper's PID of gain section ``g``, its output (a motor speed) limited to the motor's.

    Clamping anti-windup and a filtered derivative: the force and position loops alike.
    """
    return PID(
        g.kp,
        g.ki,
        g.kd,
        output_limits=(-max_motor_speed, max_motor_speed),
        derivative_filter_tau=g.derivative_filter_tau,
        antiwindup="clamping",
    )


def _check_activation(activation: int) -> int:
    if activation not in (FORWARD, HOLD, BACKWARD):
        raise ValueError(f"activation = {activation!r}: valid values are -1, 0, 1")
    return activation


class AnchorControl:
    """Force control of the two pads of an anchoring module (FAM or BAM), split into two modes.

    The anchor's body floats between its pads, so the two pad forces are not independent: at rest
    their difference is whatever lateral load the body carries, whatever the pads do. Two force
    PIDs, one per pad, would each chase the anchoring force against that load, one pad backing off
    and the other pressing on: the body walks sideways for as long as the load lasts. Instead:

    * common mode (activation 1): one PID, the paper's force gains, on the mean normal force to the
      anchoring force; its output drives both pads alike. While neither pad touches the wall the
      error is the whole anchoring force, so the pads drive out at the motor's speed limit;
    * differential mode (whenever force control is on): the body's centring, from the pad
      positions alone: a P loop (``gains.anchor.centring_gain``, 1/s) drives the travel difference
      ``q_right - q_left`` to zero, half on each pad with opposite signs. The lead screws are not
      back-drivable, so the travels move only by the commands: the loop is a pure integrator,
      exact with P alone, and no load can make it walk. It has priority over the common mode at
      the speed limit.

    ``gains.anchor.law: per_pad`` (or ``per_pad=True``) is the paper's controller instead, one force
    PID per pad (same gains), as in the paper's AM module simulation (two soils, the body on stiff
    connections), where equal travels would leave the softer pad short of the anchoring force.
    ``common_differential`` is the split above.

    Activation -1, ``gains.anchor.release``: ``paper``, the paper's "backwards motion": both pads
    drive inward at the motor's speed limit until their stroke minimum; ``retract_to``, a position
    loop per pad (``gains.anchor.retract_gain``, 1/s) to ``gains.anchor.retract_position``, clear of
    the wall. Activation 0: hold (zero velocity). The
    common integrator restarts (bumpless, from zero output) whenever force control is (re-)entered.
    Pads never drive beyond their stroke.
    """

    def __init__(
        self,
        robot: RobotParams,
        gains: Gains,
        module: str,
        anchoring_force: float | None = None,
        *,
        per_pad: bool | None = None,
    ) -> None:
        section = robot.anchor(module)  # raises ValueError on an unknown module
        self.per_pad = gains.anchor.law == "per_pad" if per_pad is None else per_pad
        self.release_to_position = gains.anchor.release == "retract_to"
        self.module = module
        self.ratio = robot.transmission.anchor_ratio
        self.max_motor_speed = robot.transmission.anchor_motor_max_speed
        self.stroke_min = section.stroke_min
        self.stroke_max = section.stroke_max
        g = gains.anchor
        self.retract_position = g.retract_position
        self.retract_gain = g.retract_gain
        self.centring_gain = g.centring_gain
        force = gains.gait.anchoring_force if anchoring_force is None else float(anchoring_force)
        if not force > 0.0 or force == float("inf"):
            raise ValueError(f"anchoring_force = {anchoring_force!r}: out of range, valid range (0, inf)")
        self.anchoring_force = force
        self.max_force = robot.transmission.anchor_max_force
        self.pid = _motor_pid(g, self.max_motor_speed)  # common mode
        self.pad_pids = [_motor_pid(g, self.max_motor_speed) for _ in range(2)]  # per_pad
        self.mode: int | None = None
        self.common_motor = 0.0  # rad/s, the common-mode command of the last step
        self.differential_motor = 0.0  # rad/s, added to the right pad, taken from the left
        self.motor_velocity = [0.0, 0.0]
        self.joint_velocity = [0.0, 0.0]

    def reset(self) -> None:
        self.mode = None
        self.common_motor = self.differential_motor = 0.0
        for i in range(2):
            self.motor_velocity[i] = 0.0
            self.joint_velocity[i] = 0.0

    def update(
        self, activation: int, pad_position: list[float], normal_force: list[float], dt: float
    ) -> list[float]:
        """One control step; returns (and stores) the two joint velocities (m/s, outward +)."""
        if activation != self.mode:
            _check_activation(activation)
            if activation == FORWARD:
                mean = 0.5 * (normal_force[0] + normal_force[1])
                self.pid.reset(measurement=mean, reference=self.anchoring_force)
                for i in range(2):
                    self.pad_pids[i].reset(measurement=normal_force[i], reference=self.anchoring_force)
            self.mode = activation
        vmax = self.max_motor_speed
        ratio = self.ratio
        common = differential = 0.0
        if activation == FORWARD and not self.per_pad:
            mean = 0.5 * (normal_force[0] + normal_force[1])
            differential = -0.5 * self.centring_gain * (pad_position[0] - pad_position[1]) / ratio
            differential = min(max(differential, -vmax), vmax)
            # The centring keeps its share at the speed limit: the common mode gets what is left.
            room = vmax - abs(differential)
            common = min(max(self.pid.update(self.anchoring_force, mean, dt), -room), room)
        for i in range(2):
            if activation == FORWARD and self.per_pad:
                motor = self.pad_pids[i].update(self.anchoring_force, normal_force[i], dt)
            elif activation == FORWARD:
                motor = common + differential if i == 0 else common - differential
            elif activation == BACKWARD and self.release_to_position:
                motor = self.retract_gain * (self.retract_position - pad_position[i]) / ratio
                motor = min(max(motor, -vmax), vmax)
            elif activation == BACKWARD:
                motor = -vmax  # the stroke check below stops it at stroke_min
            else:
                motor = 0.0
            pos = pad_position[i]
            if (motor > 0.0 and pos >= self.stroke_max) or (motor < 0.0 and pos <= self.stroke_min):
                motor = 0.0
            self.motor_velocity[i] = motor
            self.joint_velocity[i] = motor * ratio
        self.common_motor = common
        self.differential_motor = differential
        return self.joint_velocity


class PropulsionControl:
    """Position control of a propulsion module (DPM or BPM) on its elongation, error in mm.

    Activation 1: to the maximal elongation ``stroke_max - threshold``; -1: to the minimal
    ``stroke_min + threshold`` (``threshold``: :func:`bore_control.config.pm_threshold`); 0, or
    ``propulsion_enabled`` false: hold (zero velocity). ``speed_limit`` (m/s, the DPM's
    ``Activation.feed_rate`` while drilling) lowers the motor's speed limit for that step. The PID
    restarts whenever the target changes or motion resumes after a hold.
    """

    def __init__(self, robot: RobotParams, gains: Gains, module: str) -> None:
        section = robot.propulsion(module)  # raises ValueError on an unknown module
        self.module = module
        self.ratio = robot.transmission.propulsion_ratio
        self.max_motor_speed = robot.transmission.propulsion_motor_max_speed
        # The load-aware gait's stroke margin is the actuator's position limit (the material margin).
        threshold = pm_threshold(gains.gait)
        self.max_target = section.stroke_max - threshold
        self.min_target = section.stroke_min + threshold
        if self.min_target >= self.max_target:
            raise ValueError(
                f"gait.pm_safety_threshold (or load_aware_stroke_margin) = {threshold!r}: leaves no stroke "
                f"for {module} "
                f"(valid range [0, {(section.stroke_max - section.stroke_min) / 2:g}))"
            )
        self.pid = _motor_pid(gains.propulsion, self.max_motor_speed)
        self.mode: int | None = None
        self.motor_velocity = 0.0
        self.joint_velocity = 0.0

    def reset(self) -> None:
        self.mode = None
        self.motor_velocity = 0.0
        self.joint_velocity = 0.0

    def target(self, activation: int) -> float | None:
        """The elongation (m) activation ``activation`` drives to, None for hold."""
        if activation == FORWARD:
            return self.max_target
        if activation == BACKWARD:
            return self.min_target
        return None

    def update(
        self,
        activation: int,
        propulsion_enabled: bool,
        position: float,
        dt: float,
        speed_limit: float | None = None,
    ) -> float:
        """One control step; returns (and stores) the joint velocity (m/s, elongating +)."""
        mode = activation if propulsion_enabled else HOLD
        if mode != self.mode:
            _check_activation(activation)
            if mode != HOLD:
                self.pid.reset(measurement=position * _M_TO_MM)
            self.mode = mode
        if mode == HOLD:
            self.motor_velocity = 0.0
            self.joint_velocity = 0.0
            return 0.0
        vmax = self.max_motor_speed
        if speed_limit is not None:
            vmax = min(vmax, max(speed_limit, 0.0) / self.ratio)
        if self.pid.output_limits[1] != vmax:
            self.pid.set_output_limits(-vmax, vmax)
        target = self.max_target if mode == FORWARD else self.min_target
        motor = self.pid.update(target * _M_TO_MM, position * _M_TO_MM, dt)
        self.motor_velocity = motor
        self.joint_velocity = motor * self.ratio
        return self.joint_velocity


class DrillControl:
    """Speed control of the drill (EHM), error in rad/s.

    ``drill_on``: a PID on the drill speed to ``robot.drilling.drilling_speed``; off: to zero.
    The paper's "amplified by a first-order transfer function with a time constant of 0.2" is a
    first-order lag in series with the PID's output, on the motor command
    (``gains.drill.command_filter_tau``): the plant the PID sees is 1/(tau s + 1) (the velocity
    servo follows its command within a tick), so Kp = 1, Ki = 5 give tau s^2 + (1 + Kp) s + Ki =
    0.2 (s + 5)^2, a critically damped double pole at s = -5, and the PI zero cancels one of
    them: the speed follows a step of the reference as 1/(0.2 s + 1) (slow spin-up, no
    overshoot). Discretised by backward Euler, ``c += dt/(tau + dt) (u - c)``, stable for any
    ``dt``; tau = 0 gives the PID's output directly. The PID's reference filter
    (``gains.drill.reference_filter_tau``, 0 by default) can still be used on top.

    Anti-windup: the PID limits its output to the motor's speed and back-calculates its integral
    from that limited output; the filter's output is a convex combination of limited values, so
    it never leaves the limits either and needs no anti-windup of its own.
    """

    def __init__(self, robot: RobotParams, gains: Gains) -> None:
        self.ratio = robot.transmission.drill_ratio
        self.max_motor_speed = robot.transmission.drill_motor_max_speed
        self.drilling_speed = robot.drilling.drilling_speed
        g = gains.drill
        self.command_filter_tau = g.command_filter_tau
        self.pid = PID(
            g.kp,
            g.ki,
            g.kd,
            output_limits=(-self.max_motor_speed, self.max_motor_speed),
            reference_filter_tau=g.reference_filter_tau,
            antiwindup="back_calculation",
        )
        self._filter_dt = -1.0
        self._filter_gain = 1.0
        self.reference = 0.0  # the speed reference of the last step (rad/s)
        self.pid_output = 0.0  # the PID's (limited) motor command before the lag (rad/s)
        self.motor_velocity = 0.0  # the filtered motor command (rad/s)
        self.joint_velocity = 0.0
        self.reset()

    def parameters_changed(self) -> None:
        """The lag's time constant may have changed (live parameters): recompute its gain."""
        self._filter_dt = -1.0

    def reset(self, speed: float = 0.0) -> None:
        """Restart bumpless at drill speed ``speed`` (rad/s at the joint): command = that speed."""
        motor = min(max(float(speed) / self.ratio, -self.max_motor_speed), self.max_motor_speed)
        self.pid.reset(measurement=speed, reference=speed, output=motor)
        self.reference = float(speed)
        self.pid_output = motor
        self.motor_velocity = motor
        self.joint_velocity = motor * self.ratio

    def update(self, drill_on: bool, speed: float, dt: float) -> float:
        """One control step; returns (and stores) the drill joint velocity (rad/s)."""
        reference = self.drilling_speed if drill_on else 0.0
        motor = self.pid.update(reference, speed, dt)  # validates dt and the inputs
        if dt != self._filter_dt:
            self._filter_dt = dt
            self._filter_gain = dt / (self.command_filter_tau + dt)
        self.reference = reference
        self.pid_output = motor
        command = self.motor_velocity + self._filter_gain * (motor - self.motor_velocity)
        self.motor_velocity = command
        self.joint_velocity = command * self.ratio
        return self.joint_velocity
