"""Mission options (bringup's command line) and their validation against the parameter files."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from bore_description.params import MODULES

from bore_bringup.config_files import FILE_OPTIONS, option_overrides, option_problems
from bore_bringup.names import GAIT, controller_name

# --------------------------------------------------------------------------- mission configuration


@dataclass
class MissionConfig:
    """What a mission is run with. ``None`` = the parameter files' value."""

    cycles: int | None = None
    anchoring_force: float | None = None
    youngs_modulus: float | None = None
    friction: float | None = None
    feed_rate: float | None = None
    gait: str | None = None  # gains.yaml gait.mode: paper | load-aware
    engine: str | None = None  # plant.yaml world.engine: pybullet | mujoco
    clock_mode: str = "lockstep"
    control_rate: float | None = None
    physics_rate: float | None = None
    command_timeout: float | None = None
    faults: list[str] = field(default_factory=list)  # bore_common.faults strings
    fault_seed: int = 0
    restart: str | None = None  # never | on-failure; None: on-failure if a kill fault is given
    max_restarts: int = 3  # per node
    screws: str | None = None  # robot.yaml dpm/bpm.screws: coupled | independent (None: the file's)
    steer: tuple[float, float] | None = None  # --steer PITCH_DEG,YAW_DEG: open-loop head tilt (deg)
    plan: str | None = None  # --plan FILE: bore along a plan, steering on the estimate
    max_tilt: float | None = None  # --max-tilt DEG (None: bore_control.plan_steering.DEFAULT_MAX_TILT)
    extra_parameters: dict[str, dict[str, Any]] = field(default_factory=dict)  # node name -> params
    node_commands: dict[str, list[str]] = field(default_factory=dict)  # node name -> command (wrappers)

    def validate(self) -> list[str]:
        """Problems with the values (names the option, the value and the valid range)."""
        from bore_control.config import load_gains, load_robot_params
        from bore_sim.plant import load_plant_params

        problems = []
        try:
            robot, gains = load_robot_params(), load_gains()
            plant = load_plant_params(robot=robot)
        except ValueError as exc:  # ParameterError
            return [str(exc)]
        if self.clock_mode not in ("lockstep", "realtime"):
            problems.append(f"--clock-mode {self.clock_mode!r}: expected lockstep or realtime")
        # The options that set a file's entry have that entry's range (the nodes read the same one).
        problems += option_problems(gains, plant, **self.file_options())
        # The node-only options: the ranges of the simulator's parameters.
        checks = [
            ("--physics-rate", self.physics_rate, 1.0, 100000.0),
            ("--command-timeout", self.command_timeout, 0.001, 3600.0),
        ]
        for name, value, lo, hi in checks:
            if value is None:
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                problems.append(f"{name} {value!r}: out of range, valid range [{lo:g}, {hi:g}]")
        from bore_common.faults import parse_faults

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
        if self.screws not in (None, "coupled", "independent"):
            problems.append(f"--screws {self.screws!r}: expected coupled or independent")
        if not problems:
            problems += self._combination_problems(robot, gains)
        if not problems and self.steer is not None:
            problems += self.steer_setup()[3]
        if self.plan is not None and self.steer is not None:
            problems.append(
                "--plan and --steer exclude each other (the plan's steering sets the tilt every cycle)"
            )
        elif not problems and self.plan is not None:
            problems += self.plan_setup()[3]
        return problems

    def robot_overrides(self) -> dict[str, Any]:
        """The robot.yaml changes the options make (``--screws``: both PMs'; ``--plan``: independent)."""
        screws = self.screws if self.screws is not None or self.plan is None else "independent"
        return {"dpm__screws": screws, "bpm__screws": screws} if screws is not None else {}

    def plan_setup(self) -> tuple[Any, dict[str, Any], float, list[str]]:
        """``--plan`` on the run's files: (bore_bringup.plan_mission's ``PlanSetup`` or None, the gains
        changes it makes (the PMs' stroke ends moved in for the largest tilt the steering may ask, the
        cycles the plan needs, ``--cycles`` capping them), the DPM's drilling stroke in m, the problems:
        as the in-process loop refuses them)."""
        if self.plan is None:
            return None, {}, 0.0, []
        import math

        from bore_control.config import load_gains, load_robot_params, with_overrides
        from bore_control.plan import PlanError, load_plan
        from bore_control.plan_steering import DEFAULT_MAX_TILT, max_tilt_problems, robot_limits, worst_tilt
        from bore_control.steering import configure

        from bore_bringup.plan_mission import PlanSetup, cycles_for_plan, setup_problems

        try:
            plan = load_plan(self.plan)
        except PlanError as exc:
            return None, {}, 0.0, [str(exc)]
        tilt = DEFAULT_MAX_TILT if self.max_tilt is None else math.radians(self.max_tilt)
        setup = PlanSetup(plan, self.plan, max_tilt=tilt)
        # the run's robot file has them once written; before (validate), the options make them
        robot = with_overrides(load_robot_params(), **self.robot_overrides())
        problems = max_tilt_problems(robot, tilt) or setup_problems(setup, robot)
        if problems:
            return None, {}, 0.0, problems
        changes = option_overrides("gains", **self.file_options())
        gains = with_overrides(load_gains(), **changes) if changes else load_gains()
        pitch, yaw = worst_tilt(robot, robot_limits(robot, tilt).max_tilt)
        _, planned_gains, margin, problems = configure(robot, gains, math.degrees(pitch), math.degrees(yaw))
        if problems:
            return None, {}, margin, problems
        moved = {
            f"gait__{f.name}": getattr(planned_gains.gait, f.name)
            for f in dataclasses.fields(gains.gait)
            if getattr(planned_gains.gait, f.name) != getattr(gains.gait, f.name)
        }
        stroke = robot.dpm.stroke_max - robot.dpm.stroke_min - 2.0 * margin
        moved["gait__cycles"] = cycles_for_plan(plan.length, stroke, self.cycles)
        return setup, moved, stroke, []

    def steer_setup(self) -> tuple[Any, dict[str, Any], float, list[str]]:
        """``--steer`` on the run's files (the robot's screws and the gains with the options applied):
        (bore_control.steering's ``Steer`` or None, the gains changes it makes, the PMs' stroke margin
        in m, the problems: each rule with its values, as the in-process loop refuses them)."""
        if self.steer is None:
            return None, {}, 0.0, []
        from bore_control.config import load_gains, load_robot_params, with_overrides
        from bore_control.steering import configure

        changes = option_overrides("gains", **self.file_options())
        gains = with_overrides(load_gains(), **changes) if changes else load_gains()
        robot = load_robot_params()
        robot = with_overrides(robot, **self.robot_overrides()) if self.screws is not None else robot
        steer, steered_gains, margin, problems = configure(robot, gains, *self.steer)
        if problems:
            return None, {}, margin, problems
        moved = {
            f"gait__{f.name}": getattr(steered_gains.gait, f.name)
            for f in dataclasses.fields(gains.gait)
            if getattr(steered_gains.gait, f.name) != getattr(gains.gait, f.name)
        }
        return steer, moved, margin, []

    def steer_plant_overrides(self) -> dict[str, Any]:
        """A steered or planned run bores the swept bore (plant.yaml tunnel.model), as in-process."""
        return {"tunnel__model": "swept"} if self.steer is not None or self.plan is not None else {}

    def _combination_problems(self, robot: Any, gains: Any) -> list[str]:
        """The files' cross checks with the options applied (each option alone is in range)."""
        from bore_control.config import ParameterError, mission_problems, with_overrides

        changes = option_overrides("gains", **self.file_options())
        from bore_sim.dynamics.drilling import DrillingModel
        from bore_sim.plant import load_plant_params

        from bore_bringup.feasibility import drilling_problems

        # The soil's cutting law as the simulator's world builds it (the plant file's soil).
        drilling = DrillingModel.for_soil(robot, load_plant_params(robot=robot))
        try:
            gains = with_overrides(gains, **changes) if changes else gains
        except ParameterError as exc:
            return [f"with the options applied: {p}" for p in exc.problems]
        problems = mission_problems(robot, gains) or drilling_problems(robot, gains, drilling)
        return [f"with the options applied: {p}" for p in problems]

    def file_options(self) -> dict[str, Any]:
        """The options that set an entry of a parameter file (``config_files.FILE_OPTIONS``)."""
        return {name: getattr(self, name) for name in FILE_OPTIONS}

    def restart_policy(self) -> str:
        if self.restart is not None:
            return self.restart
        return "on-failure" if any(f.kind == "kill" for f in self.fault_list()) else "never"

    def fault_list(self) -> list[Any]:
        from bore_common.faults import parse_faults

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
            "gait": gains.gait.mode,
        }

    def feed_limits(self) -> dict[str, float]:
        """The load-aware feed's figures of this mission (for the summary's ``feed``)."""
        from bore_control.config import load_gains, load_robot_params, with_overrides
        from bore_control.gait import feed_limits

        changes = option_overrides("gains", feed_rate=self.feed_rate)
        gains = with_overrides(load_gains(), **changes) if changes else load_gains()
        return feed_limits(load_robot_params(), gains)
