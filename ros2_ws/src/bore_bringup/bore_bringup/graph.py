"""The graph as data: the seven nodes, their executables and parameters, and what "connected" means.

Pure Python (no rclpy): :func:`node_specs` turns a :class:`~bore_bringup.options.MissionConfig` into
the node list the supervisor starts (or composes); :func:`missing_connections` reads a node's view
of the graph.
"""

from __future__ import annotations

from typing import Any

from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_description.params import MODULES

from bore_bringup.config_files import option_overrides
from bore_bringup.names import GAIT, SIMULATOR, controller_name
from bore_bringup.options import MissionConfig
from bore_bringup.processes import NodeSpec

CONTROLLER_OF = {
    "ehm": ("drill_controller", "bore_control.drill_node"),
    "dpm": ("propulsion_controller", "bore_control.propulsion_node"),
    "bpm": ("propulsion_controller", "bore_control.propulsion_node"),
    "fam": ("anchor_controller", "bore_control.anchor_node"),
    "bam": ("anchor_controller", "bore_control.anchor_node"),
}
NODE_CLASSES = {
    "bore_sim.simulator_node": "SimulatorNode",
    "bore_control.gait_node": "GaitStateMachineNode",
    "bore_control.anchor_node": "AnchorControllerNode",
    "bore_control.propulsion_node": "PropulsionControllerNode",
    "bore_control.drill_node": "DrillControllerNode",
}


def simulator_gains_parameters(cfg: MissionConfig) -> dict[str, float]:
    """The simulator's parameters that gains.yaml sets, since it reads no controller's file: the control
    rate (its lockstep tick) and the pads' initial force (the gait's anchoring force), of the run's
    gains with the options applied (the effective file, once bringup has written it)."""
    changes = option_overrides("gains", **cfg.file_options())
    gains = with_overrides(load_gains(), **changes) if changes else load_gains()
    return {"control_rate": float(gains.control_rate), "initial_pad_force": float(gains.gait.anchoring_force)}


def node_specs(cfg: MissionConfig) -> list[NodeSpec]:
    """The seven nodes of the graph with the parameters that no file holds (clock mode, waits, faults,
    ``-p``). The options that set a file's entry (``config_files.FILE_OPTIONS``: cycles, anchoring
    force, feed, control rate, soil) are in the run's effective files, which every node but the
    simulator reads; the simulator gets the two values of gains.yaml it needs as parameters
    (:func:`simulator_gains_parameters`)."""
    lockstep = cfg.clock_mode == "lockstep"
    # The simulator waits for /sim/start: bringup calls it once its recorder is connected to every
    # publisher, so the bag holds the run from tick 0 (commands of the first ticks included).
    sim: dict[str, Any] = {"clock_mode": cfg.clock_mode, "autostart": False}
    sim.update(simulator_gains_parameters(cfg))
    if cfg.physics_rate is not None:
        sim["physics_rate"] = float(cfg.physics_rate)
    # Per-tick lockstep waits (wall s): the simulator for a command, a controller for the activation
    # of tick k-1; the nodes' defaults (bore_common.timeouts) unless --command-timeout is given.
    # Discovery at start-up and after a restart has its own long waits in the nodes.
    wait = float(cfg.command_timeout) if cfg.command_timeout is not None else None
    if wait is not None:
        sim["command_timeout"] = wait
    # Faults the nodes inject themselves (link, NaN, freeze); each node keeps the ones on its topics.
    node_faults = ";".join(f.text for f in cfg.fault_list() if f.kind != "kill")
    if node_faults:
        sim["faults"] = node_faults
        if cfg.fault_seed:
            sim["fault_seed"] = int(cfg.fault_seed)
    # The gait's wall-time watchdog must not fire while the lockstep graph waits out a dead node.
    gait: dict[str, Any] = {"input_wall_timeout": 2.0 * wait + 1.0} if lockstep and wait is not None else {}
    # --steer: the PMs' controllers hold the tilts (the DPM's and the BPM's that follows), the simulator
    # stops a jammed bore (the in-process loop's check); the swept bore and the stroke margin are in
    # the run's files.
    steer = cfg.steer_setup()[0] if cfg.steer is not None else None
    tilts = (
        {} if steer is None else {"dpm": (steer.pitch, steer.yaw), "bpm": (steer.bpm_pitch, steer.bpm_yaw)}
    )
    if steer is not None:
        sim["stop_on_jam"] = True
    specs = [
        NodeSpec(SIMULATOR, "bore_sim", "simulator", "bore_sim.simulator_node", sim),
        NodeSpec(GAIT, "bore_control", "gait_state_machine", "bore_control.gait_node", gait),
    ]
    for m in MODULES:
        exe, module = CONTROLLER_OF[m]
        params: dict[str, Any] = {"lockstep": lockstep}
        if lockstep and wait is not None:
            params["activation_wait"] = wait
        if m != "ehm":
            params = {"module": m, **params}
        if m in tilts:
            params["tilt_pitch"], params["tilt_yaw"] = (float(v) for v in tilts[m])
        if node_faults:
            params["faults"] = node_faults
            if cfg.fault_seed:
                params["fault_seed"] = int(cfg.fault_seed)
        specs.append(NodeSpec(controller_name(m), "bore_control", exe, module, params))
    if cfg.plan is not None:
        specs += plan_node_specs(cfg, sim["initial_pad_force"])
    for spec in specs:
        spec.parameters.update(cfg.extra_parameters.get(spec.name, {}))
        if spec.name in cfg.node_commands:
            spec.command = list(cfg.node_commands[spec.name])
    return specs


