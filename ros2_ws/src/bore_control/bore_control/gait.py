"""The centralized gait state machine (paper Sec. III, "gait synthesis"), as a pure core.

States (values = ``bore_msgs/Activation.STATE_*``) and the activation each issues, 1 forward /
engage, 0 hold, -1 backward / release (DPM, FAM, BPM, BAM; the five gait states are the paper's
table exactly)::

    IDLE             0  0  0  0   drill off   (waiting for start)
    ENGAGING         0  1  0  1   drill off   (both anchors to the anchoring force)
    DRILLING         1  1  0  1   drill on
    ELONGATING_BPM  -1 -1  1  1
    LOCKING_FAM      0  1  0  1
    CONTRACTING_BPM  0  1 -1 -1
    LOCKING_BAM      0  1  0  1
    DONE             0  1  0  1   drill off   (both anchors kept engaged)
    SAFE_HOLD        0  1  0  1   drill off   (entered on request or stale inputs, left on request)

Transitions: start: IDLE/DONE -> ENGAGING; ENGAGING -> DRILLING when both anchors are
*anchored*; DRILLING -> ELONGATING_BPM when the DPM reaches its drilling stroke (maximal
elongation, ``stroke_max - pm_safety_threshold``); ELONGATING_BPM -> LOCKING_FAM when the DPM is
at its minimal elongation (``stroke_min + pm_safety_threshold``) and the BPM at its maximal one or
back at the phase start's ``x_DPM + x_BPM`` (x_DPM = x_BPM; ``elongation: head_hold`` only);
LOCKING_FAM -> CONTRACTING_BPM when the FAM is anchored; CONTRACTING_BPM -> LOCKING_BAM when the
BPM is at its minimal elongation; LOCKING_BAM -> DRILLING (one cycle more) or DONE (after
``cycles``) when the BAM is anchored. "At" a target: within ``position_tolerance``. *Anchored*:
both pads of the anchor at or above ``anchoring_force - force_tolerance`` continuously for
``anchor_dwell`` seconds of sim time.

Time limits: every running state has one (``<state>_time_limit`` in gains.yaml, sim seconds). A
state whose exit condition stays false that long enters SAFE_HOLD with a reason that names the
state, the condition and the values it saw (:func:`is_time_limit_stop` recognises it). Every
SAFE_HOLD has a :class:`HoldCause`; a resume goes back to the held state with its time limit
running on from its first entry (a hold does not restart it). Stale inputs: the gait holds and
resumes by itself once they are fresh, within a bounded policy (``stale_resume_max`` holds per
``stale_resume_window``, ``stale_hold_limit`` per hold); beyond it, and on a time limit, the hold
is final (:data:`FINAL_HOLDS`: /gait/resume refuses, the runners stop with exit 6). Every hold and
resume is logged (``hold_log``) with its sim time and cause.

Switches (gains.yaml, :data:`bore_control.config.SWITCHES`; the paper's value first). With every
switch at the paper's value (profile ``paper``) this is the paper's state machine: its table, +-1
activations, "anchored" = both pads at the anchoring force (less ``force_tolerance``) with
``anchor_dwell`` 0, the DPM fed at ``mission_feed_rate``, the PMs on their own position loops.

* ``interlock``: ``none`` | ``anchorage``, applied to every step's output: never release the last
  engaged anchor: an anchor is released (-1) only while the other one is *engaged*; otherwise the
  anchor about to be released is commanded to engage (1) instead, and propulsion is disabled.
  Engaged, with hysteresis: an anchor becomes engaged when both its pads reach ``holding_force +
  engage_hysteresis`` and stays engaged while both stay at or above ``holding_force`` (so it never
  counts as engaged below the summary's "held"). ``propulsion_enabled`` is false until the anchor
  being released is *clear*, so no PM pushes or pulls a module whose pads still grip. Clear, with
  hysteresis: both pads below ``release_force - clear_hysteresis`` to become clear, it stays clear
  while both stay below ``release_force``;
* ``feed``: ``paper`` | ``load_aware``: ``feed_rate`` (the DPM's speed limit) in DRILLING is
  ``mission_feed_rate``, or ``mission_feed_rate * clip(drill_speed / drilling_speed, 0, 1) *
  feed_scale``, where ``feed_scale`` (<= 1) keeps the measured cutting moment within
  ``feed_torque_fraction`` of the drill's torque rating and the feed force within what the anchors
  take (``feed_force_limit``, lowered when a gripping anchor slips);
* ``elongation``: ``independent`` | ``head_hold``: in ELONGATING_BPM the DPM runs its position loop
  at the motor's speed limit, or at the speed at which it contracts as the BPM elongates (x_DPM +
  x_BPM held: the head stays at the face; the phase also ends when the sum is back);
* ``anchor_target``: ``constant`` | ``load_aware``: each anchor gets a force target
  (``GaitOutput.fam_force``/``bam_force``, sent in the Activation; the anchor controllers servo to
  it) of ``load_aware_margin x load / (2 mu)``, load = the largest of the measured feed force and
  the DPM and BPM actuator forces, within [``load_aware_force_min``, ``load_aware_force_max``];
  while drilling the FAM, which shares the feed force and is released next, holds half of it. mu
  starts at ``load_aware_friction`` and each slip of a gripping anchor lasting
  ``load_aware_slip_ticks`` multiplies it by ``load_aware_slip_fraction`` (not below
  ``load_aware_friction_min``). A target rises at once and falls with
  ``load_aware_force_fall_tau``. "Anchored" is then both pads >= the anchor's target - tolerance;
* ``stroke_end``: ``safety_threshold`` | ``actuator_margin``: the PMs stop ``pm_safety_threshold``
  or ``load_aware_stroke_margin`` (0.1 mm) short of their limits
  (:func:`bore_control.config.pm_threshold`);
* ``anchor_dwell``: 0 | 0.2 s (above).

Otherwise the feed rate is 0 (unused).

Pure Python, no rclpy. :meth:`GaitStateMachine.step` mutates and returns one :class:`GaitOutput`
(no allocation per tick); the caller copies what it needs.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from bore_common.gait_states import GaitState, HoldCause
from bore_description.params import MODULES

from bore_control.config import Gains, GaitParams, RobotParams, check_mission, pm_threshold

#: Marks the reason of a SAFE_HOLD the gait entered on a state's time limit (see is_time_limit_stop).
TIME_LIMIT_TAG = "time limit"


def is_time_limit_stop(state: int, reason: str) -> bool:
    """True if ``state``/``reason`` (e.g. of a GaitStatus) is a SAFE_HOLD the gait entered because a
    state's time limit ran out: the mission cannot go on by itself (unlike a pause requested for a
    node restart)."""
    return state == GaitState.SAFE_HOLD and f" {TIME_LIMIT_TAG} " in reason


#: Holds that end the mission: /gait/resume refuses them, bringup and the in-process loop stop (exit 6).
FINAL_HOLDS = frozenset({HoldCause.TIME_LIMIT, HoldCause.STALE_LIMIT})


def is_final_hold(state: int, cause: int) -> bool:
    """True if ``state``/``cause`` (e.g. of a GaitStatus) is a SAFE_HOLD the mission cannot leave."""
    return state == GaitState.SAFE_HOLD and cause in FINAL_HOLDS


def feed_limits(robot: RobotParams, gains: Gains) -> dict[str, float]:
    """The figures the load-aware feed works with (for the run summary): the nominal feed, the
    drilling speed it is scaled by, and the cutting-moment and feed-force limits."""
    g = gains.gait
    return {
        "mission_feed_rate": g.mission_feed_rate,
        "drilling_speed": robot.drilling.drilling_speed,
        "torque_limit": g.feed_torque_fraction * robot.transmission.drill_max_torque,
        "torque_fraction": g.feed_torque_fraction,
        "drill_max_torque": robot.transmission.drill_max_torque,
        "force_limit": g.feed_force_limit,
    }


#: (dpm, fam, bpm, bam, drill_on) per state. The five gait states are the paper's table.
ACTIVATION_TABLE: dict[GaitState, tuple[int, int, int, int, bool]] = {
    GaitState.IDLE: (0, 0, 0, 0, False),
    GaitState.ENGAGING: (0, 1, 0, 1, False),
    GaitState.DRILLING: (1, 1, 0, 1, True),
    GaitState.ELONGATING_BPM: (-1, -1, 1, 1, False),
    GaitState.LOCKING_FAM: (0, 1, 0, 1, False),
    GaitState.CONTRACTING_BPM: (0, 1, -1, -1, False),
    GaitState.LOCKING_BAM: (0, 1, 0, 1, False),
    GaitState.DONE: (0, 1, 0, 1, False),
    GaitState.SAFE_HOLD: (0, 1, 0, 1, False),
}

#: The states between start and DONE (the gait is "running"; stale inputs send it to SAFE_HOLD).
RUNNING_STATES = frozenset(
    {
        GaitState.ENGAGING,
        GaitState.DRILLING,
        GaitState.ELONGATING_BPM,
        GaitState.LOCKING_FAM,
        GaitState.CONTRACTING_BPM,
        GaitState.LOCKING_BAM,
    }
)


@dataclass(slots=True)
class GaitInputs:
    """The module states the gait needs (mutable: the node updates one instance in place)."""

    fam_force: list[float] = field(default_factory=lambda: [0.0, 0.0])  # N, both pads
    bam_force: list[float] = field(default_factory=lambda: [0.0, 0.0])  # N
    dpm_position: float = 0.0  # m, elongation
    bpm_position: float = 0.0  # m
    drill_speed: float = 0.0  # rad/s
    cutting_torque: float = 0.0  # N m, measured cutting moment on the bit (DrillState.cutting_torque)
    feed_force: float = 0.0  # N, measured axial force between bit and face (DrillState.feed_force)
    dpm_force: float = 0.0  # N, DPM actuator force (PropulsionState.actuator_force)
    bpm_force: float = 0.0  # N, BPM actuator force
    #: a pad of the anchor slips (AnchorState.slipping, either pad)
    fam_slipping: bool = False
    bam_slipping: bool = False
    #: sim time (s) each module's state was stamped with, in MODULES order; -inf = never received
    stamps: list[float] = field(default_factory=lambda: [-math.inf] * 5)


@dataclass(slots=True)
class GaitOutput:
    """The activation of one step."""

    state: GaitState = GaitState.IDLE
    cycle: int = 0
    dpm: int = 0
    fam: int = 0
    bpm: int = 0
    bam: int = 0
    drill_on: bool = False
    propulsion_enabled: bool = False
    #: DPM speed limit, m/s: in DRILLING the feed, in ELONGATING_BPM the contraction that keeps
    #: x_DPM + x_BPM at its value of the phase start (the head stays at the face); else 0 (unused)
    feed_rate: float = 0.0
    #: what limits the feed below mission_feed_rate x drill speed ratio in DRILLING ("" if nothing):
    #: "drill torque", "feed force" or "anchor slip"
    feed_limited_by: str = ""
    #: reason of the transition made in this step (or by a request since the last step), else ""
    transition: str = ""
    #: true if an interlock overrode the table in this step
    interlocked: bool = False
    #: N per pad, the anchoring force target of each anchor (load-aware gait); 0: the anchor
    #: controller's own anchoring_force (the paper's gait)
    fam_force: float = 0.0
    bam_force: float = 0.0


class GaitStateMachine:
    """The centralized gait state machine (see the module docstring for states and rules)."""

    def __init__(self, robot: RobotParams, gains: Gains, gait: GaitParams | None = None) -> None:
        g = gait if gait is not None else gains.gait
        # A configuration that can never complete is refused here too (every caller builds the core).
        check_mission(robot, gains if gait is None else dataclasses.replace(gains, gait=g), "gait")
        self.params = g
        self.anchored_force = g.anchoring_force - g.force_tolerance
        self.holding_force = g.holding_force
        self.release_force = g.release_force
        self.dwell = g.anchor_dwell
        self.cycles = g.cycles
        self.stale_timeout = g.stale_timeout
        self.feed_rate = g.mission_feed_rate
        # Load-aware feed: the limits are the control side's own (gains.yaml, the drill's torque
        # rating); the soil's parameters stay unknown here, its load is measured.
        self.torque_limit = g.feed_torque_fraction * robot.transmission.drill_max_torque
        self.force_limit = g.feed_force_limit
        self.feed_adapt_rate = g.feed_adapt_rate
        self.feed_scale_min = g.feed_scale_min
        self.slip_force_fraction = g.slip_feed_fraction
        self.head_hold_gain = g.head_hold_gain
        # The switches (gains.yaml; bore_control.config.SWITCHES): the paper's value or the improved one.
        self.feed_load_aware = g.feed == "load_aware"
        self.head_hold = g.elongation == "head_hold"
        self.interlock = g.interlock == "anchorage"
        self.feed_scale = 1.0  # what the load allows of the nominal feed, in [feed_scale_min, 1]
        self.learned_force_limit = math.inf  # N: feed force at which a gripping anchor slipped, x fraction
        self.feed_limited_by = ""
        self.min_feed_scale = 1.0  # the lowest feed_scale of the mission (for the status/summary)
        self._last_step: float | None = None
        self._entries = 0  # states entered so far (a new ELONGATING_BPM takes a new x_DPM + x_BPM)
        self._held_sum_entry = -1
        self._dpm_limit = 0.0
        self._pm_sum_start = 0.0  # x_DPM + x_BPM when ELONGATING_BPM was entered
        self._bpm_last = 0.0
        self.drilling_speed = robot.drilling.drilling_speed
        threshold = pm_threshold(g)
        self.dpm_max = robot.dpm.stroke_max - threshold
        self.dpm_min = robot.dpm.stroke_min + threshold
        self.bpm_max = robot.bpm.stroke_max - threshold
        self.bpm_min = robot.bpm.stroke_min + threshold
        self.tol = g.position_tolerance
        self.dpm_release_speed = (
            robot.transmission.propulsion_motor_max_speed * robot.transmission.propulsion_ratio
        )
        # Load-aware anchoring: the target follows the largest axial load in the chain (in the
        # single-anchor phases one anchor carries all of it), margin x load / (2 pads x mu).
        self.load_aware = g.anchor_target == "load_aware"
        self.friction = g.load_aware_friction  # the mu assumed, lowered when a gripping anchor slips
        floor = g.load_aware_force_min if self.load_aware else g.anchoring_force
        self.anchor_target = {"fam": floor, "bam": floor}
        self._slip_ticks = {"fam": 0, "bam": 0}  # consecutive ticks a gripping anchor has slipped
        self.engage_force = g.holding_force + g.engage_hysteresis
        self.clear_force = g.release_force - g.clear_hysteresis
        self.time_limits: dict[GaitState, float] = {
            GaitState.ENGAGING: g.engaging_time_limit,
            GaitState.DRILLING: g.drilling_time_limit,
            GaitState.ELONGATING_BPM: g.elongating_bpm_time_limit,
            GaitState.LOCKING_FAM: g.locking_fam_time_limit,
            GaitState.CONTRACTING_BPM: g.contracting_bpm_time_limit,
            GaitState.LOCKING_BAM: g.locking_bam_time_limit,
        }
        # Hysteresis memory of the engaged/clear tests, per anchor, updated on every step.
        self.engaged = {"fam": False, "bam": False}
        self.clear = {"fam": False, "bam": False}
        #: the reason of the last time-limit SAFE_HOLD ("" if none since the last start/resume)
        self.stop_reason = ""
        self.state = GaitState.IDLE
        self.cycle = 0
        self.resume_state = GaitState.IDLE
        self.entered_at: float | None = None  # sim time the current state was entered (None: at next step)
        self.now = 0.0
        self.reason = "initial"
        self._anchored_since: float | None = None
        self._pending = ""
        self.stale_module = ""
        self.stale_detail = ""
        #: why the gait is in SAFE_HOLD (HoldCause.NONE outside it)
        self.hold_cause = HoldCause.NONE
        self._hold_started = 0.0  # sim time the current hold began
        self._resumed_entered_at: float | None = None  # entered_at of the held state (its time limit runs on)
        self._stale_holds: list[float] = []  # sim times of the stale-input holds within stale_resume_window
        #: every hold and resume: (sim time s, "hold" | "resume", HoldCause, reason)
        self.hold_log: list[tuple[float, str, HoldCause, str]] = []
        self.output = GaitOutput()
        self.refresh_output()

    # ------------------------------------------------------------------ queries

    def anchor_engaged(self, forces: list[float], was_engaged: bool = False) -> bool:
        """Engaged (may carry the robot): both pads at or above ``holding_force + engage_hysteresis``,
        or at or above ``holding_force`` if ``was_engaged``."""
        limit = self.holding_force if was_engaged else self.engage_force
        return forces[0] >= limit and forces[1] >= limit

    def anchor_anchored(self, forces: list[float], anchor: str = "") -> bool:
        """Anchored (a lock state may end after the dwell): both pads >= the anchoring force target
        of ``anchor`` (the constant anchoring force in the paper's gait) - tolerance."""
        limit = self.anchored_threshold(anchor)
        return forces[0] >= limit and forces[1] >= limit

    def anchored_threshold(self, anchor: str) -> float:
        if self.load_aware and anchor:
            return self.anchor_target[anchor] - self.params.force_tolerance
        return self.anchored_force

    def load_aware_target(self, inputs: GaitInputs, share: float = 1.0) -> float:
        """The anchoring force (N per pad) that holds ``share`` of the measured axial load with the
        margin: ``margin x share x load / (2 mu)``, within [force_min, force_max]. The load is the
        largest of the feed force and the two propulsion actuator forces."""
        g = self.params
        load = max(inputs.feed_force, abs(inputs.dpm_force), abs(inputs.bpm_force), 0.0)
        raw = g.load_aware_margin * share * load / (2.0 * self.friction)
        return min(max(raw, g.load_aware_force_min), g.load_aware_force_max)

    def _update_targets(self, inputs: GaitInputs, dt: float) -> None:
        """Load-aware anchoring: learn mu from slips of a gripping anchor, then move the targets
        (up at once, down with ``load_aware_force_fall_tau``: a load that drops for a tick must not
        unload the pads that hold it)."""
        g = self.params
        row = ACTIVATION_TABLE[self.state]
        for name, slipping, act in (
            ("fam", inputs.fam_slipping, row[1]),
            ("bam", inputs.bam_slipping, row[3]),
        ):
            gripping = act > 0 and self.engaged[name] and self.state in RUNNING_STATES
            # A slip of a tick or two is the load moving over from the other anchor (the force loop
            # follows in ~0.1 s); one that lasts load_aware_slip_ticks says mu is lower than assumed.
            ticks = self._slip_ticks[name] + 1 if gripping and slipping else 0
            if ticks == g.load_aware_slip_ticks:
                self.friction = max(self.friction * g.load_aware_slip_fraction, g.load_aware_friction_min)
            self._slip_ticks[name] = ticks
        full = self.load_aware_target(inputs)
        # While drilling the FAM shares the feed force with the BAM and is released next: it holds
        # half. The BAM carries the load alone next, so it is at its full target before the FAM
        # lets go (the force loop needs ~0.1 s, the load moves over within a few ticks).
        shared = self.state in (GaitState.ENGAGING, GaitState.DRILLING)
        tau = g.load_aware_force_fall_tau
        for name in ("fam", "bam"):
            target = self.load_aware_target(inputs, 0.5) if shared and name == "fam" else full
            current = self.anchor_target[name]
            if target >= current or tau <= 0.0:
                self.anchor_target[name] = target
            else:
                self.anchor_target[name] = current + (target - current) * dt / (tau + dt)

    def anchor_clear(self, forces: list[float], was_clear: bool = False) -> bool:
        """Clear of the wall: both pads below ``release_force - clear_hysteresis``, or below
        ``release_force`` if ``was_clear``."""
        limit = self.release_force if was_clear else self.clear_force
        return forces[0] < limit and forces[1] < limit

    def _latch(self, inputs: GaitInputs) -> None:
        for name, forces in (("fam", inputs.fam_force), ("bam", inputs.bam_force)):
            self.engaged[name] = self.anchor_engaged(forces, self.engaged[name])
            self.clear[name] = self.anchor_clear(forces, self.clear[name])

    @property
    def running(self) -> bool:
        return self.state in RUNNING_STATES

    def time_in_state(self) -> float:
        return 0.0 if self.entered_at is None else max(self.now - self.entered_at, 0.0)

    # ------------------------------------------------------------------ requests

    def _enter(self, state: GaitState, reason: str) -> None:
        self._entries += 1
        self.state = state
        self.reason = reason
        self.entered_at = None
        self._anchored_since = None
        self._pending = reason

    def start(self) -> tuple[bool, str]:
        """Start a mission (from IDLE or DONE): ENGAGING, cycle count reset."""
        if self.state in (GaitState.IDLE, GaitState.DONE):
            self.cycle = 0
            self.cycles = self.params.cycles  # a finish_after_cycle of the last mission ends with it
            self.stop_reason = ""
            self._stale_holds.clear()
            self._resumed_entered_at = None
            self.feed_scale = self.min_feed_scale = 1.0
            self.learned_force_limit = math.inf
            self.feed_limited_by = ""
            self.friction = self.params.load_aware_friction
            if self.load_aware:
                self.anchor_target["fam"] = self.anchor_target["bam"] = self.params.load_aware_force_min
            self._enter(GaitState.ENGAGING, "start requested")
            return True, "started: ENGAGING"
        if self.state == GaitState.SAFE_HOLD:
            return False, "in SAFE_HOLD: call resume"
        return False, f"already running ({self.state.name})"

    def pause(
        self, reason: str = "pause requested", cause: HoldCause = HoldCause.REQUESTED
    ) -> tuple[bool, str]:
        """Enter SAFE_HOLD for ``cause``; resume returns to the current state, whose time limit runs
        on from its entry (a hold does not restart it)."""
        if self.state == GaitState.SAFE_HOLD:
            if cause in FINAL_HOLDS and self.hold_cause not in FINAL_HOLDS:
                self._hold(cause, reason)  # a hold turns final (e.g. a stale hold beyond the policy)
            return True, "already in SAFE_HOLD"
        self.resume_state = self.state
        self._resumed_entered_at = self.entered_at if self.state in RUNNING_STATES else None
        self._enter(GaitState.SAFE_HOLD, reason)
        self._hold(cause, reason)
        return True, f"SAFE_HOLD (resume returns to {self.resume_state.name})"

    def finish_after_cycle(self) -> None:
        """End the mission at the end of the cycle under way: DONE when the BAM anchors (a plan's end
        is reached), as if ``cycles`` were this one; the cycle itself runs on unchanged."""
        self.cycles = min(self.cycles, self.cycle + 1)

    def _hold(self, cause: HoldCause, reason: str) -> None:
        self.hold_cause = cause
        self.reason = self._pending = reason
        self._hold_started = self.now
        self.hold_log.append((self.now, "hold", cause, reason))

    def restore(self, state: GaitState, cycle: int) -> None:
        """Start as a restarted gait: in SAFE_HOLD with ``cycle`` cycles done, resume returns to
        ``state`` (a running state), so the mission goes on where the previous gait stopped."""
        if state not in RUNNING_STATES:
            raise ValueError(f"resume state {state.name}: not a running state")
        if not 0 <= cycle < self.cycles:
            raise ValueError(f"resume cycle {cycle}: out of range [0, {self.cycles - 1}]")
        self.cycle = cycle
        self.resume_state = state
        self._resumed_entered_at = None
        reason = f"restarted: resume returns to {state.name} (cycle {cycle})"
        self._enter(GaitState.SAFE_HOLD, reason)
        self._hold(HoldCause.RESTARTED, reason)

    def resume(self, reason: str = "resume requested") -> tuple[bool, str]:
        """Leave SAFE_HOLD for the state it was entered from (refused while inputs are stale, and for
        a final hold: a time limit or stale inputs beyond the resume policy end the mission). The
        state's time limit runs on from its first entry."""
        if self.state != GaitState.SAFE_HOLD:
            return False, f"not in SAFE_HOLD ({self.state.name})"
        if self.hold_cause in FINAL_HOLDS:
            return False, f"final hold ({self.hold_cause.name}): {self.reason}"
        if self.stale_module:
            return False, f"inputs stale: /{self.stale_module}/state ({self.stale_detail})"
        cause = self.hold_cause
        self.stop_reason = ""
        self._enter(self.resume_state, reason)
        self.entered_at = self._resumed_entered_at
        self._resumed_entered_at = None
        self.hold_cause = HoldCause.NONE
        self.hold_log.append((self.now, "resume", cause, reason))
        return True, f"resumed: {self.state.name}"

    def _stale_policy(self, now: float) -> None:
        """The gait's own answer to stale inputs: a running gait holds (HoldCause.STALE_INPUT) and
        resumes by itself once they are fresh, at most ``stale_resume_max`` times within
        ``stale_resume_window`` s and for at most ``stale_hold_limit`` s per hold; beyond either the
        hold turns final (STALE_LIMIT)."""
        g = self.params
        state = self.state
        if self.stale_module and state in RUNNING_STATES:
            window = now - g.stale_resume_window
            self._stale_holds = [t for t in self._stale_holds if t > window]
            self._stale_holds.append(now)
            reason = f"stale input: /{self.stale_module}/state"
            if len(self._stale_holds) > g.stale_resume_max:
                self.stop_reason = (
                    f"{reason}: {len(self._stale_holds)} stale holds within {g.stale_resume_window:g} s "
                    f"(gait.stale_resume_max = {g.stale_resume_max})"
                )
                self.pause(self.stop_reason, HoldCause.STALE_LIMIT)
            else:
                self.pause(reason, HoldCause.STALE_INPUT)
        elif state == GaitState.SAFE_HOLD and self.hold_cause == HoldCause.STALE_INPUT:
            if self.stale_module and now - self._hold_started > g.stale_hold_limit + 1e-9:
                self.stop_reason = (
                    f"stale input: /{self.stale_module}/state stayed stale for more than "
                    f"{g.stale_hold_limit:g} s (gait.stale_hold_limit)"
                )
                self._hold(HoldCause.STALE_LIMIT, self.stop_reason)
            elif not self.stale_module:
                self.resume("inputs fresh again")

    # ------------------------------------------------------------------ step

    def _stale(self, inputs: GaitInputs, now: float) -> str:
        limit = now - self.stale_timeout
        stamps = inputs.stamps
        for i in range(5):
            if stamps[i] < limit:
                self.stale_detail = f"last state at {stamps[i]:.2f} s, now {now:.2f} s of sim time"
                return MODULES[i]
        return ""

    def _dwell(self, anchored: bool, now: float) -> bool:
        if not anchored:
            self._anchored_since = None
            return False
        if self._anchored_since is None:
            self._anchored_since = now
        return now - self._anchored_since >= self.dwell - 1e-9

    def step(self, inputs: GaitInputs, now: float) -> GaitOutput:
        """Advance on the module states ``inputs`` at sim time ``now`` (s); returns the activation."""
        self.now = now
        dt = 0.0 if self._last_step is None else max(now - self._last_step, 0.0)
        self._last_step = now
        if self.entered_at is None:
            self.entered_at = now
        self.stale_module = self._stale(inputs, now)
        self._latch(inputs)
        if self.load_aware:
            self._update_targets(inputs, dt)
        state = self.state
        if (self.stale_module and state in RUNNING_STATES) or (
            state == GaitState.SAFE_HOLD and self.hold_cause == HoldCause.STALE_INPUT
        ):
            self._stale_policy(now)
        elif state in RUNNING_STATES and now - self.entered_at > self.time_limits[state] + 1e-9:
            self.stop_reason = self._time_limit_reason(state, inputs)
            self.pause(self.stop_reason, HoldCause.TIME_LIMIT)
        elif state == GaitState.ENGAGING:
            fam, bam = inputs.fam_force, inputs.bam_force
            both = self.anchor_anchored(fam, "fam") and self.anchor_anchored(bam, "bam")
            if self._dwell(both, now):
                self._enter(GaitState.DRILLING, "both anchors anchored")
        elif state == GaitState.DRILLING:
            if inputs.dpm_position >= self.dpm_max - self.tol:
                self._enter(GaitState.ELONGATING_BPM, "DPM at drilling stroke")
        elif state == GaitState.ELONGATING_BPM:
            # x_DPM = x_BPM: the BPM elongates by what the DPM contracts. Where the BPM started below
            # its minimal elongation (the first cycle starts at stroke_min) it stops when the sum is
            # back at its phase-start value, short of its maximum; further would push the head on.
            held = self.head_hold and self._held_sum_entry == self._entries
            sum_back = held and inputs.dpm_position + inputs.bpm_position >= self._pm_sum_start - self.tol
            if inputs.dpm_position <= self.dpm_min + self.tol and (
                inputs.bpm_position >= self.bpm_max - self.tol or sum_back
            ):
                self._enter(GaitState.LOCKING_FAM, "BPM elongated, DPM contracted")
        elif state == GaitState.LOCKING_FAM:
            if self._dwell(self.anchor_anchored(inputs.fam_force, "fam"), now):
                self._enter(GaitState.CONTRACTING_BPM, "FAM anchored")
        elif state == GaitState.CONTRACTING_BPM:
            if inputs.bpm_position <= self.bpm_min + self.tol:
                self._enter(GaitState.LOCKING_BAM, "BPM contracted")
        elif state == GaitState.LOCKING_BAM:
            if self._dwell(self.anchor_anchored(inputs.bam_force, "bam"), now):
                self.cycle += 1
                if self.cycle >= self.cycles:
                    self._enter(GaitState.DONE, f"BAM anchored, {self.cycle} cycles done")
                else:
                    self._enter(GaitState.DRILLING, f"BAM anchored, cycle {self.cycle} done")
        if self.entered_at is None:
            self.entered_at = now
        if self.state == GaitState.DRILLING and self.feed_load_aware:
            self._adapt_feed(inputs, dt)
        if self.head_hold:
            self._hold_pm_sum(inputs, dt)
        self.refresh_output(inputs)
        return self.output

    def _adapt_feed(self, inputs: GaitInputs, dt: float) -> None:
        """Load-aware feed: scale the feed so the measured cutting moment stays within
        ``feed_torque_fraction`` of the drill's torque rating and the feed force within what the
        anchors take (``feed_force_limit``, lowered to ``slip_feed_fraction`` of the feed force at
        which a gripping anchor was seen to slip). The cutting load grows with the feed per
        revolution, so the scale follows ``d ln(scale)/dt = -feed_adapt_rate ln(load / limit)``
        (a first-order approach to the limit), never above 1 and never below ``feed_scale_min``."""
        force = max(inputs.feed_force, 0.0)
        if (inputs.fam_slipping or inputs.bam_slipping) and force > 0.0:
            self.learned_force_limit = min(self.learned_force_limit, self.slip_force_fraction * force)
        torque_ratio = abs(inputs.cutting_torque) / self.torque_limit
        force_limit = min(self.force_limit, self.learned_force_limit)
        force_ratio = force / force_limit
        ratio = max(torque_ratio, force_ratio)
        if ratio > 1.0 or self.feed_scale < 1.0:
            # Floor on the ratio: an unloaded bit (ratio 0) lets the scale recover at a bounded rate.
            step = -self.feed_adapt_rate * dt * math.log(max(ratio, 0.5))
            self.feed_scale = min(max(self.feed_scale * math.exp(step), self.feed_scale_min), 1.0)
            self.min_feed_scale = min(self.min_feed_scale, self.feed_scale)
        if self.feed_scale < 1.0:
            if torque_ratio >= force_ratio:
                self.feed_limited_by = "drill torque"
            else:
                self.feed_limited_by = "anchor slip" if force_limit < self.force_limit else "feed force"

    def _hold_pm_sum(self, inputs: GaitInputs, dt: float) -> None:
        """x_DPM = x_BPM of the paper's gait: while the BPM elongates the DPM contracts by as much,
        so x_DPM + x_BPM keeps its value of the phase start and the head stays at the face. The
        gait gives the DPM a speed limit: the BPM's measured speed plus ``head_hold_gain`` times
        the excess of the sum (feedback on what the one-tick delay and the loads leave)."""
        bpm = inputs.bpm_position
        if self.state != GaitState.ELONGATING_BPM:
            self._bpm_last = bpm
            return
        if self._held_sum_entry != self._entries:
            self._held_sum_entry = self._entries
            self._pm_sum_start = inputs.dpm_position + bpm
            self._bpm_last = bpm
        speed = (bpm - self._bpm_last) / dt if dt > 0.0 else 0.0
        self._bpm_last = bpm
        excess = inputs.dpm_position + bpm - self._pm_sum_start
        self._dpm_limit = max(speed + self.head_hold_gain * excess, 0.0)
        if (
            self._dpm_limit == 0.0
            and bpm >= self.bpm_max - self.tol
            and inputs.dpm_position > self.dpm_min + self.tol
        ):
            # The BPM is at its end and the sum is back, but the DPM is not: the phase began with more
            # DPM stroke left than BPM room (a phase resumed after a restart). The sum can no longer be
            # held; the DPM finishes at its own speed, drawing the bit back from the face by the rest.
            self._dpm_limit = self.dpm_release_speed

    def _time_limit_reason(self, state: GaitState, inputs: GaitInputs) -> str:
        """What stayed false in ``state`` for its whole time limit, with the values seen last."""
        limit = f"within the {TIME_LIMIT_TAG} of {self.time_limits[state]:g} s"
        fam, bam = inputs.fam_force, inputs.bam_force
        dwell = f" for {self.dwell:g} s" if self.dwell > 0.0 else ""
        anchored = f">= {self.anchored_force:g} N{dwell}"
        if self.load_aware:
            anchored = (
                f">= the load-aware target less {self.params.force_tolerance:g} N (FAM "
                f"{self.anchored_threshold('fam'):.1f} N, BAM {self.anchored_threshold('bam'):.1f} N)"
                f"{dwell}"
            )
        mm = 1e3
        if state == GaitState.ENGAGING:
            what = (
                f"FAM and BAM pads not all {anchored} {limit} "
                f"(FAM {fam[0]:.1f}/{fam[1]:.1f} N, BAM {bam[0]:.1f}/{bam[1]:.1f} N)"
            )
        elif state == GaitState.DRILLING:
            what = (
                f"DPM not at its drilling stroke {self.dpm_max * mm:g} mm {limit} "
                f"(at {inputs.dpm_position * mm:.2f} mm, drill {inputs.drill_speed:.2f} rad/s)"
            )
        elif state == GaitState.LOCKING_FAM:
            what = f"FAM pads not both {anchored} {limit} (held {fam[0]:.1f}/{fam[1]:.1f} N)"
        elif state == GaitState.LOCKING_BAM:
            what = f"BAM pads not both {anchored} {limit} (held {bam[0]:.1f}/{bam[1]:.1f} N)"
        else:
            if state == GaitState.ELONGATING_BPM:
                what = (
                    f"BPM not at {self.bpm_max * mm:g} mm and DPM not at {self.dpm_min * mm:g} mm {limit} "
                    f"(BPM {inputs.bpm_position * mm:.2f} mm, DPM {inputs.dpm_position * mm:.2f} mm)"
                )
                released, held, rf, hf = "FAM", "BAM", fam, bam
            else:
                what = f"BPM not at {self.bpm_min * mm:g} mm {limit} (BPM {inputs.bpm_position * mm:.2f} mm)"
                released, held, rf, hf = "BAM", "FAM", bam, fam
            # Why the PMs did not move, if the interlock held them.
            if not self.engaged[held.lower()]:
                what += (
                    f"; propulsion held by the interlock: {held} not engaged "
                    f"({hf[0]:.1f}/{hf[1]:.1f} N, needs >= {self.engage_force:g} N)"
                )
            elif not self.clear[released.lower()]:
                what += (
                    f"; propulsion held by the interlock: {released} not clear "
                    f"({rf[0]:.1f}/{rf[1]:.1f} N, needs < {self.clear_force:g} N)"
                )
        return f"{state.name}: {what}"

    def refresh_output(self, inputs: GaitInputs | None = None) -> GaitOutput:
        """Recompute the output for the current state (after a request, without stepping)."""
        out = self.output
        state = self.state
        dpm, fam, bpm, bam, drill_on = ACTIVATION_TABLE[state]
        propulsion = state in (GaitState.DRILLING, GaitState.LOCKING_FAM, GaitState.LOCKING_BAM)
        interlocked = False
        if inputs is None:
            # Before any step: nothing is released, nothing moves.
            fam = max(fam, 0)
            bam = max(bam, 0)
            propulsion = False
        elif (fam < 0 or bam < 0) and not self.interlock:
            # The paper's table as it is: the PMs move while the anchor is released.
            propulsion = True
        elif fam < 0 or bam < 0:
            other_engaged = self.engaged["bam"] if fam < 0 else self.engaged["fam"]
            if not other_engaged or (fam < 0 and bam < 0):
                # Never release the last engaged anchor: engage the one that was to be released.
                interlocked = True
                propulsion = False
                if fam < 0:
                    fam = 1
                if bam < 0:
                    bam = 1
            else:
                propulsion = self.clear["fam"] if fam < 0 else self.clear["bam"]
                interlocked = not propulsion
        out.state = state
        out.cycle = self.cycle
        out.dpm = dpm
        out.fam = fam
        out.bpm = bpm
        out.bam = bam
        out.drill_on = drill_on
        out.propulsion_enabled = propulsion
        if state == GaitState.DRILLING and inputs is not None and not self.feed_load_aware:
            out.feed_rate = self.feed_rate
            out.feed_limited_by = ""
        elif state == GaitState.DRILLING and inputs is not None:
            ratio = inputs.drill_speed / self.drilling_speed
            out.feed_rate = self.feed_rate * min(max(ratio, 0.0), 1.0) * self.feed_scale
            out.feed_limited_by = self.feed_limited_by if self.feed_scale < 1.0 else ""
        elif state == GaitState.ELONGATING_BPM and inputs is not None:
            # Independent PMs: the DPM's own position PID at the motor's speed limit.
            out.feed_rate = self._dpm_limit if self.head_hold else self.dpm_release_speed
            out.feed_limited_by = ""
        else:
            out.feed_rate = 0.0
            out.feed_limited_by = ""
        out.transition = self._pending
        out.interlocked = interlocked
        if self.load_aware and state != GaitState.IDLE:
            out.fam_force = self.anchor_target["fam"]
            out.bam_force = self.anchor_target["bam"]
        else:
            out.fam_force = out.bam_force = 0.0
        self._pending = ""
        return out
