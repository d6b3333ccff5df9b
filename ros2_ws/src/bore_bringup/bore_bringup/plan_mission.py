"""A mission along a bore plan (``inprocess --plan FILE [--true-pose]``): the set-up and its checks,
the head's sensing (the simulated IMU, the estimator's feed), the per-cycle steering, the tracking
check, the summary's fields and the figures.

Frames. The plan is given in the bore's start frame: the tunnel frame moved to the face the robot
starts at (the bit's tip at tick 0, on the tunnel's axis). The estimator starts from the surveyed
start pose (the tunnel the robot stands in is known) with no uncertainty and is then fed only what
the robot senses: the head's IMU (plant.yaml ``imu:``, seeded) and the screw encoders and pad forces
of the module states. ``--true-pose`` steers on the simulator's true pose instead, for the comparison.
The true pose (``BoreWorld.head_pose``) is read otherwise only for the IMU's own simulation and for
the measures below, never by the controllers.

Measures. The tracking error is the TRUE bore's: each cut section's centre (the swept bore, 0.5 mm
apart) against the plan point nearest to it, in that point's frame (lateral: y, left +; vertical:
z, up +). The mission stops with exit 6 when, at a cycle's end, a section cut in that cycle lies
further off than ``tracking_limit``. The estimate's error is the estimated tip against the true tip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from bore_control.plan import BorePlan

#: m: the default tracking limit of a planned mission (the issue's bound with the estimator)
DEFAULT_TRACKING_LIMIT = 0.010
#: the default cycle cap is this many times the cycles the plan's length needs at the full stroke
CYCLE_SLACK = 1.5
#: gait states (bore_control.gait.GaitState) whose time limits bound one cycle
_CYCLE_STATES = ("drilling", "elongating_bpm", "locking_fam", "contracting_bpm", "locking_bam")


#: m: how far ahead of the point the head turns about the estimated tip lies. 0: the bit in its bore
#: is the pivot. Measured: with the DPM's plate as the pivot (0.23 m behind the tip), a 2 deg change
#: of tilt swung the estimated tip by 3.5 to 4 mm while the true tip moved 0.5 to 1.4 mm (the FAM,
#: not the bit, gives way), so the estimate wandered 3 to 4 mm off the truth per cycle.
PIVOT_LEVER = 0.0


def plan_max_sim_time(gains: Any, cycles: int) -> float:
    """s: the longest ``cycles`` cycles can take before the gait itself stops them (ENGAGING's time
    limit and each cycle state's), so the loop's own limit never ends a mission the gait would go on
    with; a long plan needs many cycles."""
    g = gains.gait
    per_cycle = sum(getattr(g, f"{s}_time_limit") for s in _CYCLE_STATES)
    return g.engaging_time_limit + cycles * per_cycle + 1.0


def cycles_for_plan(plan_length: float, stroke: float, cap: int | None = None) -> int:
    """The gait's cycle count for a plan: ``cap`` if given, else CYCLE_SLACK times the cycles its length
    needs at ``stroke`` m per cycle (the mission ends at the plan's end before that)."""
    if cap is not None:
        return int(cap)
    return max(1, math.ceil(CYCLE_SLACK * plan_length / stroke) + 1)


@dataclass
class PlanSetup:
    """What ``--plan`` asks: the plan, its file, steering on the true pose or the estimate, the limit."""

    plan: BorePlan
    plan_file: str
    true_pose: bool = False
    tracking_limit: float = DEFAULT_TRACKING_LIMIT
    #: rad, the largest head tilt the steering asks (bore_control.plan_steering.DEFAULT_MAX_TILT)
    max_tilt: float = math.radians(3.0)


def setup_problems(setup: PlanSetup, robot: Any) -> list[str]:
    """Why the mission cannot follow this plan (exit 2): the plan against the robot's steering limits,
    independent screws, a positive tracking limit."""
    from bore_control.plan_steering import max_tilt_problems, plan_problems, robot_limits

    problems = max_tilt_problems(robot, setup.max_tilt)
    if not problems:
        problems = plan_problems(setup.plan, robot, robot_limits(robot, setup.max_tilt))
    for module in ("dpm", "bpm"):
        screws = robot.propulsion(module).screws
        if screws != "independent":
            problems.append(
                f"--plan needs independent screws: {module}.screws = {screws!r} (valid: independent; "
                "inprocess --screws independent)"
            )
    if not (math.isfinite(setup.tracking_limit) and setup.tracking_limit > 0):
        problems.append(f"tracking limit = {setup.tracking_limit!r} m: out of range, valid range (0, inf)")
    return problems


def plan_errors(plan: BorePlan, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point (N, 3; the bore's start frame): the nearest plan point's arc length s and the
    point's lateral (y, left +) and vertical (z, up +) offsets in that plan point's frame (m)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    samples = plan.sample(0.0005)
    s = np.empty(len(pts))
    for i, p in enumerate(pts):
        j = int(np.argmin(np.sum((samples.position - p) ** 2, axis=1)))
        s[i] = samples.s[j]
    near = plan.sample(s=s)
    offset = pts - near.position
    lateral = np.einsum("ij,ij->i", offset, near.frame[:, :, 1])
    vertical = np.einsum("ij,ij->i", offset, near.frame[:, :, 2])
    return s, lateral, vertical


@dataclass
class CycleRow:
    """The head at one cycle's end (LOCKING_FAM's entry): arc length, true and estimated tip (bore's
    start frame), the estimate's 1-sigma position error across the plan (lateral, vertical)."""

    cycle: int
    s: float
    true_tip: np.ndarray
    estimated_tip: np.ndarray
    sigma_lateral: float
    sigma_vertical: float
    tilt_deg: tuple[float, float]


@dataclass
class PlanMission:
    """The per-tick side of a planned mission in the in-process loop."""

    setup: PlanSetup
    world: Any
    gait: Any
    controllers: dict[str, Any]
    holding_force: float
    rows: list[CycleRow] = field(default_factory=list)
    stop_reason: str = ""
    end_reached: bool = False

    def __post_init__(self) -> None:
        from bore_control.estimator import DeadReckoning, EstimatorNoise, SensorFeed
        from bore_control.estimator_node import DEFAULT_ADVANCE_NOISE_DENSITY
        from bore_control.plan_steering import PlanFollower, robot_limits
        from bore_sim.imu import HeadImu, imu_noise, sample_every

        w = self.world
        params = w.plant.imu
        self.imu_every = sample_every(params, 1.0 / w.tick_dt)
        self.imu = HeadImu(params, self.imu_every * w.tick_dt, w.robot.gravity)
        _, frame, tip = w.head_pose()
        self.origin = tip.copy()  # the bore's start: the bit's tip at tick 0
        # The estimator assumes the IMU model the plant has (the default study; a mismatch is its own).
        estimator = DeadReckoning(
            EstimatorNoise(imu_noise(params), DEFAULT_ADVANCE_NOISE_DENSITY),
            position=np.zeros(3),
            frame=frame,
            pivot_lever=PIVOT_LEVER,
        )
        self.feed = SensorFeed(estimator, self.holding_force)
        self.follower = PlanFollower(w.robot, self.setup.plan, robot_limits(w.robot, self.setup.max_tilt))
        self.follower.set_stroke(self.gait.dpm_max - self.gait.dpm_min)
        self._state = -1
        self._checked_sections = 0
        self.max_error = (0.0, 0.0)  # m, s of the worst section checked so far
        self.end_tip = np.zeros(3)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The pose the controller steers on: the estimate's, or the true one with ``--true-pose``."""
        if self.setup.true_pose:
            _, frame, tip = self.world.head_pose()
            return tip - self.origin, frame
        est = self.feed.estimator
        return est.position, est.frame

    def sense(self, k: int, st: Any) -> None:
        """What the robot senses at tick k, in the simulator's order: the IMU, then the module states."""
        if k % self.imu_every == 0:
            position, frame, _ = self.world.head_pose()
            reading = self.imu.sample(position, frame)
            self.feed.imu(st.time, reading.gyro, reading.accel)
        self.feed.anchor("fam", st.fam.normal_force)
        self.feed.anchor("bam", st.bam.normal_force)
        self.feed.propulsion("dpm", st.dpm.position, (st.dpm.pitch, st.dpm.yaw))
        self.feed.propulsion("bpm", st.bpm.position)

    def on_activation(self, state: int, cycle: int) -> str:
        """After the gait's step: at a state's entry, the follower's decision applied. Returns a stop
        reason ("" to go on): the tracking limit passed in the cycle that ended."""
        if state == self._state:
            return ""
        self._state = state
        position, frame = self.pose()
        decision = self.follower.on_state(state, position, frame)
        if decision.dpm_tilt is not None:
            self.controllers["dpm"].set_tilt(*decision.dpm_tilt)
        if decision.bpm_tilt is not None:
            self.controllers["bpm"].set_tilt(*decision.bpm_tilt)
        from bore_control.plan_steering import LOCKING_FAM

        if state != LOCKING_FAM:
            return ""
        self._log_cycle(cycle)
        if decision.finish:
            self.end_reached = True
            self.gait.finish_after_cycle()
        return self._check_tracking()

    def finish(self) -> None:
        """At the mission's end, before the world closes: the true tip there (the bore's start frame)."""
        self.end_tip = self.world.head_pose()[2] - self.origin

    def _log_cycle(self, cycle: int) -> None:
        _, _, tip = self.world.head_pose()
        est = self.feed.estimator
        s, _, _ = plan_errors(self.setup.plan, tip - self.origin)
        frame = self.setup.plan.sample(s=s).frame[0]
        cov = est.covariance[3:6, 3:6]
        sig_y = math.sqrt(float(frame[:, 1] @ cov @ frame[:, 1]))
        sig_z = math.sqrt(float(frame[:, 2] @ cov @ frame[:, 2]))
        tilt = tuple(math.degrees(v) for v in self.follower.tilt)
        self.rows.append(
            CycleRow(cycle, float(s[0]), tip - self.origin, est.position.copy(), sig_y, sig_z, tilt)
        )

    def _check_tracking(self) -> str:
        cut = self.world.bore.cut()
        new = cut[self._checked_sections :]
        self._checked_sections = len(cut)
        if not len(new):
            return ""
        s, lateral, vertical = plan_errors(self.setup.plan, new - self.origin)
        error = np.hypot(lateral, vertical)
        i = int(np.argmax(error))
        if error[i] > self.max_error[0]:
            self.max_error = (float(error[i]), float(s[i]))
        limit = self.setup.tracking_limit
        if error[i] > limit:
            return (
                f"tracking error {error[i] * 1e3:.1f} mm exceeds the limit of {limit * 1e3:g} mm at "
                f"s = {s[i]:.2f} m"
            )
        return ""


def _mm(values: np.ndarray) -> tuple[float | None, float | None]:
    if not len(values):
        return None, None
    a = np.abs(values) * 1e3
    return round(float(a.max()), 4), round(float(np.sqrt(np.mean(a**2))), 4)


def tracking_summary(setup: PlanSetup, cut: np.ndarray, end_tip: np.ndarray) -> dict[str, Any]:
    """summary.json's ``plan`` (its file and length, how far it was bored), ``tracking_error_mm`` and
    ``final_position_error_mm`` from the true bore (``cut``: its sections' centres) and its end
    (``end_tip``), both in the bore's start frame (the graph's report and the in-process loop)."""
    plan = setup.plan
    s, lateral, vertical = plan_errors(plan, cut) if len(cut) else (np.zeros(0),) * 3
    lat_max, lat_rms = _mm(lateral)
    ver_max, ver_rms = _mm(vertical)
    end, _ = plan.end_pose()
    return {
        "plan": {
            "file": setup.plan_file,
            "length_m": round(plan.length, 6),
            "segments": len(plan.segments),
            "steered_on": "true pose" if setup.true_pose else "estimate",
            "tracking_limit_mm": setup.tracking_limit * 1e3,
            "max_tilt_limit_deg": round(math.degrees(setup.max_tilt), 6),
            "bored_s_m": round(float(s.max()), 4) if len(s) else 0.0,
        },
        "tracking_error_mm": {
            "lateral_max": lat_max,
            "lateral_rms": lat_rms,
            "vertical_max": ver_max,
            "vertical_rms": ver_rms,
        },
        "final_position_error_mm": round(float(np.linalg.norm(end_tip - end)) * 1e3, 4),
    }


def plan_summary(mission: PlanMission, bore_cut: np.ndarray) -> dict[str, Any]:
    """summary.json's ``plan``, ``tracking_error_mm``, ``estimate_error_mm``, ``final_position_error_mm``."""
    setup, plan = mission.setup, mission.setup.plan
    cut = np.asarray(bore_cut, dtype=float) - mission.origin
    # the true bore's end (its last cut section) against the plan's end, as the graph's report has it
    out = tracking_summary(setup, cut, cut[-1] if len(cut) else mission.end_tip)
    est = mission.feed.estimator
    true_tip = mission.end_tip
    error = est.position - true_tip
    # The estimate's error in the plan's frame at the true tip: along the plan, across it (lateral,
    # vertical), each against the estimate's own 1 sigma in that direction.
    s_end, _, _ = plan_errors(plan, true_tip)
    frame = plan.sample(s=s_end).frame[0]
    cov = est.covariance[3:6, 3:6]
    parts = {}
    for name, axis in (("along", frame[:, 0]), ("lateral", frame[:, 1]), ("vertical", frame[:, 2])):
        parts[name] = (float(error @ axis), math.sqrt(max(float(axis @ cov @ axis), 0.0)))
    within = all(abs(e) <= 2.0 * sig for e, sig in (parts["lateral"], parts["vertical"]))
    commands = mission.follower.commands
    out["plan"].update(
        {
            "end_reached": mission.end_reached,
            "cycles_steered": len(commands),
            "tilt_limited_cycles": sum(1 for c in commands if c.limited),
            "max_tilt_deg": round(
                max((math.degrees(math.hypot(c.pitch, c.yaw)) for c in commands), default=0.0), 4
            ),
        }
    )
    out["estimate_error_mm"] = {
        "position": round(float(np.linalg.norm(error)) * 1e3, 4),
        **{name: round(e * 1e3, 4) for name, (e, _) in parts.items()},
        **{f"sigma_{name}": round(sig * 1e3, 4) for name, (_, sig) in parts.items()},
        # across the plan, where the steering acts; the advance's own error (an anchor's slip that
        # the encoders cannot see) is along it
        "within_2_sigma": within,
    }
    return out


def start_pose(robot: Any, plant: Any, pad_force: float) -> tuple[np.ndarray, np.ndarray]:
    """The head's surveyed start: the bit's tip (the bore's start, tunnel frame) and the EHM's frame at
    tick 0 of a world of these parameters (the in-process loop reads its own world's)."""
    from bore_sim.world import BoreWorld

    world = BoreWorld(robot, plant, initial_pad_force=pad_force)
    try:
        _, frame, tip = world.head_pose()
    finally:
        world.close()
    return tip, frame


def plot_plan_mission(mission: PlanMission, bore_cut: np.ndarray, out: Path) -> list[Path]:
    """plan_bore.png (plan vs bore and the estimate, plan view and elevation, mm) and
    plan_errors.png (the bore's tracking error and the estimate's error against s)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan = mission.setup.plan
    ref = plan.sample(0.005).position * 1e3
    cut = (np.asarray(bore_cut, dtype=float) - mission.origin) * 1e3
    est = np.array([r.estimated_tip for r in mission.rows]).reshape(-1, 3) * 1e3
    on = "true pose" if mission.setup.true_pose else "estimate"
    title = f"{Path(mission.setup.plan_file).name}, steering on the {on}"
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, j, label in ((axes[0], 1, "y (mm, left +)"), (axes[1], 2, "z (mm, up +)")):
        ax.plot(ref[:, 0], ref[:, j], color="0.5", ls="--", label="plan")
        ax.plot(cut[:, 0], cut[:, j], color="tab:blue", label="bore (true, cut)")
        if len(est):
            ax.plot(est[:, 0], est[:, j], "o", ms=3, color="tab:orange", label="estimate (per cycle)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("plan view")
    axes[1].set_title("elevation")
    axes[1].set_xlabel("x (mm, from the bore's start)")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    paths = [out / "plan_bore.png"]
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)

    s, lateral, vertical = plan_errors(plan, cut / 1e3) if len(cut) else (np.zeros(0),) * 3
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot(s, lateral * 1e3, label="lateral (left +)")
    top.plot(s, vertical * 1e3, label="vertical (up +)")
    top.axhline(mission.setup.tracking_limit * 1e3, color="tab:red", lw=0.8, ls=":", label="limit")
    top.axhline(-mission.setup.tracking_limit * 1e3, color="tab:red", lw=0.8, ls=":")
    top.set_ylabel("bore - plan (mm)")
    top.set_title("tracking error of the true bore")
    top.legend(fontsize=8)
    if mission.rows:
        rs = np.array([r.s for r in mission.rows])
        err = np.array([np.linalg.norm(r.estimated_tip - r.true_tip) for r in mission.rows]) * 1e3
        sig = np.array([math.hypot(r.sigma_lateral, r.sigma_vertical) for r in mission.rows]) * 1e3
        bottom.plot(rs, err, "o-", ms=3, label="|estimate - true tip|")
        bottom.plot(rs, 2.0 * sig, color="0.4", ls="--", label="2 sigma (lateral, vertical)")
        bottom.legend(fontsize=8)
    bottom.set_ylabel("estimate error (mm)")
    bottom.set_xlabel("s along the plan (m)")
    bottom.set_title("the estimate's error (per cycle's end)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    paths.append(out / "plan_errors.png")
    fig.savefig(paths[1], dpi=120)
    plt.close(fig)
    return paths
