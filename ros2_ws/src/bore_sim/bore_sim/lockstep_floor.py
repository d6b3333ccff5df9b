"""The middleware floor of the lockstep graph: ``ros2 run bore_sim lockstep_floor [--ticks N]``.

The graph's protocol with nothing else in it: one process per node of the graph (the simulator,
the gait, the five controllers and, with ``--recorder``, a raw recorder), the real bore_msgs types
and QoS profiles (:mod:`bore_common.qos`), every node spun by the project's
:class:`~bore_common.wait_set_executor.WaitSetExecutor`, messages built once and refilled, and no
physics, control law or gait logic. Per tick k the simulator publishes the nine messages of the
real one (five module states, /joint_states, /sim/module_positions, /sim/status, /clock); each
controller answers its state k once the activation of k-1 is in; the gait publishes its activation
k once the five states k are in (and /gait/status every tenth tick); the simulator goes on when
the five commands k are in. The recorder takes every topic raw (CDR bytes) and writes nothing.

What the graph spends per tick above this floor is its own work (physics, control, gait, the bag).
Prints one JSON line: wall ms per tick, the real-time factor at 100 Hz, and CPU ms per tick per
process (CPU from each process's first message to its last). Not a test; ``bench --lockstep-floor``
runs it.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import Any

MODULES = ("ehm", "dpm", "fam", "bpm", "bam")
ANCHORS = ("fam", "bam")
TICK_DT = 0.01  # s, the control tick of gains.yaml's 100 Hz (the floor does not depend on it)
#: joints of /joint_states, as many as the robot's (bore_description.urdf.JOINT_NAMES)
JOINT_COUNT = 8
#: s of wall time without a completed tick after which the simulator gives up (a process is gone)
STALL_TIMEOUT = 30.0


def _state_type(module: str) -> Any:
    from bore_msgs.msg import AnchorState, DrillState, PropulsionState

    return DrillState if module == "ehm" else AnchorState if module in ANCHORS else PropulsionState


def _stamp(msg: Any, tick: int) -> None:
    ns = tick * 10_000_000
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


class _Role:
    """One process of the model: its node, executor and the CPU window it reports."""

    def __init__(self, name: str) -> None:
        import rclpy
        from bore_common.wait_set_executor import WaitSetExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # SIGTERM ends _serve's loop
        self.node = Node(name, start_parameter_services=False)
        self.executor = WaitSetExecutor()
        self.executor.add_node(self.node)
        self.cpu_first: float | None = None
        self.cpu_last = 0.0
        self.messages = 0

    def seen(self) -> None:
        now = time.process_time()
        if self.cpu_first is None:
            self.cpu_first = now
        self.cpu_last = now
        self.messages += 1

    def pub(self, cls: Any, topic: str, qos: Any) -> Any:
        from bore_common.node_common import no_pub_events

        return self.node.create_publisher(cls, topic, qos, event_callbacks=no_pub_events())

    def sub(self, cls: Any, topic: str, qos: Any, fn: Any, raw: bool = False) -> Any:
        from bore_common.node_common import no_sub_events

        return self.node.create_subscription(cls, topic, fn, qos, event_callbacks=no_sub_events(), raw=raw)

    def wait_matched(self, pubs: list[tuple[Any, int]], subs: list[tuple[Any, int]]) -> None:
        """Spin until each publisher has its subscribers and each subscription its publishers."""
        while not (
            all(p.get_subscription_count() >= n for p, n in pubs)
            and all(s.get_publisher_count() >= n for s, n in subs)
        ):
            self.executor.spin_once(timeout_sec=0.05)

    def report(self, **extra: Any) -> None:
        cpu = 0.0 if self.cpu_first is None else self.cpu_last - self.cpu_first
        print(json.dumps({"cpu_s": cpu, "messages": self.messages, **extra}), flush=True)


def _simulator(ticks: int, recorder: bool) -> None:
    from bore_common.qos import CLOCK_QOS, STATE_QOS
    from bore_msgs.msg import ModulePositions, SimStatus, VelocityCommand
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    role = _Role("simulator")
    extra = 1 if recorder else 0
    states = {m: _state_type(m)() for m in MODULES}
    for m in ANCHORS:
        states[m].module = m
    state_pubs = {m: role.pub(type(states[m]), f"/{m}/state", STATE_QOS) for m in MODULES}
    joints = JointState(name=[f"joint_{i}" for i in range(JOINT_COUNT)])
    joints.position = joints.velocity = joints.effort = [0.0] * JOINT_COUNT
    positions, status, clock = ModulePositions(), SimStatus(), Clock()
    pub_joints = role.pub(JointState, "/joint_states", STATE_QOS)
    pub_positions = role.pub(ModulePositions, "/sim/module_positions", STATE_QOS)
    pub_status = role.pub(SimStatus, "/sim/status", STATE_QOS)
    pub_clock = role.pub(Clock, "/clock", CLOCK_QOS)
    answered: set[str] = set()
    tick = [0]

    def on_command(module: str) -> Any:
        def fn(msg: Any) -> None:
            role.seen()
            if msg.tick == tick[0]:
                answered.add(module)

        return fn

    subs = [role.sub(VelocityCommand, f"/{m}/command", STATE_QOS, on_command(m)) for m in MODULES]
    role.wait_matched(
        [(state_pubs[m], 2 + extra) for m in MODULES] + [(pub_joints, extra), (pub_positions, extra)],
        [(s, 1) for s in subs],
    )
    print("ready", flush=True)
    sys.stdin.readline()  # the parent's go: every process is matched

    def publish(k: int) -> None:
        for m in MODULES:
            msg = states[m]
            _stamp(msg, k)
            msg.tick = k
            state_pubs[m].publish(msg)
        _stamp(joints, k)
        pub_joints.publish(joints)
        _stamp(positions, k)
        positions.tick = k
        pub_positions.publish(positions)
        _stamp(status, k)
        status.tick = k
        pub_status.publish(status)
        ns = k * 10_000_000
        clock.clock.sec, clock.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        pub_clock.publish(clock)

    start_wall, start_cpu = time.perf_counter(), time.process_time()
    role.cpu_first = start_cpu
    publish(0)
    progress = time.monotonic()
    while tick[0] < ticks:
        role.executor.spin_once(timeout_sec=1.0)
        if len(answered) == len(MODULES):
            answered.clear()
            tick[0] += 1
            publish(tick[0])
            progress = time.monotonic()
        elif time.monotonic() - progress > STALL_TIMEOUT:
            missing = sorted(set(MODULES) - answered)
            sys.exit(f"lockstep_floor: no command of tick {tick[0]} from {missing} in {STALL_TIMEOUT:g} s")
    wall = time.perf_counter() - start_wall
    role.cpu_last = time.process_time()
    role.report(wall_s=wall, ticks=ticks)


def _controller(module: str) -> None:
    from bore_common.qos import ACTIVATION_SUB_QOS, STATE_QOS
    from bore_msgs.msg import Activation, VelocityCommand

    role = _Role(f"{module}_controller")
    command = VelocityCommand(module=module)
    command.joint_names = ["drill_joint"] if module == "ehm" else [f"{module}_joint"]
    command.joint_velocity = command.motor_velocity = [0.0]
    pub = role.pub(VelocityCommand, f"/{module}/command", STATE_QOS)
    newest_activation = [-1]
    waiting: list[int] = []  # a state tick whose activation k-1 is not in yet

    def answer(k: int) -> None:
        command.tick = k
        _stamp(command, k)
        pub.publish(command)

    def on_state(msg: Any) -> None:
        role.seen()
        k = msg.tick
        if k == 0 or newest_activation[0] >= k - 1:
            answer(k)
        else:
            waiting.append(k)

    def on_activation(msg: Any) -> None:
        role.seen()
        newest_activation[0] = max(newest_activation[0], msg.tick)
        while waiting and newest_activation[0] >= waiting[0] - 1:
            answer(waiting.pop(0))

    state_sub = role.sub(_state_type(module), f"/{module}/state", STATE_QOS, on_state)
    act_sub = role.sub(Activation, "/gait/activation", ACTIVATION_SUB_QOS, on_activation)
    role.wait_matched([(pub, 1)], [(state_sub, 1), (act_sub, 1)])
    _serve(role)


def _gait() -> None:
    from bore_common.qos import ACTIVATION_QOS, LATCHED_QOS, STATE_QOS
    from bore_msgs.msg import Activation, GaitStatus

    role = _Role("gait_state_machine")
    activation, status = Activation(), GaitStatus(state_name="DRILLING")
    pub_activation = role.pub(Activation, "/gait/activation", ACTIVATION_QOS)
    pub_status = role.pub(GaitStatus, "/gait/status", LATCHED_QOS)
    staged: dict[int, set[str]] = {}

    def on_state(module: str) -> Any:
        def fn(msg: Any) -> None:
            role.seen()
            have = staged.setdefault(msg.tick, set())
            have.add(module)
            if len(have) == len(MODULES):
                del staged[msg.tick]
                activation.tick = msg.tick
                _stamp(activation, msg.tick)
                pub_activation.publish(activation)
                if msg.tick % 10 == 0:
                    status.tick = msg.tick
                    _stamp(status, msg.tick)
                    pub_status.publish(status)

        return fn

    subs = [role.sub(_state_type(m), f"/{m}/state", STATE_QOS, on_state(m)) for m in MODULES]
    role.wait_matched([(pub_activation, len(MODULES))], [(s, 1) for s in subs])
    _serve(role)


#: what the raw recorder takes: every topic of the model
_RECORDED = (
    *((f"/{m}/state", m) for m in MODULES),
    *((f"/{m}/command", "command") for m in MODULES),
    ("/joint_states", "joints"),
    ("/sim/module_positions", "positions"),
    ("/gait/activation", "activation"),
)


def _recorder() -> None:
    from bore_common.qos import ACTIVATION_QOS, STATE_QOS
    from bore_msgs.msg import Activation, ModulePositions, VelocityCommand
    from sensor_msgs.msg import JointState

    role = _Role("recorder")
    types = {"command": VelocityCommand, "joints": JointState, "positions": ModulePositions}
    types["activation"] = Activation
    subs = []
    for topic, kind in _RECORDED:
        cls = types.get(kind) or _state_type(kind)
        qos = ACTIVATION_QOS if kind == "activation" else STATE_QOS
        subs.append(role.sub(cls, topic, qos, lambda _raw: role.seen(), raw=True))
    role.wait_matched([], [(s, 1) for s in subs])
    _serve(role)


def _serve(role: _Role) -> None:
    """Report ready, spin until SIGTERM, then report the CPU window."""
    stop = [False]

    def on_term(_sig: int, _frame: Any) -> None:
        stop[0] = True

    signal.signal(signal.SIGTERM, on_term)
    print("ready", flush=True)
    while not stop[0]:
        role.executor.spin_once(timeout_sec=0.1)
    role.report()


def _child(role: str, ticks: int, recorder: bool) -> None:
    if role == "simulator":
        _simulator(ticks, recorder)
    elif role == "gait":
        _gait()
    elif role == "recorder":
        _recorder()
    else:
        _controller(role)


def run_floor(
    ticks: int, recorder: bool = True, timeout: float = 600.0, domain_id: int | None = None
) -> dict[str, Any]:
    """Start the model's processes (on ``domain_id``, else this process's ROS_DOMAIN_ID), run
    ``ticks`` ticks, end them; the figures as a dict."""
    roles = ["gait", *MODULES, *(["recorder"] if recorder else []), "simulator"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    procs: dict[str, subprocess.Popen] = {}
    try:
        for role in roles:
            cmd = [sys.executable, "-m", "bore_sim.lockstep_floor", "--role", role, "--ticks", str(ticks)]
            cmd.append("--recorder" if recorder else "--no-recorder")
            procs[role] = subprocess.Popen(
                cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
            )
        deadline = time.monotonic() + timeout
        for role, proc in procs.items():
            line = proc.stdout.readline() if proc.stdout else ""
            if line.strip() != "ready":
                raise RuntimeError(f"lockstep_floor: {role} did not get ready (exit {proc.poll()})")
        sim = procs["simulator"]
        assert sim.stdin is not None and sim.stdout is not None
        sim.stdin.write("go\n")
        sim.stdin.flush()
        sim_report = json.loads(sim.stdout.readline())
        if sim.wait(timeout=max(1.0, deadline - time.monotonic())) != 0:
            raise RuntimeError(f"lockstep_floor: simulator exited with {sim.returncode}")
        reports = {"simulator": sim_report}
        for role, proc in procs.items():
            if role == "simulator":
                continue
            proc.send_signal(signal.SIGTERM)
            out, _ = proc.communicate(timeout=30)
            reports[role] = json.loads(out.strip().splitlines()[-1])
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    wall_ms = 1e3 * sim_report["wall_s"] / ticks
    names = {"gait": "gait_state_machine", **{m: f"{m}_controller" for m in MODULES}}
    cpu = {names.get(r, r): round(1e3 * rep["cpu_s"] / ticks, 3) for r, rep in reports.items()}
    return {
        "ticks": ticks,
        "recorder": recorder,
        "wall_ms_per_tick": round(wall_ms, 3),
        "real_time_factor": round(1e3 * TICK_DT / wall_ms, 2),
        "cpu_ms_per_tick": cpu,
        "cpu_ms_per_tick_total": round(sum(cpu.values()), 3),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="lockstep_floor", description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=3000, help="ticks to run (default 3000, 30 s of sim time)")
    p.add_argument("--no-recorder", dest="recorder", action="store_false", help="without the raw recorder")
    p.add_argument("--recorder", dest="recorder", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--role", help=argparse.SUPPRESS)  # a child process of the model
    p.set_defaults(recorder=True)
    args = p.parse_args(argv)
    if args.ticks < 1:
        p.error(f"--ticks {args.ticks}: out of range, valid range [1, inf)")
    if args.role:
        _child(args.role, args.ticks, args.recorder)
        return 0
    print(json.dumps(run_floor(args.ticks, args.recorder)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
