"""The mission runner: start the graph in order, watch the mission until DONE (or a stop), recover
from a stale hold, and shut everything down; its nodes' supervision and its report are collaborators
(:class:`~bore_bringup.supervisor.Supervision`, :class:`~bore_bringup.report.Report`)."""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from bore_bringup.exit_codes import (
    EXIT_ERROR,
    EXIT_NODE_DIED,
    EXIT_NOT_CONNECTED,
    EXIT_OK,
    EXIT_STOPPED,
    EXIT_WALL_TIME,
)
from bore_bringup.graph import GAIT, MODULES, SIMULATOR, missing_connections, node_specs
from bore_bringup.options import MissionConfig
from bore_bringup.processes import Supervisor, cpu_seconds, vm_hwm_kb
from bore_bringup.report import Report
from bore_bringup.supervisor import NodeDied, Supervision


class GraphBusy(RuntimeError):
    """Nodes of our names already exist on this ROS domain."""


class Bringup:
    """One mission: start, connect, run, stop, summarise. Use :meth:`run`.

    Its nodes are :attr:`supervision`'s (start, kill faults, restarts), its report :attr:`report`'s;
    the graph's side of this process (the recorder, the gait's and the simulator's services, the
    executor) and the mission's clock are its own."""

    def __init__(
        self,
        cfg: MissionConfig,
        out_dir: Path,
        *,
        composed: bool = False,
        quiet: bool = False,
        max_wall_time: float | None = None,
        connect_timeout: float = 60.0,
        plots: bool = True,
        video: bool = True,
        stream: Any = None,
        foxglove_port: int | None = None,
    ) -> None:
        self.cfg = cfg
        self.foxglove_port = foxglove_port
        self.liveview: Any = None
        self.out = Path(out_dir)
        self.composed = composed
        self.quiet = quiet
        self.max_wall_time = max_wall_time
        self.connect_timeout = connect_timeout
        self.executor_kind = os.environ.get("BORE_EXECUTOR", "waitset")
        self.profile_path: Path | None = None
        self.plots = plots
        self.video = video
        self.stream = stream if stream is not None else sys.stdout
        self.specs = node_specs(cfg)
        self.stop_signal: int | None = None
        self.wake = threading.Event()
        self.supervisor: Supervisor | None = None
        self.own_shm_files: set[str] = set()  # this process's Fast DDS files, for the end
        self.recorder: Any = None
        self.control: Any = None
        self.context: Any = None
        self.executor: Any = None
        self._spin_thread: threading.Thread | None = None
        self.spin_error: BaseException | None = None
        self.t_start = time.monotonic()
        self.t_mission_start: float | None = None
        self.t_mission_end: float | None = None
        # CPU seconds per process at the mission's start and end, and this process's own peak RSS
        # and CPU once every node has stopped (the report's figures)
        self.cpu_at_start: dict[str, float] | None = None
        self.cpu_at_end: dict[str, float] | None = None
        self.own_peak_kb: int | None = None
        self.own_cpu_s: float | None = None
        self._last_progress = 0.0
        self._progress_width = 0
        self.stopped_reason = ""  # the gait's reason when it stopped the mission (EXIT_STOPPED)
        self.supervision = Supervision(
            self, [f for f in cfg.fault_list() if f.kind == "kill"], cfg.restart_policy()
        )
        self.report = Report(self)

    # ------------------------------------------------------------------ output
    def say(self, text: str) -> None:
        if not self.quiet:
            self._end_progress_line()
            print(text, file=self.stream, flush=True)

    def error(self, text: str) -> None:
        self._end_progress_line()
        print(f"bringup: {text}", file=sys.stderr, flush=True)

    def _end_progress_line(self) -> None:
        if self._progress_width:
            print(file=self.stream, flush=True)
            self._progress_width = 0

    # ------------------------------------------------------------------ signals
    def _on_signal(self, signum: int, _frame: Any) -> None:
        if self.stop_signal is None:
            self.stop_signal = signum
        self.wake.set()

    def install_signal_handlers(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, self._on_signal)

    def check_stop(self) -> None:
        if self.stop_signal is not None:
            raise KeyboardInterrupt

    # ------------------------------------------------------------------ ROS side of this process
    def _init_ros(self) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        from bore_sim.mission.recorder import BagRecorder

        # The recorder serves its subscriptions from its own thread (no executor, see
        # BagRecorder.start_take_loop); the service clients live on a small node of the executor.
        self.recorder = BagRecorder(self.out / "bag", context=self.context, discover_period=0.0)
        self.recorder.keep_latest("/gait/status")
        self.recorder.keep_latest("/sim/module_positions")
        self.recorder.keep_latest("/sim/status")
        if self.foxglove_port is not None:
            from bore_sim.mission.liveview import LiveView

            # Before the take loop starts: the latched robot model and /tf_static reach the view too.
            self.liveview = LiveView(self.foxglove_port)
            for topic in self.liveview.topics:
                self.recorder.tap(topic, self.liveview.log)
            self.say(f"Foxglove live view: ws://127.0.0.1:{self.liveview.port}")
        self.recorder.start_take_loop()
        self._next_discover = 0.0
        from rclpy.node import Node
        from std_srvs.srv import Trigger

        self._trigger = Trigger
        self.control = Node("bringup", context=self.context, start_parameter_services=False)
        self.start_client = self.control.create_client(Trigger, "/gait/start")
        self.sim_start_client = self.control.create_client(Trigger, "/sim/start")
        self.pause_client = self.control.create_client(Trigger, "/gait/pause")
        self.resume_client = self.control.create_client(Trigger, "/gait/resume")
        from simulation_interfaces.srv import SetSimulationState

        self._set_sim_state = SetSimulationState
        self.sim_state_client = self.control.create_client(SetSimulationState, "/sim/set_simulation_state")
        if any(f.phase for f in self.supervision.pending_kills):
            from bore_common.qos import NEWEST_STATUS_QOS
            from bore_msgs.msg import GaitStatus

            self.control.create_subscription(
                GaitStatus, "/gait/status", self.supervision.on_gait_status, NEWEST_STATUS_QOS
            )
        self.executor = self._make_executor()
        self.executor.add_node(self.control)

    def _preflight(self, settle: float = 1.2) -> None:
        """Refuse to start next to another graph on the same ROS domain (their topics would mix)."""
        ours = {s.name for s in self.specs}
        deadline = time.monotonic() + settle
        while time.monotonic() < deadline:
            self.check_stop()
            foreign = sorted(ours & set(self.recorder.get_node_names()))
            if foreign:
                domain = os.environ.get("ROS_DOMAIN_ID", "0")
                raise GraphBusy(
                    f"another graph runs on ROS_DOMAIN_ID={domain} (nodes {', '.join(foreign)} exist): "
                    f"stop it or pick another domain with --domain-id"
                )
            self.wake.wait(0.1)

    def _discover(self) -> None:
        """Record topics that appeared since the last scan (once a second)."""
        now = time.monotonic()
        if now >= self._next_discover:
            self._next_discover = now + 1.0
            self.recorder.discover()

    def _make_executor(self) -> Any:
        # rclpy's EventsExecutor (experimental in Jazzy) was tried: service clients never saw the
        # gait's services become ready, and shutdown() blocked while spin() ran in another thread.
        if os.environ.get("BORE_EXECUTOR", "waitset") == "single":
            from rclpy.executors import SingleThreadedExecutor

            return SingleThreadedExecutor(context=self.context)
        from bore_common.wait_set_executor import WaitSetExecutor

        return WaitSetExecutor(context=self.context)

    def _spin(self) -> None:
        prof = None
        if self.profile_path is not None:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        try:
            self.executor.spin()
        except BaseException as exc:  # noqa: BLE001 - reported by the main thread
            if self.context is not None and self.context.ok():
                self.spin_error = exc
        finally:
            if prof is not None:
                prof.disable()
                prof.dump_stats(str(self.profile_path))
            self.wake.set()

    def _start_spinning(self) -> None:
        self._spin_thread = threading.Thread(target=self._spin, name="bringup-executor", daemon=True)
        self._spin_thread.start()

    # ------------------------------------------------------------------ graph
    def wait_connected(self, phase: str, names: set[str]) -> None:
        specs = [s for s in self.specs if s.name in names]
        deadline = time.monotonic() + self.connect_timeout
        missing: list[str] = ["?"]
        while time.monotonic() < deadline:
            self.check_stop()
            self.supervision.check_nodes()
            self._discover()
            missing = missing_connections(self.recorder, specs, phase)
            if phase == "gait" and not self.start_client.service_is_ready():
                missing.append("/gait/start service")
            if phase == "all" and SIMULATOR in names:
                from bore_sim.mission.recorder import KNOWN_TOPICS as known_topics

                if not self.sim_start_client.service_is_ready():
                    missing.append("/sim/start service")
                if names >= {s.name for s in self.specs}:
                    missing += [
                        f"{topic} -> recorder"
                        for topic in known_topics
                        if self.recorder.publisher_count(topic) < 1
                    ]
            if not missing:
                return
            self.wake.wait(0.05)
        raise TimeoutError(
            f"graph not connected after {self.connect_timeout:.0f} s: missing {', '.join(missing)}"
        )

    def _call(self, client: Any, timeout: float, request: Any = None) -> Any:
        future = client.call_async(self._trigger.Request() if request is None else request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            return None
        return future.result()

    def pause_gait(self) -> str:
        """Ask the gait for SAFE_HOLD; returns what happened (for the report)."""
        if self.pause_client is None or not self.pause_client.service_is_ready():
            return "gait not reachable: SAFE_HOLD not requested"
        res = self._call(self.pause_client, 2.0)
        if res is None:
            return "/gait/pause did not answer within 2 s"
        return f"/gait/pause: {'ok' if res.success else 'refused'} ({res.message})"

    # ------------------------------------------------------------------ progress
    def status(self) -> tuple[Any, Any]:
        from bore_msgs.msg import GaitStatus, ModulePositions

        return (
            self.recorder.latest("/gait/status", GaitStatus),
            self.recorder.latest("/sim/module_positions", ModulePositions),
        )

    def _progress(self, status: Any, positions: Any, x0: float | None, force: bool = False) -> None:
        now = time.monotonic()
        tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        period = 0.5 if tty else 5.0
        if self.quiet or (not force and now - self._last_progress < period):
            return
        self._last_progress = now
        sim_t = self.recorder.stamp_ns * 1e-9
        wall = now - (self.t_mission_start or now)
        rtf = sim_t / wall if wall > 0.5 else float("nan")
        state = status.state_name if status is not None else "?"
        cycle = f"{status.cycle}/{status.cycles_target}" if status is not None else "?"
        adv = (positions.bam - x0) * 1e3 if positions is not None and x0 is not None else float("nan")
        line = (
            f"t_sim {sim_t:7.2f} s | {state:<16} | cycle {cycle} | advance {adv:6.2f} mm | "
            f"wall {wall:6.1f} s | {rtf:5.1f}x real time"
        )
        if tty:
            pad = max(0, self._progress_width - len(line))
            print("\r" + line + " " * pad, end="", file=self.stream, flush=True)
            self._progress_width = len(line)
        else:
            print(line, file=self.stream, flush=True)

    # ------------------------------------------------------------------ the mission
    def _mission(self) -> int:
        from bore_control.gait import HoldCause, is_final_hold
        from bore_sim.mission.record import STATE_DONE

        t_end = None if self.max_wall_time is None else self.t_start + self.max_wall_time
        x0: float | None = None
        next_sample = 0.0
        while True:
            self.check_stop()
            self.supervision.supervise()
            self._discover()
            status, positions = self.status()
            self.supervision.inject_kills(status)
            if x0 is None and positions is not None:
                x0 = positions.bam
            if status is not None and status.state == STATE_DONE:
                self.t_mission_end = time.monotonic()
                self.cpu_at_end = self._cpu_snapshot()
                self._await_tick(status.tick + 1)
                self._progress(status, positions, x0, force=True)
                self._end_progress_line()
                return EXIT_OK
            # The gait owns its holds: it resumes a stale-input hold itself (bounded) and says when
            # a hold is final (a time limit, stale inputs beyond its policy): stop and report why.
            if status is not None and is_final_hold(status.state, status.hold_cause):
                self.t_mission_end = time.monotonic()
                self.cpu_at_end = self._cpu_snapshot()
                self._await_tick(status.tick + 1)
                self._progress(status, positions, x0, force=True)
                self._end_progress_line()
                self.stopped_reason = status.reason  # names the state or the stale input
                cause = HoldCause(status.hold_cause).name
                self.error(f"mission stopped in SAFE_HOLD ({cause}): {self.stopped_reason}")
                return EXIT_STOPPED
            sim_stop = self._simulator_stop()
            if sim_stop:
                # The simulator stopped stepping (a jam of a steered run): nothing more would move.
                self.t_mission_end = time.monotonic()
                self.cpu_at_end = self._cpu_snapshot()
                self._progress(status, positions, x0, force=True)
                self._end_progress_line()
                self.stopped_reason = sim_stop
                self.error(f"mission stopped by the simulator: {sim_stop}")
                return EXIT_STOPPED
            if self.supervisor is not None and time.monotonic() >= next_sample:
                self.supervisor.sample_memory()  # peak RSS and CPU of every node, every 2 s
                next_sample = time.monotonic() + 2.0
            self._progress(status, positions, x0)
            if t_end is not None and time.monotonic() > t_end:
                self.t_mission_end = time.monotonic()
                self._end_progress_line()
                self.error(
                    f"wall-time limit of {self.max_wall_time:g} s reached before DONE "
                    f"(state {status.state_name if status else '?'})"
                )
                return EXIT_WALL_TIME
            self.wake.wait(0.1)

    def _simulator_stop(self) -> str:
        """Why the simulator stopped stepping ('' while it steps: /sim/status.stopped_reason)."""
        if self.cfg.steer is None:  # only a steered run's simulator stops on its own (stop_on_jam)
            return ""
        from bore_msgs.msg import SimStatus

        sim = self.recorder.latest("/sim/status", SimStatus)
        return sim.stopped_reason if sim is not None else ""

    def resume_gait(self, timeout: float = 20.0) -> tuple[bool, str]:
        """/gait/resume until it succeeds (a restarted gait refuses while its inputs are stale)."""
        deadline = time.monotonic() + timeout
        message = "no answer"
        while time.monotonic() < deadline:
            self.check_stop()
            if self.resume_client.service_is_ready():
                res = self._call(self.resume_client, 2.0)
                if res is not None:
                    message = res.message
                    if res.success:
                        return True, message
                    if message.startswith("not in SAFE_HOLD"):
                        return True, message  # nothing to resume (e.g. the gait was not paused)
            self.wake.wait(0.1)
        return False, message

    def end_world(self, timeout: float = 5.0) -> str:
        """Pause the simulation, then wait until the bag holds every tick it published and each
        controller's answer to it, before any node is stopped.

        Stopping the nodes while the world runs cuts the record at a different tick on each topic:
        samples the simulator published but the recorder had not yet taken die with their writer.
        Returns what happened (for the log)."""
        from simulation_interfaces.msg import SimulationState

        client = self.sim_state_client
        if not client.service_is_ready():
            return "simulator not reachable: not paused"
        request = self._set_sim_state.Request()
        request.state.state = SimulationState.STATE_PAUSED
        if self._call(client, 2.0, request) is None:
            return "/sim/set_simulation_state did not answer within 2 s: not paused"
        counts = self.recorder.counts
        per_tick = ["/sim/module_positions", "/sim/status", "/joint_states"]
        per_tick += [f"/{m}/{kind}" for m in MODULES for kind in ("state", "command")]
        deadline = time.monotonic() + timeout
        last: list[int] = []
        stable_since = time.monotonic()
        while time.monotonic() < deadline:
            now = [counts.get(t, 0) for t in per_tick]
            if now != last:
                last, stable_since = now, time.monotonic()
            elif len(set(now)) == 1 and time.monotonic() - stable_since >= 0.3:
                # steady for 0.3 s: longer than a reliable repair (0.1 s heartbeat) or a short stall
                return f"paused at tick {now[0] - 1}, every tick recorded"
            elif time.monotonic() - stable_since >= 1.0:
                # unequal for good: ticks a restarted or lost node never answered
                return f"paused; record settled with unequal counts {dict(zip(per_tick, now, strict=False))}"
            self.wake.wait(0.01)
        counted = dict(zip(per_tick, last, strict=False))
        return f"paused; the record did not settle within {timeout:g} s: {counted}"

    def _await_tick(self, tick: int, timeout: float = 5.0) -> None:
        """Wait until the simulator's state of ``tick`` is recorded: the first tick with DONE in force
        (the summary's window ends there), whatever the mode and the scheduling."""
        from bore_msgs.msg import ModulePositions

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pos = self.recorder.latest("/sim/module_positions", ModulePositions)
            if pos is not None and pos.tick >= tick:
                return
            self.supervision.check_nodes()
            self.wake.wait(0.01)

    def run(self) -> int:
        """Run the mission; returns the process exit code."""
        self.out.mkdir(parents=True, exist_ok=True)
        code = EXIT_ERROR
        died: NodeDied | None = None
        try:
            self._init_ros()
            if not self.composed:
                self.supervisor = Supervisor(self.out / "logs")
            self._start_spinning()
            self._preflight()
            first = [SIMULATOR, GAIT]
            self.supervision.start_nodes(first)
            self.wait_connected("gait", set(first))
            res = self._call(self.start_client, 10.0)
            if res is None or not res.success:
                raise RuntimeError(f"/gait/start failed: {res.message if res is not None else 'no answer'}")
            self.say(f"gait started: {res.message}")
            self.supervision.start_nodes([s.name for s in self.specs if s.name not in first])
            self.wait_connected("all", {s.name for s in self.specs})
            res = self._call(self.sim_start_client, 10.0)
            if res is None or not res.success:
                raise RuntimeError(f"/sim/start failed: {res.message if res is not None else 'no answer'}")
            if self.supervisor is not None:
                self.supervisor.sample_memory()  # every node's Fast DDS files, known from the start
                from bore_bringup.shm import mapped_fastdds_files

                self.own_shm_files = mapped_fastdds_files(os.getpid())
            gc.collect()
            gc.freeze()  # the recorder's and the supervisor's start-up objects: out of every full collection
            self.t_mission_start = time.monotonic()
            self.cpu_at_start = self._cpu_snapshot()
            self.say(
                f"graph connected after {self.t_mission_start - self.t_start:.1f} s; running the mission "
                f"({self.cfg.clock_mode})"
            )
            code = self._mission()
            self.say(self.end_world())
        except KeyboardInterrupt:
            sig = self.stop_signal or signal.SIGINT
            self.error(f"interrupted by {signal.Signals(sig).name}: stopping every node")
            code = 128 + int(sig)
        except NodeDied as exc:
            died = exc
            self.t_mission_end = time.monotonic()
            self.error(str(exc))
            if exc.stderr:
                self.error("last stderr lines of " + exc.name + ":\n    " + "\n    ".join(exc.stderr))
            if exc.name != GAIT:
                self.error(self.pause_gait())
            code = EXIT_NODE_DIED
        except (TimeoutError, GraphBusy) as exc:
            self.error(str(exc))
            code = EXIT_NOT_CONNECTED
        except Exception as exc:  # noqa: BLE001 - reported, then everything is stopped
            import traceback

            traceback.print_exc()
            self.error(f"{type(exc).__name__}: {exc}")
            code = EXIT_ERROR
        finally:
            exit_codes = self.shutdown()
        interrupted = code >= 128
        return self.report.finish(code, died, exit_codes, write_plots=self.plots and not interrupted)

    def _cpu_snapshot(self) -> dict[str, float]:
        """CPU seconds so far of this process (recorder, services, supervisor; in composed mode every
        node) and of each live node process, for the CPU-per-tick table of the mission."""
        from bore_bringup.processes import process_tree

        snap = {"bringup": cpu_seconds()}
        if self.supervisor is not None:
            for child in self.supervisor.alive():
                snap[child.name] = sum(cpu_seconds(pid) for pid in process_tree(child.pid))
        return snap

    def shutdown(self) -> dict[str, int | None]:
        """Stop every node (processes: groups; composed: destroy) and close the bag."""
        exit_codes: dict[str, int | None] = {}
        if self.supervisor is not None:
            exit_codes = self.supervisor.stop_all()
        self.own_peak_kb = vm_hwm_kb()
        self.own_cpu_s = cpu_seconds()
        if self.executor is not None:
            try:
                self.executor.shutdown(timeout_sec=5.0)  # never block the exit on a stuck callback
            except Exception:  # noqa: BLE001, S110 - shutting down anyway
                pass
        if self.recorder is not None:
            self.recorder.stop_take_loop()
            self.recorder.close()
        if self.liveview is not None:
            try:
                self.liveview.stop()  # after the take loop: nothing logs to the channels any more
            except Exception as exc:  # noqa: BLE001 - the mission's results matter more
                self.error(f"stopping the Foxglove server: {exc}")
        if self._spin_thread is not None and self.context is not None:
            try:
                self.context.try_shutdown()
            except Exception:  # noqa: BLE001, S110
                pass
            self._spin_thread.join(timeout=5.0)
        for node in self.supervision.composed_nodes.values():
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001, S110
                pass
        for extra in (self.control, self.recorder):
            if extra is None:
                continue
            try:
                extra.destroy_node()
            except Exception:  # noqa: BLE001, S110
                pass
        if self.supervisor is not None:
            self._remove_own_shm()
        return exit_codes

    def _remove_own_shm(self) -> None:
        """Destroy this process's participant, then remove the Fast DDS files it leaves (see
        Supervisor.remove_leftovers): after a soak, the ports of bringup's own participant."""
        from bore_bringup.shm import mapped_fastdds_files

        assert self.supervisor is not None
        own = self.own_shm_files | mapped_fastdds_files(os.getpid())
        if self.context is not None:
            try:
                self.context.try_shutdown()
                self.context.destroy()
            except Exception:  # noqa: BLE001 - then its files are still held and stay
                return
        self.supervisor.remove_leftovers(own)
