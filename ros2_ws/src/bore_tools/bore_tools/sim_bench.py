"""``sim_bench``: how fast the simulator runs.

1. world only: :class:`bore_sim.world.BoreWorld` stepped in-process with hold commands (``--engine``:
   its multibody engine, default plant.yaml ``world.engine``);
2. lockstep, two processes: ``bore_sim.simulator_node`` as a child process, answered by a minimal
   responder node in this process (one hold command per module per tick, echoing the tick);
3. lockstep, composed: the simulator node and the responder in this process on one executor.

Prints sim seconds per wall second (real-time factor) and ms per tick for each. ``sim_bench
responder`` runs the responder alone (used by the node tests).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from typing import Any

from bore_description.params import MODULES
from bore_sim.world import MODULE_JOINTS


def world_rate(ticks: int, engine: str | None = None) -> float:
    from bore_control.config import load_gains, load_robot_params, with_overrides
    from bore_sim.plant import load_plant_params
    from bore_sim.world import BoreWorld

    robot = load_robot_params()
    plant = load_plant_params(robot=robot)
    if engine is not None:
        plant = with_overrides(plant, world__engine=engine)
    world = BoreWorld(robot, plant, initial_pad_force=load_gains().gait.anchoring_force)
    world.step({})
    t0 = time.perf_counter()
    for _ in range(ticks):
        world.step({})
        world.module_states()
    wall = time.perf_counter() - t0
    world.close()
    return ticks * world.tick_dt / wall


def make_responder(**kwargs: Any) -> Any:
    """A node answering every module state of tick k with that module's hold command of tick k."""
    from bore_common.qos import STATE_QOS
    from bore_msgs.msg import AnchorState, DrillState, PropulsionState, VelocityCommand
    from rclpy.node import Node

    types = {
        "ehm": DrillState,
        "dpm": PropulsionState,
        "fam": AnchorState,
        "bpm": PropulsionState,
        "bam": AnchorState,
    }

    class Responder(Node):
        def __init__(self) -> None:
            super().__init__("sim_responder", **kwargs)
            self.answered = 0
            self.last_tick = -1
            self.pubs = {}
            self.msgs = {}
            for m in MODULES:
                self.pubs[m] = self.create_publisher(VelocityCommand, f"/{m}/command", STATE_QOS)
                msg = VelocityCommand(module=m, joint_names=list(MODULE_JOINTS[m]))
                msg.joint_velocity = [0.0] * len(MODULE_JOINTS[m])
                msg.motor_velocity = [0.0] * len(MODULE_JOINTS[m])
                self.msgs[m] = msg
                self.create_subscription(
                    types[m], f"/{m}/state", lambda s, m=m: self._answer(m, s), STATE_QOS
                )

        def _answer(self, module: str, state: Any) -> None:
            msg = self.msgs[module]
            msg.tick = state.tick
            msg.header.stamp = state.header.stamp
            self.pubs[module].publish(msg)
            self.answered += 1
            self.last_tick = max(self.last_tick, state.tick)

    return Responder()


def run_responder() -> int:
    import rclpy
    from bore_common.node_common import make_executor
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    node = make_responder()
    executor = make_executor()
    executor.add_node(node)
    print("responder ready", flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def lockstep_rate(seconds: float, composed: bool) -> tuple[float, int]:
    """Real-time factor of the lockstep loop over ``seconds`` of sim time, and the timeouts seen."""
    import rclpy
    from bore_common.node_common import make_executor
    from bore_common.qos import STATE_QOS
    from bore_control.config import load_gains
    from bore_msgs.msg import SimStatus

    # What bringup gives the simulator from gains.yaml (it reads no controller's file).
    gains = load_gains()
    sim_parameters = {"control_rate": gains.control_rate, "initial_pad_force": gains.gait.anchoring_force}
    rclpy.init()
    executor = make_executor()
    child = None
    sim = None
    try:
        responder = make_responder()
        executor.add_node(responder)
        if composed:
            from bore_sim.simulator_node import SimulatorNode
            from rclpy.parameter import Parameter

            sim = SimulatorNode(
                parameter_overrides=[
                    Parameter("max_sim_time", value=seconds + 1.0),
                    *(Parameter(name, value=value) for name, value in sim_parameters.items()),
                ]
            )
            executor.add_node(sim)
        else:
            env = dict(os.environ)
            env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            child = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "bore_sim.simulator_node",
                    "--ros-args",
                    "-p",
                    f"max_sim_time:={seconds + 1.0}",
                    *(arg for name, value in sim_parameters.items() for arg in ("-p", f"{name}:={value!r}")),
                    "--log-level",
                    "warn",
                ],
                env=env,
                start_new_session=True,
            )
        status: list[Any] = []
        responder.create_subscription(SimStatus, "/sim/status", status.append, STATE_QOS)
        # Wait for the first ticks, then time `seconds` of sim time.
        deadline = time.monotonic() + 60.0
        while responder.last_tick < 10 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        start_tick, t0 = responder.last_tick, time.perf_counter()
        target = start_tick + int(round(seconds * 100.0))
        while responder.last_tick < target and time.monotonic() < deadline + 600.0:
            executor.spin_once(timeout_sec=0.5)
        wall = time.perf_counter() - t0
        ticks = responder.last_tick - start_tick
        timeouts = status[-1].command_timeouts if status else -1
        return ticks * 0.01 / wall, timeouts
    finally:
        if child is not None:
            child.terminate()
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()
        if sim is not None:
            sim.world.close()
        executor.shutdown()
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Benchmark the bore propagator simulator.")
    parser.add_argument(
        "mode", nargs="?", default="all", choices=("all", "world", "lockstep", "composed", "responder")
    )
    parser.add_argument("--seconds", type=float, default=20.0, help="sim seconds per measurement")
    parser.add_argument(
        "--engine", choices=("pybullet", "mujoco"), help="world only: the engine (default: plant.yaml's)"
    )
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.mode == "responder":
        return run_responder()
    ticks = int(round(args.seconds * 100.0))
    if args.mode in ("all", "world"):
        rtf = world_rate(ticks, args.engine)
        print(f"world only      : {rtf:6.2f} x real time  ({10.0 / rtf:.3f} ms per 10 ms tick)", flush=True)
    if args.mode in ("all", "lockstep"):
        rtf, timeouts = lockstep_rate(args.seconds, composed=False)
        print(
            f"lockstep, 2 proc: {rtf:6.2f} x real time  ({10.0 / rtf:.3f} ms per tick, {timeouts} timeouts)",
            flush=True,
        )
    if args.mode in ("all", "composed"):
        rtf, timeouts = lockstep_rate(args.seconds, composed=True)
        print(
            f"lockstep, 1 proc: {rtf:6.2f} x real time  ({10.0 / rtf:.3f} ms per tick, {timeouts} timeouts)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
