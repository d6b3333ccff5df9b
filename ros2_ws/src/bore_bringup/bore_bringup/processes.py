"""Starting, watching and stopping the node processes of the bringup. No rclpy.

Each node runs as its own process, in its own process group (its own session), through the
executable ``ros2 run`` would use: ``<prefix>/lib/<package>/<executable>`` with the prefix from the
ament index (:func:`find_executable`, the one place that decides, for the project's ``ros2`` shim
too). Before the package is installed (a source checkout on ``PYTHONPATH``) it falls back to
``python -c 'from <module> import main; main()'``. Children get ``PR_SET_PDEATHSIG`` so they die
with the bringup even if it is killed with SIGKILL, and every group is signalled on stop, so
nothing of the graph survives.
"""

from __future__ import annotations

import ctypes
import os
import re
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

_LOG_STAMP = re.compile(r"^\[\w+\] \[(\d+\.\d+)\]")  # ``[INFO] [<epoch s>] [node]: ...``
LOCALHOST_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


@dataclass
class NodeSpec:
    """One node of the graph: which executable, under which node name, with which parameters."""

    name: str  # node name (also the log file name)
    package: str
    executable: str
    module: str  # Python module with main(), the fallback before installation
    parameters: dict[str, Any] = field(default_factory=dict)
    critical: bool = True  # its death ends the mission
    command: list[str] | None = None  # explicit command (tests, wrappers); None: resolve the executable


def package_executables(package: str) -> list[Path]:
    """The executable files under ``<prefix>/lib/<package>``, the ament index's prefix of ``package``.

    This is where ``ros2 run`` looks (ros2pkg walks the folder); the project's ``ros2`` shim and
    :func:`resolve_executable` both ask here. Raises ament_index_python's ``PackageNotFoundError``.
    """
    from ament_index_python.packages import get_package_prefix

    libdir = Path(get_package_prefix(package)) / "lib" / package
    found: list[Path] = []
    for dirpath, _dirs, files in os.walk(libdir):
        for name in files:
            path = Path(dirpath) / name
            if os.access(path, os.X_OK):
                found.append(path)
    return sorted(found)


def find_executable(package: str, executable: str) -> list[Path]:
    """Every executable named ``executable`` of ``package`` (``ros2 run`` needs exactly one)."""
    return [p for p in package_executables(package) if p.name == executable]


def resolve_executable(package: str, executable: str, module: str | None = None) -> list[str]:
    """The command that starts ``executable`` of ``package``, as ``ros2 run`` resolves it.

    The one match of :func:`find_executable`; when the package is not installed (or has no such
    executable) and ``module`` is given, the module's ``main`` is run with this interpreter instead.
    """
    try:
        from ament_index_python.packages import PackageNotFoundError

        try:
            candidates = find_executable(package, executable)
        except PackageNotFoundError:
            candidates = []  # not installed: fall back to the module
        if len(candidates) == 1:
            return [str(candidates[0])]
        if len(candidates) > 1:
            raise FileNotFoundError(
                f"executable {executable!r} of package {package!r} is ambiguous: "
                + ", ".join(map(str, candidates))
            )
    except ImportError:
        pass
    if module is None:
        raise FileNotFoundError(
            f"executable {executable!r} of package {package!r} not found in the ament index"
        )
    return [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())"]


def format_parameter(value: Any) -> str:
    """A parameter value as ``-p name:=value`` expects it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in ".eEn") else text + ".0"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_parameter(v) for v in value) + "]"
    if isinstance(value, str) and (not value or any(c in value for c in ":@;#,[]{}'\" ")):
        return "'" + value.replace("'", "''") + "'"  # a YAML string, whatever it holds
    return str(value)


def ros_arguments(name: str, parameters: Mapping[str, Any]) -> list[str]:
    args = ["--ros-args", "-r", f"__node:={name}"]
    for key, value in parameters.items():
        args += ["-p", f"{key}:={format_parameter(value)}"]
    return args


def child_environment(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of every started process: loopback discovery unless the user set it."""
    env = dict(os.environ if base is None else base)
    for key, value in LOCALHOST_ENV.items():
        env.setdefault(key, value)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _set_parent_death_signal() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001, S110 - best effort (non-Linux)
        pass


