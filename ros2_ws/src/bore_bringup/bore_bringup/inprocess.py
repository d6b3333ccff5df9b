"""The mission in one process with no middleware: BoreWorld + control laws + GaitStateMachine.

The same core code the nodes call, in the same order as the lockstep protocol of DESIGN.md, so
the outcome equals the graph's (a test compares the summaries):

tick k: the world's states of tick k (what the simulator publishes) -> the gait steps once on
them (activation k) -> each controller computes its command from its state of tick k and the
activation of tick k-1 (HOLD at k = 0) -> the commands pass the simulator's command check ->
the world steps. The gait is started before tick 0, as bringup does.

Each controller below mirrors the ``compute`` of its node in ``bore_control.*_node`` line for line
(what the node does between message and control law); everything else is the shared core.

``python -m bore_bringup.inprocess --out DIR`` runs it and writes ``summary.json`` (and the
figures with ``--plots``), for the benchmark.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bore_common.stamps import rounded_seconds
from bore_sim.mission.record import MissionRecord, RecordBuilder

if TYPE_CHECKING:
    from bore_control.config import Gains, RobotParams
    from bore_sim.plant import PlantParams


EXIT_DONE, EXIT_NOT_DONE, EXIT_BAD_PARAMETERS, EXIT_STOPPED, EXIT_ANCHORAGE = 0, 1, 2, 6, 7

#: sim s: the loop's bound for the default 3 cycles (the mission takes about 300 s at the mission feed,
#: about 1400 s at the paper's 0.05 mm/s), and per cycle beyond: a longer mission gets the same time per
#: cycle, so a 30-cycle run is not cut at the 3-cycle bound; past it the run ends with the named stop
#: ``max_sim_time ... reached`` (exit 1).
DEFAULT_MAX_SIM_TIME = 2000.0
MAX_SIM_TIME_PER_CYCLE = DEFAULT_MAX_SIM_TIME / 3.0


def max_sim_time_for(cycles: int) -> float:
    """The in-process loop's sim-time bound (s) for a mission of ``cycles`` cycles: 2000 s up to the default
    3 cycles, :data:`MAX_SIM_TIME_PER_CYCLE` per cycle beyond."""
    return max(DEFAULT_MAX_SIM_TIME, MAX_SIM_TIME_PER_CYCLE * int(cycles))


@dataclass
class InProcessResult:
    record: MissionRecord
    wall_time_s: float
    ticks: int
    reached_done: bool
    #: why the mission ended short of DONE ("" when DONE): a time-limit SAFE_HOLD or max_sim_time
    stopped_reason: str = ""
    #: true when the gait stopped the mission (a state's time limit ran out: SAFE_HOLD)
    stopped: bool = False
    #: commands lost to an injected drop, and those replaced by the module's last command
    dropped_commands: int = 0
    repeated_commands: int = 0
    #: the (robot, gains) the mission ran with, overrides applied
    parameters: tuple[Any, Any] | None = None
    #: with ``attitude=True``: module -> pitch (rad) per recorded tick (BoreWorld.module_pitch)
    pitch: dict[str, list[float]] | None = None
    #: true when the mission stopped at its ``wall_deadline`` (a sweep's ``--point-timeout``)
    wall_deadline_reached: bool = False
    #: every SAFE_HOLD and resume of the gait (:func:`hold_events`), the summary's ``holds``
    holds: list[dict[str, Any]] | None = None
    #: the bored axis the robot cut (m, tunnel frame; the swept bore's sections from the start's face)
    bore_path: Any = None
    #: a steered run's set-up (``bore_sim.mission.steer.SteeredRun``), None otherwise
    steered: Any = None
    #: wall seconds of the loop's parts over the mission (world, gait, controllers, record)
    section_wall_s: dict[str, float] | None = None
    #: CPU seconds of this process over the loop (what the wall time would be on an idle core)
    cpu_time_s: float = 0.0
    #: a planned mission's per-tick side (``bore_bringup.plan_mission.PlanMission``), None otherwise
    planned: Any = None


def hold_events(log: list[tuple[float, str, Any, str]], rate: float) -> list[dict[str, Any]]:
    """The gait's ``hold_log`` as the summary's ``holds``: tick (the gait steps tick k at k / rate
    s), event (hold | resume), cause (``HoldCause`` name) and reason."""
    return [
        {"tick": int(round(t * rate)), "event": event, "cause": cause.name, "reason": reason}
        for t, event, cause, reason in log
    ]


def exit_code(reached_done: bool, stopped: bool, summary: dict[str, Any]) -> int:
    """The in-process mission's exit code: 7 if any tick had no held anchor (first: it is the worst),
    else 0 DONE, 6 stopped in SAFE_HOLD by the gait, 1 not done (max_sim_time)."""
    from bore_bringup.summary import anchorage_broken

    if anchorage_broken(summary):
        return EXIT_ANCHORAGE
    if reached_done:
        return EXIT_DONE
    return EXIT_STOPPED if stopped else EXIT_NOT_DONE


def build(
    *,
    cycles: int | None = None,
    anchoring_force: float | None = None,
    youngs_modulus: float | None = None,
    friction: float | None = None,
    feed_rate: float | None = None,
    control_rate: float | None = None,
    physics_rate: float | None = None,
    gait_mode: str | None = None,
    engine: str | None = None,
    initial_pad_force: float | None = None,
    robot: RobotParams | None = None,
    gains: Gains | None = None,
    plant: PlantParams | None = None,
    steer: Any = None,
) -> tuple[Any, Any, Any, dict[str, Any], float]:
    """World, gait, parameters and controllers, configured like bringup configures the nodes.

    ``robot``/``gains``/``plant``: validated parameters that stand in for the files
    (``load_robot_params()``/``load_gains()``/``load_plant_params()``), e.g. a sweep point's; the
    named overrides apply on top of them, as bringup writes them into the run's files.
    ``initial_pad_force``: the pads' force at the start, N (None: the anchoring force), as the
    simulator's parameter of that name.
    """
    from bore_control.config import ParameterError, load_gains, load_robot_params, with_overrides
    from bore_control.gait import MODULES, GaitStateMachine
    from bore_control.module_controller import make_module_controller
    from bore_sim.plant import load_plant_params
    from bore_sim.world import BoreWorld

    from bore_bringup.config_files import option_overrides, option_problems
    from bore_bringup.feasibility import drilling_problems

    robot = robot if robot is not None else load_robot_params()
    file_gains = gains if gains is not None else load_gains()
    gains = file_gains
    plant = plant if plant is not None else load_plant_params(robot=robot)
    # Every option with the range of the file entry it stands for, as bringup checks them.
    options = dict(
        cycles=cycles,
        anchoring_force=anchoring_force,
        feed_rate=feed_rate,
        control_rate=control_rate,
        friction=friction,
        youngs_modulus=youngs_modulus,
        gait=gait_mode,
        engine=engine,
    )
    problems = option_problems(file_gains, plant, **options)
    if problems:
        raise ParameterError(problems, "options")
    g = option_overrides("gains", **options)
    if g:
        gains = with_overrides(gains, **g)
    # the modulus is the world's (as the simulator's)
    p = option_overrides("plant", friction=friction, engine=engine)
    if p:
        plant = with_overrides(plant, **p)
    rate = gains.control_rate
    # The simulator node starts its pads at the anchoring force of the run's files, the options in them.
    pad_force = gains.gait.anchoring_force if initial_pad_force is None else float(initial_pad_force)
    kwargs: dict[str, Any] = {"control_rate": rate, "initial_pad_force": pad_force}
    if physics_rate is not None:
        kwargs["physics_rate"] = float(physics_rate)
    if youngs_modulus is not None:
        kwargs["youngs_modulus"] = float(youngs_modulus)
    gait = GaitStateMachine(robot, gains)  # refuses what the control files alone make impossible
    world = BoreWorld(robot, plant, **kwargs)
    problems = drilling_problems(robot, gains, world.drilling)
    if problems:
        world.close()
        raise ParameterError(problems, "mission")
    force = gains.gait.anchoring_force
    tilts = (
        {} if steer is None else {"dpm": (steer.pitch, steer.yaw), "bpm": (steer.bpm_pitch, steer.bpm_yaw)}
    )
    controllers = {
        m: make_module_controller(m, robot, gains, 1.0 / rate, force, tilts.get(m)) for m in MODULES
    }
    return world, gait, (robot, gains), controllers, rate


def steered_run(robot: RobotParams, steer: Any, gains: Gains, plant: PlantParams, margin: float) -> Any:
    """A steered run's set-up (``bore_sim.mission.steer.SteeredRun``) from bore_control.steering's
    ``configure`` (its ``Steer``, gains and stroke margin): the PMs' stroke per cycle between the moved
    ends and the predictions of the body's turn; the in-process loop's and bringup's summary's."""
    from bore_control.steering import body_turn_per_cycle, transient_radius
    from bore_sim.mission.steer import SteeredRun

    stroke = robot.dpm.stroke_max - robot.dpm.stroke_min - 2.0 * margin
    return SteeredRun(
        steer,
        gains,
        plant,
        margin,
        stroke,
        transient_radius(robot, steer),
        body_turn_per_cycle(robot, steer, stroke),
    )


def run_mission(
    max_sim_time: float | None = None,
    record: bool = True,
    *,
    robot: RobotParams | None = None,
    gains: Gains | None = None,
    plant: PlantParams | None = None,
    faults: str = "",
    fault_seed: int = 0,
    command_repeat_ticks: int | None = None,
    attitude: bool = False,
    wall_deadline: float | None = None,
    steer_pitch_yaw_deg: tuple[float, float] | None = None,
    plan: Any = None,
    **overrides: Any,
) -> InProcessResult:
    """Run the mission to DONE (or ``max_sim_time``, sim s; None: :func:`max_sim_time_for` the run's
    cycles); ``robot``/``gains``/``plant`` as in :func:`build`.

    ``faults``: drop faults on /<module>/command (``;``-separated, :mod:`bore_common.faults`), applied
    as the simulator node applies them, through its :class:`~bore_sim.lockstep_barrier.LockstepBarrier`
    (a lost command: the module's last one for up to ``command_repeat_ticks`` ticks, then hold).
    ``attitude``: also record each module body's pitch per tick (``InProcessResult.pitch``).
    ``wall_deadline``: a ``time.perf_counter()`` instant; the loop stops at the first tick past it
    (checked between ticks, in this thread: nothing is raised into library code).
    ``plan``: a ``bore_bringup.plan_mission.PlanSetup``: bore along it, steering once per cycle
    (the cycles as many as the plan needs, ``cycles`` caps them; ``max_sim_time`` at least the
    longest the gait allows them)."""
    from bore_common.faults import LinkFaults, parse_faults
    from bore_common.timeouts import COMMAND_REPEAT_TICKS
    from bore_control.conversions import activation_view
    from bore_control.gait import MODULES, GaitInputs, GaitState, is_final_hold
    from bore_control.module_controller import (
        FROZEN_STATE_TICKS,
        ActivationInbox,
        FrozenStateWatch,
        safe_hold_activation,
    )
    from bore_sim.lockstep_barrier import LockstepBarrier
    from bore_sim.world import check_command, joint_speed_limits, module_joints

    steered = None
    if steer_pitch_yaw_deg is not None:
        from bore_control.config import ParameterError, load_gains, load_robot_params, with_overrides
        from bore_control.steering import configure
        from bore_sim.plant import load_plant_params

        robot = robot if robot is not None else load_robot_params()
        plant = plant if plant is not None else load_plant_params(robot=robot)
        steer, gains, margin, problems = configure(
            robot, gains if gains is not None else load_gains(), *steer_pitch_yaw_deg
        )
        if problems:
            raise ParameterError(problems, "--steer")
        plant = with_overrides(plant, tunnel__model="swept")  # the bore the tilted head cuts
        steered = steered_run(robot, steer, gains, plant, margin)
    if plan is not None:
        robot, gains, plant, max_sim_time = _plan_setup(plan, robot, gains, plant, max_sim_time, overrides)
    world, gait, (robot, gains), controllers, rate = build(
        robot=robot, gains=gains, plant=plant, steer=None if steered is None else steered.steer, **overrides
    )
    planned = None
    if plan is not None:
        from bore_bringup.plan_mission import PlanMission

        planned = PlanMission(plan, world, gait, controllers, gains.gait.holding_force)
    if steered is not None or planned is not None:
        from bore_sim.mission.steer import jam_reason

        mu_body = world.plant.soil.body_friction_coefficient
    dt = 1.0 / rate
    limits = joint_speed_limits(robot)
    parsed, problems = parse_faults(t for t in faults.split(";") if t.strip())
    bad = [f.text for f in parsed if f.kind != "drop" or f.target not in {f"/{m}/command" for m in MODULES}]
    if problems or bad:
        raise ValueError(f"faults = {faults!r}: in-process only drop:/<module>/command=F ({problems or bad})")
    links = {m: LinkFaults(parsed, f"/{m}/command", dt, fault_seed) for m in MODULES}
    joints = module_joints(robot)
    hold = {m: (0.0,) * len(joints[m]) for m in MODULES}
    repeat = COMMAND_REPEAT_TICKS if command_repeat_ticks is None else command_repeat_ticks
    barrier = LockstepBarrier(MODULES, hold, repeat)
    builder = RecordBuilder(dt)
    pitch: dict[str, list[float]] | None = {m: [] for m in MODULES} if attitude and record else None
    inputs = GaitInputs()
    ok, message = gait.start()
    if not ok:
        raise RuntimeError(f"gait did not start: {message}")
    # Each controller node's lockstep core: its inbox of activations and its stuck-sensor watch.
    inboxes = {m: ActivationInbox(safe_hold_activation()) for m in MODULES}
    watches = {m: FrozenStateWatch(FROZEN_STATE_TICKS) for m in MODULES}
    motor = {m: [0.0] * len(c.joint_names) for m, c in controllers.items()}
    last: Any = None  # the activation of the previous tick
    if max_sim_time is None:
        max_sim_time = max_sim_time_for(gains.gait.cycles)
    max_ticks = int(round(max_sim_time * rate))
    # The set-up's objects stay out of every full collection during the loop (as in the nodes);
    # unfrozen at the end, so repeated missions in one process (a sweep worker) leak nothing.
    gc.collect()
    gc.freeze()
    clock = time.perf_counter
    spent = dict.fromkeys(("world", "gait", "controllers", "record"), 0.0)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    k = 0
    reached = False
    stopped = False
    reason = ""
    late = False
    try:
        while k <= max_ticks:
            if wall_deadline is not None and time.perf_counter() > wall_deadline:
                late, stopped = True, True
                reason = f"wall-time deadline reached at tick {k} in state {GaitState(gait.state).name}"
                break
            t_world = clock()
            st = world.module_states()
            t_gait = clock()
            spent["world"] += t_gait - t_world
            now = rounded_seconds(st.time)
            if planned is not None:
                planned.sense(k, st)
            states = {"ehm": st.ehm, "dpm": st.dpm, "fam": st.fam, "bpm": st.bpm, "bam": st.bam}
            # --- gait (gait_node._on_*: inputs, then one step when all five states of tick k are in)
            inputs.drill_speed = st.ehm.speed
            inputs.cutting_torque = st.ehm.cutting_torque
            inputs.feed_force = st.ehm.feed_force
            inputs.fam_slipping = bool(st.fam.slipping[0] or st.fam.slipping[1])
            inputs.bam_slipping = bool(st.bam.slipping[0] or st.bam.slipping[1])
            inputs.dpm_position = st.dpm.position
            inputs.bpm_position = st.bpm.position
            inputs.dpm_force = st.dpm.actuator_force
            inputs.bpm_force = st.bpm.actuator_force
            inputs.fam_force[0], inputs.fam_force[1] = (
                float(st.fam.normal_force[0]),
                float(st.fam.normal_force[1]),
            )
            inputs.bam_force[0], inputs.bam_force[1] = (
                float(st.bam.normal_force[0]),
                float(st.bam.normal_force[1]),
            )
            for i in range(5):
                inputs.stamps[i] = now
            out = gait.step(inputs, now)
            act = activation_view(k, out)
            t_controllers = clock()
            spent["gait"] += t_controllers - t_gait
            if planned is not None:
                reason = planned.on_activation(act.state, act.cycle)
                if reason:
                    stopped = True
                    break
            # --- controllers (LockstepController._answer): the activation of tick k-1, HOLD at k = 0
            raw: dict[str, list[float]] = {}
            for m in MODULES:
                c, state = controllers[m], states[m]
                moving = any(abs(v) > 1e-9 for v in motor[m])
                if watches[m].check(c.state_signature(state), moving)[0]:
                    raw[m], motor[m] = c.hold()
                else:
                    raw[m], motor[m] = c.update(state, inboxes[m].select(k, now)[0])
            for inbox in inboxes.values():
                inbox.receive(k, now, act)
            # --- the simulator's link faults, command check and lockstep barrier
            for m, values in raw.items():
                if links[m].enabled and links[m].drop(k, now):
                    barrier.answer(m, None)
                    continue
                check = check_command(m, joints[m], values, limits, joints)
                barrier.answer(m, check.velocities if check.velocities is not None else hold[m])
            commands = barrier.take()
            t_record = clock()
            spent["controllers"] += t_record - t_controllers
            if record:
                builder.add_positions_msg(k, st.positions)
                builder.add_activation_msg(k, act)
                for m in ("fam", "bam"):
                    builder.add_anchor_msg(m, k, getattr(st, m))
                    builder.add_command(m, k, raw[m])
                for m in ("dpm", "bpm"):
                    builder.add_propulsion_msg(m, k, getattr(st, m))
                    builder.add_command(m, k, raw[m])
                builder.add_drill_msg(k, st.ehm)
                builder.add_command("ehm", k, raw["ehm"])
                builder.add_status(k, st.body_wall_contact_ticks, 0)
                if pitch is not None:
                    for m, value in world.module_pitch().items():
                        pitch[m].append(value)
            t_step = clock()
            spent["record"] += t_step - t_record
            if last is not None and last.state == GaitState.DONE:
                reached = True  # tick k is the first with DONE in force: the summary's window ends here
                break
            if is_final_hold(gait.state, gait.hold_cause):
                # The gait gave up (a time limit, stale inputs beyond its policy): nothing more will
                # happen, as bringup stops too.
                stopped, reason = True, gait.stop_reason
                break
            world.step(commands)
            spent["world"] += clock() - t_step
            if steered is not None or planned is not None:
                reason = jam_reason(world, robot, mu_body)
                if reason:
                    stopped = True
                    break
            last = act
            k += 1
    finally:
        gc.unfreeze()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    from bore_sim.bore_drawing import bored_axis

    # the bored axis (the swept bore's cut sections; a straight tunnel's x axis to the face), as
    # the simulator's /bore/path
    bore_path = bored_axis(world.bore, world.face_position, world.plant.tunnel.model == "swept")[0]
    if planned is not None:
        planned.finish()
    world.close()
    if not reached and not stopped:
        reason = f"max_sim_time {max_sim_time:g} s reached in state {GaitState(gait.state).name}"
    if reached and planned is not None and not planned.end_reached:
        reached = False  # the cycle cap ended the gait short of the plan's end
        reason = (
            f"the cycle cap ({gait.cycles} cycles) reached short of the plan's end, at s = "
            f"{planned.rows[-1].s if planned.rows else 0.0:.3f} m of {planned.setup.plan.length:.3f} m"
        )
    dropped = sum(link.dropped for link in links.values())
    return InProcessResult(
        builder.build(),
        wall,
        k + 1,
        reached,
        reason,
        stopped,
        dropped_commands=dropped,
        repeated_commands=barrier.repeated,
        parameters=(robot, gains),
        pitch=pitch,
        wall_deadline_reached=late,
        holds=hold_events(gait.hold_log, rate),
        bore_path=bore_path,
        steered=steered,
        section_wall_s=spent,
        cpu_time_s=cpu,
        planned=planned,
    )


def _plan_setup(
    plan: Any, robot: Any, gains: Any, plant: Any, max_sim_time: float, overrides: dict[str, Any]
) -> tuple[Any, Any, Any, float]:
    """A planned mission's parameters: the plan checked against the robot (exit 2), the PMs' stroke
    ends moved in to what the largest tilt the steering may ask needs, the swept bore, the cycles the
    plan needs (``overrides["cycles"]`` caps them) and a ``max_sim_time`` that cannot end them."""
    import math

    from bore_control.config import ParameterError, load_gains, load_robot_params, with_overrides
    from bore_control.plan_steering import robot_limits, worst_tilt
    from bore_control.steering import configure
    from bore_sim.plant import load_plant_params

    from bore_bringup.plan_mission import cycles_for_plan, plan_max_sim_time, setup_problems

    robot = robot if robot is not None else load_robot_params()
    plant = plant if plant is not None else load_plant_params(robot=robot)
    gains = gains if gains is not None else load_gains()
    problems = setup_problems(plan, robot)
    if problems:
        raise ParameterError(problems, f"--plan {plan.plan_file}")
    pitch, yaw = worst_tilt(robot, robot_limits(robot, plan.max_tilt).max_tilt)
    _, gains, margin, problems = configure(robot, gains, math.degrees(pitch), math.degrees(yaw))
    if problems:
        raise ParameterError(problems, f"--plan {plan.plan_file}")
    stroke = robot.dpm.stroke_max - robot.dpm.stroke_min - 2.0 * margin
    overrides["cycles"] = cycles_for_plan(plan.plan.length, stroke, overrides.get("cycles"))
    plant = with_overrides(plant, tunnel__model="swept")
    bound = plan_max_sim_time(gains, overrides["cycles"])
    return robot, gains, plant, bound if max_sim_time is None else max(max_sim_time, bound)


def add_gait_option(parser: argparse.ArgumentParser) -> None:
    """``--gait paper|load-aware``: the controller profile, gains.yaml ``gait.mode`` and every switch
    (``bore_control.config.PROFILES``; default: the file's, paper)."""
    from bore_control.config import PROFILES

    parser.add_argument(
        "--gait",
        choices=tuple(PROFILES),
        help="controller profile: paper (the paper's controller: its activation table, a force PID per "
        "pad, independent PM position PIDs, nothing else) or load-aware (the project's: every switch "
        "of docs/deviations.md at its improved value); sets gains.yaml gait.mode and every switch "
        "(default: the file's, paper)",
    )


def add_steer_options(parser: argparse.ArgumentParser) -> None:
    """``--screws coupled|independent`` (robot.yaml dpm/bpm.screws) and ``--steer PITCH_DEG,YAW_DEG``
    (open-loop steering), the in-process loop's and bringup's."""
    parser.add_argument(
        "--screws",
        choices=("coupled", "independent"),
        help="the PMs' lead screws (robot.yaml dpm/bpm.screws): coupled (one joint, the paper) or "
        "independent (each screw its own; default: the file's, coupled)",
    )
    parser.add_argument(
        "--steer",
        metavar="PITCH_DEG,YAW_DEG",
        help="open-loop steering: the DPM holds this head tilt while drilling, the BPM follows (needs "
        "--screws independent; the bore is the swept one); summary.json gains steer, bore_path, "
        "curvature_radius_m",
    )


def add_engine_option(parser: argparse.ArgumentParser) -> None:
    """``--engine``: the world's multibody engine (plant.yaml world.engine), shared by bringup."""
    parser.add_argument(
        "--engine",
        help="the plant's multibody engine: pybullet or mujoco (default and choices: plant.yaml "
        "world.engine)",
    )


def main(argv: list[str] | None = None) -> int:
    from bore_bringup.processes import vm_hwm_kb
    from bore_bringup.summary import format_table, mission_summary

    p = argparse.ArgumentParser(prog="inprocess", description="The mission without middleware (benchmark c).")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--cycles", type=int)
    p.add_argument("--anchoring-force", type=float)
    p.add_argument("--youngs-modulus", type=float)
    p.add_argument("--friction", type=float)
    p.add_argument("--feed-rate", type=float)
    p.add_argument(
        "--initial-pad-force",
        type=float,
        help="N per pad at the start (default: the anchoring force), as the simulator's initial_pad_force",
    )
    p.add_argument(
        "--face-sliding-mass",
        type=float,
        help="kg: the face is a block of this mass the bit pushes (the paper's Unity scene; plant.yaml "
        "drilling.face_sliding_mass, default 0: the soil face is cut)",
    )
    p.add_argument(
        "--face-law",
        choices=("elastic", "elastoplastic"),
        help="the soil face under a bit that does not cut (plant.yaml face.law, default: the file's, "
        "elastoplastic)",
    )
    add_steer_options(p)
    p.add_argument(
        "--plan",
        type=Path,
        metavar="FILE",
        help="bore along this plan (docs/plans/*.yaml), steering once per gait cycle on the estimate; "
        "the gait runs as many cycles as the plan needs (--cycles caps them); independent screws, the swept "
        "bore; summary.json gains plan, tracking_error_mm, estimate_error_mm, final_position_error_mm",
    )
    p.add_argument(
        "--max-tilt",
        type=float,
        metavar="DEG",
        help="with --plan: the largest head tilt the steering asks (default 3 deg; each degree costs about "
        "2 mm of stroke per cycle, and sets the smallest radius followed, (d + L) / tilt)",
    )
    p.add_argument(
        "--true-pose",
        action="store_true",
        help="with --plan: steer on the simulator's true head pose instead of the estimate (the comparison)",
    )
    p.add_argument(
        "--tracking-limit",
        type=float,
        metavar="MM",
        help="with --plan: stop with exit 6 when the bore leaves the plan by more than this "
        f"(default {DEFAULT_TRACKING_LIMIT_MM:g} mm)",
    )
    p.add_argument("--plots", action="store_true", help="mission figures and slip_mechanism.png (cycle 1)")
    p.add_argument("--quiet", action="store_true")
    add_gait_option(p)
    add_engine_option(p)
    args = p.parse_args(argv)
    from bore_control.config import ParameterError, load_robot_params, with_overrides
    from bore_sim.plant import load_plant_params

    planned = None
    if (
        args.plan is not None
        or args.true_pose
        or args.tracking_limit is not None
        or args.max_tilt is not None
    ):
        planned, problem = _plan_option(args)
        if problem:
            print(f"inprocess: refusing to start, bad configuration: {problem}", file=sys.stderr)
            return EXIT_BAD_PARAMETERS
    steer = None
    if args.steer is not None:
        from bore_sim.mission.steer import parse_steer

        try:
            steer = parse_steer(args.steer)
        except ValueError as exc:
            print(f"inprocess: refusing to start, bad configuration: {exc}", file=sys.stderr)
            return EXIT_BAD_PARAMETERS
    try:
        robot = load_robot_params()
        screws = args.screws if args.screws is not None or planned is None else "independent"
        if screws is not None:
            robot = with_overrides(robot, dpm__screws=screws, bpm__screws=screws)
        plant = load_plant_params(robot=robot)
        if args.face_sliding_mass is not None:
            plant = with_overrides(plant, drilling__face_sliding_mass=args.face_sliding_mass)
        if args.face_law is not None:
            plant = with_overrides(plant, face__law=args.face_law)
        res = run_mission(
            robot=robot,
            plant=plant,
            cycles=args.cycles,
            anchoring_force=args.anchoring_force,
            youngs_modulus=args.youngs_modulus,
            friction=args.friction,
            feed_rate=args.feed_rate,
            initial_pad_force=args.initial_pad_force,
            gait_mode=args.gait,
            engine=args.engine,
            attitude=args.plots,
            steer_pitch_yaw_deg=steer,
            plan=planned,
        )
    except ParameterError as exc:
        print(f"inprocess: refusing to start, bad configuration: {exc}", file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    robot, gains = res.parameters
    summary = mission_summary(res.record, robot, gains, plant, stopped_reason=res.stopped_reason)
    summary["wall_time_s"] = round(res.wall_time_s, 3)
    summary["mission_wall_time_s"] = round(res.wall_time_s, 3)
    sim = summary["sim_time_s"] or 0.0
    summary["real_time_factor"] = round(sim / res.wall_time_s, 3) if res.wall_time_s > 0 else None
    # On a shared machine the wall time includes the other processes' share of the cores; the loop's
    # own CPU time does not.
    summary["mission_cpu_time_s"] = round(res.cpu_time_s, 3)
    summary["cpu_real_time_factor"] = round(sim / res.cpu_time_s, 3) if res.cpu_time_s > 0 else None
    summary["peak_rss_mb"] = round(vm_hwm_kb() / 1024.0, 1)
    summary["run"] = {"mode": "inprocess", "ticks": res.ticks, "engine": args.engine or plant.world.engine}
    # Where the loop's wall time goes, per tick: the world (its states and step), the gait, the
    # controllers (with the command checks and the lockstep barrier) and the record.
    ticks = max(res.ticks, 1)
    summary["run"]["wall_ms_per_tick"] = {
        part: round(1e3 * seconds / ticks, 4) for part, seconds in (res.section_wall_s or {}).items()
    }
    summary["holds"] = res.holds or []
    if res.steered is not None:
        from bore_sim.mission.steer import steer_summary

        summary.update(steer_summary(res.bore_path, res.steered))
    if res.planned is not None:
        from bore_bringup.plan_mission import plan_summary

        summary.update(plan_summary(res.planned, res.bore_path))
        if not res.reached_done:  # the gait's DONE at the cycle cap, short of the plan's end
            summary["reached_done"], summary["stopped_reason"] = False, res.stopped_reason
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.plots:
        from bore_sim.mission.plots import plot_all, plot_slip_mechanism

        plot_all(res.record, args.out)
        mu = args.friction if args.friction is not None else plant.soil.friction_coefficient
        plot_slip_mechanism(res.record, args.out / "slip_mechanism.png", mu, cycle=0, pitch=res.pitch)
        from bore_sim.mission.steer import plot_bore_path

        plot_bore_path(res.bore_path, args.out / "bore_path.png", f"steer {args.steer or '0,0'} deg")
        if res.planned is not None:
            from bore_bringup.plan_mission import plot_plan_mission

            plot_plan_mission(res.planned, res.bore_path, args.out)
    if not args.quiet:
        print(format_table(summary))
    print(f"output: {args.out.resolve()}")
    return exit_code(res.reached_done, res.stopped, summary)


def _plan_option(args: argparse.Namespace) -> tuple[Any, str]:
    """``--plan`` and its companions as a PlanSetup, or the problem (exit 2) with the rule named."""
    from bore_control.plan import PlanError, load_plan

    from bore_bringup.plan_mission import PlanSetup

    if args.plan is None:
        return None, "--true-pose, --tracking-limit and --max-tilt need --plan FILE"
    if args.steer is not None:
        return None, "--plan and --steer exclude each other (the plan's steering sets the tilt every cycle)"
    try:
        plan = load_plan(args.plan)
    except PlanError as exc:
        return None, str(exc)
    import math

    from bore_control.plan_steering import DEFAULT_MAX_TILT

    limit = DEFAULT_TRACKING_LIMIT_MM if args.tracking_limit is None else args.tracking_limit
    tilt = DEFAULT_MAX_TILT if args.max_tilt is None else math.radians(args.max_tilt)
    return PlanSetup(plan, str(args.plan), args.true_pose, limit * 1e-3, tilt), ""


#: mm, the default of --tracking-limit (bore_bringup.plan_mission.DEFAULT_TRACKING_LIMIT)
DEFAULT_TRACKING_LIMIT_MM = 10.0


if __name__ == "__main__":
    sys.exit(main())
