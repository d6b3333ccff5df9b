"""The supervision of a mission's nodes: start the nodes (processes or composed), notice a dead one,
inject kill faults, and restart a dead node (policy ``on-failure``), then resume the gait."""

from __future__ import annotations

import dataclasses
import inspect
import signal
import threading
import time
from typing import TYPE_CHECKING, Any

from bore_bringup.graph import GAIT, MODULES, NODE_CLASSES, controller_name

if TYPE_CHECKING:
    from bore_common.faults import Fault

    from bore_bringup.runner import Bringup
from bore_bringup.processes import NodeSpec, describe_exit


class NodeDied(RuntimeError):
    def __init__(self, name: str, code: int | None, stderr: list[str], pid: int | None = None) -> None:
        self.name, self.code, self.stderr, self.pid = name, code, stderr, pid
        what = describe_exit(code) if code is not None else "raised an exception"
        super().__init__(f"node {name}" + (f" (pid {pid})" if pid else "") + f" died: {what}")


class Supervision:
    """The nodes of one mission (:class:`bore_bringup.runner.Bringup`): starts them, notices a dead
    one, injects the kill faults and restarts a dead node. It owns the faults' and the recovery's state
    (kills still to inject, what happened, restarts per node, the composed nodes); the graph it works
    on (the node processes, the recorder, the gait's services) is the mission's."""

    def __init__(self, mission: Bringup, kills: list[Fault], restart_policy: str) -> None:
        self.mission = mission
        self.restart_policy = restart_policy
        self.pending_kills = list(kills)  # kills still to inject
        self.events: list[dict[str, Any]] = []  # what happened: kills, deaths, restarts
        self.restarts: dict[str, int] = {}
        self.composed_nodes: dict[str, Any] = {}
        self._killed: set[int] = set()  # pids bringup killed on purpose
        # Kills are injected from the recorder's thread, at the first /gait/status past their
        # offset, and one at a time: the next waits until the last one's node is back.
        self._kill_lock = threading.Lock()
        self._kill_outstanding = False
        self._kills_after_tick = -1  # statuses up to this tick predate the last recovery's resume

    def start_nodes(self, names: list[str]) -> None:
        for spec in self.mission.specs:
            if spec.name not in names:
                continue
            if self.mission.composed:
                self._compose(spec)
            else:
                assert self.mission.supervisor is not None
                child = self.mission.supervisor.start(spec)
                self.mission.say(
                    f"started {spec.name:<20} pid {child.pid}: {' '.join(child.command[:1])} ..."
                )

    def _compose(self, spec: NodeSpec) -> None:
        import importlib

        from rclpy.parameter import Parameter

        module = importlib.import_module(spec.module)
        cls = getattr(module, NODE_CLASSES[spec.module])
        params = [Parameter(k, value=v) for k, v in spec.parameters.items()]
        kwargs: dict[str, Any] = {"context": self.mission.context, "parameter_overrides": params}
        if "node_name" in inspect.signature(cls.__init__).parameters:
            node = cls(spec.name, **kwargs)
        else:
            node = cls(cli_args=["--ros-args", "-r", f"__node:={spec.name}"], **kwargs)
        self.composed_nodes[spec.name] = node
        self.mission.executor.add_node(node)
        self.mission.say(f"composed {spec.name}")

    def check_nodes(self) -> None:
        if self.mission.spin_error is not None:
            import traceback

            lines = traceback.format_exception(self.mission.spin_error)
            raise NodeDied("(composed executor)", None, "".join(lines).splitlines()[-15:])
        if self.mission.supervisor is None:
            return
        for child, code in self.mission.supervisor.dead():
            raise NodeDied(child.name, code, child.stderr_tail(), child.pid)

    # ------------------------------------------------------------------ faults and recovery
    def event(self, kind: str, node: str, at: Any = None, **details: Any) -> dict[str, Any]:
        """Append an event at the recorder's newest /sim/module_positions and /clock, or at the gait
        status ``at`` when the caller has a newer one (the recorder lags the graph when it is busy)."""
        from bore_msgs.msg import ModulePositions

        pos = self.mission.recorder.latest("/sim/module_positions", ModulePositions)
        status, _ = self.mission.status()
        if at is not None:
            status, tick = at, int(at.tick)
            stamp_ns = at.header.stamp.sec * 1_000_000_000 + at.header.stamp.nanosec
        else:
            tick = int(pos.tick) if pos is not None else None
            stamp_ns = self.mission.recorder.stamp_ns
        event = {
            "event": kind,
            "node": node,
            "sim_time_s": round(stamp_ns * 1e-9, 3),
            "tick": tick,
            "gait_state": status.state_name if status is not None else None,
            "cycle": int(status.cycle) if status is not None else None,
            "wall_s": round(time.monotonic() - (self.mission.t_mission_start or self.mission.t_start), 3),
            **details,
        }
        self.events.append(event)
        return event

    def on_gait_status(self, status: Any) -> None:
        """The newest /gait/status (bringup's executor thread, a keep-last-1 reader): a kill due in a
        gait state goes at once, so it depends neither on how often the mission loop looks (a phase
        can be shorter than that loop's stalls on a loaded machine) nor on the recorder's backlog."""
        try:
            self.inject_kills(status)
        except Exception as exc:  # noqa: BLE001 - must not end the executor's spin (the services)
            self.mission.error(f"kill injection failed: {type(exc).__name__}: {exc}")

    def inject_kills(self, status: Any) -> None:
        """SIGKILL the node whose kill fault is due (at a sim time, or in a gait state).

        One kill at a time: the next is judged only after the killed node has been restarted and
        the gait resumed (:meth:`_kill_recovered`), on statuses newer than that resume, because the
        resume re-enters the state and a phase kill counts its offset from there. Kills of one
        state and cycle come in the order given, whatever their offsets."""
        with self._kill_lock:
            if not self.pending_kills or self.mission.supervisor is None or self._kill_outstanding:
                return
            sim_t = self.mission.recorder.stamp_ns * 1e-9
            fresh = status is not None and status.tick > self._kills_after_tick
            waiting: set[tuple[str, int]] = set()  # phases with an earlier-listed kill still pending
            for f in list(self.pending_kills):
                if f.phase:
                    key = (f.phase, f.phase_cycle)
                    if key in waiting:
                        continue
                    waiting.add(key)
                    due = (
                        fresh
                        and status.state_name == f.phase
                        and (f.phase_cycle < 0 or status.cycle == f.phase_cycle)
                        and status.time_in_state >= f.start
                    )
                else:
                    due = sim_t >= f.start
                if not due:
                    continue
                self.pending_kills.remove(f)
                child = next((c for c in self.mission.supervisor.children if c.name == f.target), None)
                if child is None or child.poll() is not None:
                    continue
                self._killed.add(child.pid)
                self._kill_outstanding = True
                child.signal_group(signal.SIGKILL)
                event = self.event("killed", f.target, at=status, fault=f.text, pid=child.pid)
                at = event["sim_time_s"]
                self.mission.say(f"fault: killed {f.target} (pid {child.pid}) at t_sim {at:.2f} s ({f.text})")
                return

    def _kill_recovered(self) -> None:
        """The node of the last kill is back and the gait resumed: the next kill may come."""
        from bore_msgs.msg import ModulePositions

        pos = self.mission.recorder.latest("/sim/module_positions", ModulePositions)
        with self._kill_lock:
            self._kill_outstanding = False
            self._kills_after_tick = int(pos.tick) if pos is not None else self._kills_after_tick

    def supervise(self) -> None:
        """A dead node: restart it (policy on-failure, within --max-restarts) or end the mission."""
        if self.mission.supervisor is None or self.restart_policy == "never":
            self.check_nodes()
            return
        if self.mission.spin_error is not None:
            self.check_nodes()
        for child, code in self.mission.supervisor.dead():
            count = self.restarts.get(child.name, 0)
            if count >= self.mission.cfg.max_restarts:
                raise NodeDied(child.name, code, child.stderr_tail(), child.pid)
            self._recover(child, code)

    def _recover(self, child: Any, code: int) -> None:
        """Restart a dead node, wait until it rejoins, and resume the gait where it stopped."""
        from bore_control.gait import RUNNING_STATES

        name = child.name
        self.restarts[name] = self.restarts.get(name, 0) + 1
        injected = child.pid in self._killed
        assert self.mission.supervisor is not None
        self.mission.supervisor.sample_memory()
        died = self.event(
            "died",
            name,
            exit_code=code,
            injected=injected,
            stderr=[] if injected else child.stderr_tail(5),
            # the peak RSS of every node process at this moment: RSS growth over many restarts
            peak_rss_kb={c.name: sum(c.peak_kb.values()) for c in self.mission.supervisor.children},
        )
        self.mission.error(
            f"{name} (pid {child.pid}) died: {describe_exit(code)}; restarting it "
            f"({self.restarts[name]}/{self.mission.cfg.max_restarts})"
        )
        if name != GAIT:
            self.mission.error(self.mission.pause_gait())
        spec = child.spec
        if name == GAIT:
            status, _ = self.mission.status()
            if status is not None:
                state = status.resume_state_name if status.state_name == "SAFE_HOLD" else status.state_name
                if state in {s.name for s in RUNNING_STATES}:
                    params = {
                        **spec.parameters,
                        "resume_state": state,
                        "resume_cycle": int(status.cycle),
                        # no wait for this process to discover the new gait's /gait/resume service
                        "resume_when_fresh": True,
                    }
                    spec = dataclasses.replace(spec, parameters=params)
        assert self.mission.supervisor is not None
        died_tick = died["tick"] or 0
        new = self.mission.supervisor.restart(child, spec)
        self.mission.say(f"restarted {name:<20} pid {new.pid}")
        t0 = time.monotonic()
        self.mission.wait_connected("all", {s.name for s in self.mission.specs})
        t_connected = time.monotonic() - t0
        self.mission.supervisor.sample_memory()  # its Fast DDS files, to remove them should it be killed too
        if name != GAIT:
            module = next(m for m in MODULES if controller_name(m) == name)
            self._await_rejoined(module, died_tick)
        t_rejoined = time.monotonic() - t0
        # Generous: rejoins take 0.3-2.2 s (README, soak), but a loaded machine stretches start-up and
        # discovery; a restarted gait that stays unhealthy past its limit is replaced again.
        ok, message = self.mission.resume_gait(25.0 if name == GAIT else 20.0)
        self.event(
            "restarted",
            name,
            pid=new.pid,
            rejoin_wall_s=round(time.monotonic() - t0, 3),
            # where the rejoin's wall time went: the process's start-up, bringup seeing every
            # connection, the simulator taking its commands, the gait resumed
            rejoin_phases_wall_s={
                "ready": new.ready_after_s(),
                "connected": round(t_connected, 3),
                "rejoined": round(t_rejoined, 3),
            },
            resumed=ok,
            resume_message=message,
        )
        if not ok and name == GAIT and self.restarts[name] < self.mission.cfg.max_restarts:
            # A restarted gait that stays unhealthy (its inputs never become fresh) is replaced again.
            self.mission.error(
                f"restarted {name} did not resume within 25 s ({message}): restarting it again"
            )
            new.signal_group(signal.SIGKILL)
            self._killed.add(new.pid)
            try:
                new.proc.wait(timeout=5.0)
            except Exception:  # noqa: BLE001, S110 - reaped by the next restart anyway
                pass
            self._recover(new, new.poll() if new.poll() is not None else -9)
            return
        if not ok:
            raise RuntimeError(f"gait did not resume after restarting {name}: {message}")
        self.mission.say(f"{name} rejoined; gait {message}")
        if injected:
            self._kill_recovered()

    def _await_rejoined(self, module: str, died_tick: int, timeout: float = 30.0) -> None:
        """Until the simulator has taken the restarted controller's commands: a few ticks past the
        death in which the module was answered in time (the dead process cannot answer any more)."""
        from bore_msgs.msg import SimStatus

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.mission.check_stop()
            self.check_nodes()
            st = self.mission.recorder.latest("/sim/status", SimStatus)
            if (
                st is not None
                and st.tick >= died_tick + 3
                and module not in st.lost_modules
                and module not in st.timed_out_modules
            ):
                return
            self.mission.wake.wait(0.05)
        raise TimeoutError(f"/{module}/command did not rejoin the lockstep within {timeout:g} s")