def tail(path: Path, lines: int = 15) -> list[str]:
    try:
        with open(path, errors="replace") as f:
            return [line.rstrip("\n") for line in deque(f, maxlen=lines)]
    except OSError:
        return []


def process_tree(pid: int) -> list[int]:
    """``pid`` and all of its descendants (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
            ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, []))
    return out


def cpu_seconds(pid: int | str = "self") -> float:
    """User + system CPU time of one process so far, s (0 if it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def vm_hwm_kb(pid: int | str = "self") -> int:
    """Peak resident set size of one process, kB (0 if it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


class Child:
    """A started node process."""

    def __init__(
        self, spec: NodeSpec, command: list[str], log_dir: Path, env: Mapping[str, str], instance: int = 0
    ) -> None:
        self.spec = spec
        self.command = command
        self.instance = instance  # 0: first start, n: n-th restart (its own log files)
        stem = spec.name if instance == 0 else f"{spec.name}.restart{instance}"
        self.stdout_path = log_dir / f"{stem}.stdout.log"
        self.stderr_path = log_dir / f"{stem}.stderr.log"
        self._out = open(self.stdout_path, "wb")  # noqa: SIM115 - open for the child's lifetime
        self._err = open(self.stderr_path, "wb")  # noqa: SIM115
        self.proc = subprocess.Popen(
            command,
            env=dict(env),
            stdout=self._out,
            stderr=self._err,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=_set_parent_death_signal,  # noqa: PLW1509 - only calls prctl, async-signal safe
        )
        self.started = time.monotonic()
        self.started_epoch = time.time()  # the clock of the ROS log lines
        self.peak_kb: dict[int, int] = {}
        self.cpu_s: dict[int, float] = {}
        self.shm_files: set[str] = set()  # Fast DDS files in /dev/shm its processes mapped

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def sample_memory(self) -> None:
        if self.proc.poll() is not None:
            return
        from bore_bringup.shm import mapped_fastdds_files

        for pid in process_tree(self.proc.pid):
            self.peak_kb[pid] = max(self.peak_kb.get(pid, 0), vm_hwm_kb(pid))
            self.cpu_s[pid] = max(self.cpu_s.get(pid, 0.0), cpu_seconds(pid))
            self.shm_files |= mapped_fastdds_files(pid)

    def remove_shm_zombies(self, ports: bool = True) -> list[str]:
        """Remove the Fast DDS segments (and ports) it mapped whose owner is gone (a SIGKILLed
        participant cannot remove its own); returns their names. Ports only once the whole graph
        is stopped (:func:`bore_bringup.shm.remove_zombies` says why)."""
        from bore_bringup.shm import remove_zombies

        return remove_zombies(self.shm_files, ports=ports)

    def signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def ready_after_s(self) -> float | None:
        """Wall seconds from its start to the first log line saying ``ready`` (None: none yet):
        the process's own start-up, apart from the graph's discovery of it."""
        self._err.flush()
        try:
            with open(self.stderr_path, errors="replace") as f:
                for line in f:
                    m = _LOG_STAMP.match(line)
                    if m and " ready" in line:
                        return round(float(m.group(1)) - self.started_epoch, 3)
        except OSError:
            pass
        return None

    def stderr_tail(self, lines: int = 15) -> list[str]:
        self._err.flush()
        return tail(self.stderr_path, lines)

    def close_logs(self) -> None:
        for f in (self._out, self._err):
            try:
                f.close()
            except OSError:
                pass


def describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name} (exit code {code})"
        except ValueError:
            return f"killed by signal {-code} (exit code {code})"
    return f"exit code {code}"


class Supervisor:
    """Starts node processes and stops all of them, whatever happens."""

    def __init__(self, log_dir: str | Path, env: Mapping[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = child_environment(env)
        self.children: list[Child] = []
        self.retired: list[Child] = []  # children that died and were restarted (kept for accounting)
        self.removed_shm: list[str] = []  # zombie Fast DDS files of dead children, removed
        from bore_bringup.port_keeper import PortKeeper
        from bore_bringup.shm import PortHold

        # The ports of killed children: taken over by placeholders until their peers forget them
        # (port_keeper.py); held by their lock files only when that fails.
        self.port_keeper = PortKeeper(int(self.env.get("ROS_DOMAIN_ID", "0") or 0), env=self.env)
        self.port_hold = PortHold()
        self.held_ports: list[str] = []

    def start(self, spec: NodeSpec, extra_args: Sequence[str] = (), instance: int = 0) -> Child:
        if spec.command is not None:
            command = list(spec.command)
        else:
            command = resolve_executable(spec.package, spec.executable, spec.module)
        command = command + list(extra_args) + ros_arguments(spec.name, spec.parameters)
        child = Child(spec, command, self.log_dir, self.env, instance)
        self.children.append(child)
        return child

    def restart(self, child: Child, spec: NodeSpec | None = None) -> Child:
        """Start ``child``'s node again (with ``spec``, e.g. resume parameters), after it exited."""
        child.signal_group(signal.SIGKILL)  # whatever is left of its group
        try:
            child.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            pass
        child.close_logs()
        self.children.remove(child)
        self.retired.append(child)
        self.removed_shm += child.remove_shm_zombies(ports=False)
        try:
            self.held_ports += self.port_keeper.take_over(child.shm_files)
        except Exception:  # noqa: BLE001 - no placeholder possible (no ROS here): hold the locks
            self.held_ports += self.port_hold.hold(child.shm_files)
        return self.start(spec if spec is not None else child.spec, instance=child.instance + 1)

    def dead(self) -> list[tuple[Child, int]]:
        """Children that have exited, with their exit codes."""
        return [(c, code) for c in self.children if (code := c.poll()) is not None]

    def alive(self) -> list[Child]:
        return [c for c in self.children if c.poll() is None]

    def sample_memory(self) -> None:
        for c in self.children:
            c.sample_memory()

    def peak_rss_kb(self) -> int:
        """Sum over every process started (and their children) of its peak resident set."""
        return sum(sum(c.peak_kb.values()) for c in self.children)

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system) of every child, as last sampled."""
        out: dict[str, float] = {}
        for c in self.retired + self.children:
            out[c.name] = round(out.get(c.name, 0.0) + sum(c.cpu_s.values()), 2)
        return out

    def pids(self) -> list[int]:
        return [c.pid for c in self.children]

    def stop_all(self, grace: float = 5.0) -> dict[str, int | None]:
        """SIGINT every group, then SIGTERM, then SIGKILL; returns each child's exit code."""
        self.sample_memory()
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            running = self.alive()
            if not running:
                break
            for c in running:
                c.signal_group(sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(c.poll() is None for c in running):
                time.sleep(0.02)
        for c in self.children:
            # The leader is gone; make sure nothing else of its group survives it.
            c.signal_group(signal.SIGKILL)
            try:
                c.proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
            c.close_logs()
        self.port_keeper.release()  # no node runs any more: the ports can go with the rest
        self.port_hold.release()
        for c in self.children + self.retired:
            self.removed_shm += c.remove_shm_zombies()
        return {c.name: c.poll() for c in self.children}

    def remove_leftovers(self, names: Iterable[str] = ()) -> list[str]:
        """After the supervising process's own participant is gone: remove the zombies among the
        files any child mapped and ``names`` (that process's own). Its ports outlive it when a
        SIGKILLed child had them open (the count of their users never drops to zero)."""
        from bore_bringup.shm import remove_zombies

        removed = remove_zombies(set(self.shm_files()) | set(names))
        self.removed_shm += removed
        return removed

    def shm_files(self) -> list[str]:
        """Every Fast DDS file in /dev/shm any child mapped."""
        return sorted(set().union(*(c.shm_files for c in self.children + self.retired)))

    def leaked_shm(self) -> list[str]:
        """Fast DDS files any child mapped that are still there with their owner gone."""
        from bore_bringup.shm import zombies

        return zombies(self.shm_files())