def plan_node_specs(cfg: MissionConfig, pad_force: float) -> list[NodeSpec]:
    """``--plan``: the plan's publisher, the estimator started at the surveyed start pose (the head's
    pose at tick 0 of the run's world, as the in-process mission's) and the steering controller."""
    import math

    from bore_control.plan_steering import DEFAULT_MAX_TILT
    from bore_sim.plant import load_plant_params

    from bore_bringup.plan_mission import PIVOT_LEVER, start_pose

    robot = with_overrides(load_robot_params(), **cfg.robot_overrides())
    tip, frame = start_pose(robot, load_plant_params(robot=robot), pad_force)
    stroke = cfg.plan_setup()[2]
    tilt = DEFAULT_MAX_TILT if cfg.max_tilt is None else math.radians(cfg.max_tilt)
    start = {f"initial_{a}": float(v) for a, v in zip("xyz", tip, strict=True)}
    start["initial_azimuth"] = math.atan2(frame[1, 0], frame[0, 0])
    start["initial_elevation"] = math.asin(max(-1.0, min(1.0, frame[2, 0])))
    start["pivot_lever"] = PIVOT_LEVER
    steering = {"plan_file": str(cfg.plan), "max_tilt": tilt, "drilling_stroke": stroke}
    steering.update({f"bore_start_{a}": float(v) for a, v in zip("xyz", tip, strict=True)})
    return [
        NodeSpec(
            "bore_plan", "bore_control", "bore_plan", "bore_control.plan_node", {"plan_file": str(cfg.plan)}
        ),
        NodeSpec("bore_estimator", "bore_control", "bore_estimator", "bore_control.estimator_node", start),
        NodeSpec(
            "steering_controller",
            "bore_control",
            "steering_controller",
            "bore_control.steering_node",
            steering,
        ),
    ]


def missing_connections(node: Any, specs: list[NodeSpec], phase: str) -> list[str]:
    """What is not connected yet, from ``node``'s view of the graph (empty: connected).

    phase "gait": the simulator publishes the states and the gait subscribes to them;
    phase "all": also every controller subscribes to its state and /gait/activation and publishes
    its command, to which the simulator subscribes.
    """
    names = {s.name for s in specs}
    missing: list[str] = []

    def subs(topic: str) -> set[str]:
        return {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}

    def pubs(topic: str) -> set[str]:
        return {i.node_name for i in node.get_publishers_info_by_topic(topic)}

    for m in MODULES:
        topic = f"/{m}/state"
        if SIMULATOR in names and SIMULATOR not in pubs(topic):
            missing.append(f"{SIMULATOR} -> {topic}")
        if GAIT in names and GAIT not in subs(topic):
            missing.append(f"{topic} -> {GAIT}")
    if phase == "all":
        act_subs = subs("/gait/activation")
        for m in MODULES:
            c = controller_name(m)
            if c not in names:
                continue
            if c not in subs(f"/{m}/state"):
                missing.append(f"/{m}/state -> {c}")
            if c not in act_subs:
                missing.append(f"/gait/activation -> {c}")
            if c not in pubs(f"/{m}/command"):
                missing.append(f"{c} -> /{m}/command")
            if SIMULATOR in names and SIMULATOR not in subs(f"/{m}/command"):
                missing.append(f"/{m}/command -> {SIMULATOR}")
    return missing
