"""Shared test fixtures: an isolated ROS domain per test session and process spawning with cleanup."""

from __future__ import annotations

import faulthandler
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]


def _worker_index() -> int | None:
    """The pytest-xdist worker this process is (gw0 -> 0, ...); None outside xdist."""
    name = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(name[2:]) if name.startswith("gw") and name[2:].isdigit() else None


def _test_domain() -> str:
    """This process's ROS domain: the session's, or under pytest-xdist one per worker.

    ``BORE_TEST_DOMAIN_ID`` is the session's (picked from the pid when unset, so parallel runs
    differ); worker n of pytest-xdist takes the n-th of ``BORE_TEST_WORKER_DOMAIN_IDS``
    (comma-separated) or else the session's + n, so the workers' graphs never mix.
    """
    base = os.environ.get("BORE_TEST_DOMAIN_ID")
    if base is None:
        # Domain ids 0..101 are valid everywhere; the workers' ids stay below 102.
        base = str(10 + os.getpid() % 80)
    worker = _worker_index()
    if worker is None:
        return base
    listed = [d.strip() for d in os.environ.get("BORE_TEST_WORKER_DOMAIN_IDS", "").split(",") if d.strip()]
    return listed[worker] if worker < len(listed) else str(int(base) + worker)


# Every test process stays on loopback and on a domain no other run uses.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ["BORE_TEST_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"] = _test_domain()
# Inherited by every process a test starts; what the leak check below looks for. Set by each
# pytest process for itself, so a worker's check never takes another worker for a leak.
os.environ["BORE_TEST_SESSION"] = str(os.getpid())


#: The kinds of test, lightest first; each test carries at least one, and its heaviest is its kind.
#: ``make test-fast`` runs the unit tests only (``-m "not mission and not ros and not e2e"``).
TEST_KINDS = {
    "unit": "pure Python in the test process: no child process, no mission, no ROS (under a second each; "
    "the set of `make test-fast`)",
    "mission": "in-process missions (the core loop without ROS), child processes without ROS, and other "
    "work of seconds (long physics runs, property tests of many examples, figures)",
    "ros": "starts ROS nodes or processes, or joins a ROS graph (rclpy, the ros2 command line)",
    "e2e": "runs whole missions through the bringup, every node its own process",
}

#: The only skips a run may have, by reason (what ``pytest.skip`` was given): things that are not
#: pinned in requirements/ and not on every machine. Any other skip fails the run (a pinned
#: dependency that is missing is a broken install, not a reason to run fewer tests).
EXPECTED_SKIPS = {
    "ROS from /opt/ros/jazzy: no wheels, no bootstrapper": "the wheel bootstrapper exists only in a "
    "wheel install of ROS (scripts/setup.sh's default); an /opt/ros/jazzy install has none",
}

#: A unit test longer than this (s) is listed at the end of the run, to be given a heavier kind.
UNIT_BUDGET_S = 1.0


def pytest_configure(config: pytest.Config) -> None:
    for name, text in TEST_KINDS.items():
        config.addinivalue_line("markers", f"{name}: {text}")


def kind_of(item: pytest.Item) -> str:
    """A test's heaviest kind marker."""
    return [k for k in TEST_KINDS if item.get_closest_marker(k)][-1]


class _UnitGuard:
    """What a unit test must not do: start a child process or run an in-process mission."""

    def __init__(self, nodeid: str) -> None:
        self.nodeid = nodeid

    def refuse(self, what: str) -> Exception:
        return AssertionError(
            f"{self.nodeid} is marked unit but {what}: give it the kind `mission`, `ros` or `e2e` "
            "(tests/conftest.py, TEST_KINDS)"
        )


def _hold_to_unit(item: pytest.Item) -> pytest.MonkeyPatch:
    """Make a child process or an in-process mission raise in a unit test (and in the module
    fixtures it sets up): a test doing either has the wrong kind."""
    patches = pytest.MonkeyPatch()
    guard = _UnitGuard(item.nodeid)
    real_init = subprocess.Popen.__init__

    def no_process(self: subprocess.Popen, *args: Any, **kwargs: Any) -> None:
        # A library's own helper (matplotlib's fc-list on its first import) is no process of the test:
        # refused are the ones started from a test or from the project's packages.
        frame = sys._getframe(1)
        while frame is not None and frame.f_code.co_filename == subprocess.__file__:
            frame = frame.f_back
        origin = frame.f_code.co_filename if frame is not None else ""
        if origin.startswith(str(REPO / "tests")) or "/bore_" in origin:
            raise guard.refuse(f"starts a child process ({args[0] if args else kwargs.get('args')!r})")
        real_init(self, *args, **kwargs)

    patches.setattr(subprocess.Popen, "__init__", no_process)
    try:
        from bore_bringup import inprocess
    except ImportError:  # the workspace is not built: the test fails on its own imports
        return patches

    def no_mission(*args: Any, **kwargs: Any) -> Any:
        raise guard.refuse("runs an in-process mission (bore_bringup.inprocess.run_mission)")

    real = inprocess.run_mission
    patches.setattr(inprocess, "run_mission", no_mission)
    module = getattr(item, "module", None)
    if getattr(module, "run_mission", None) is real:  # imported by name at the module's top
        patches.setattr(module, "run_mission", no_mission)
    return patches


_unit_patches: pytest.MonkeyPatch | None = None


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_setup(item: pytest.Item):
    global _unit_patches
    if kind_of(item) == "unit":
        _unit_patches = _hold_to_unit(item)
    yield


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None):
    global _unit_patches
    yield
    if _unit_patches is not None:
        _unit_patches.undo()
        _unit_patches = None


#: The whole-mission test files (bringup missions through the graph, each ~1.5 cores while it runs),
#: in the order they run. Under ``make test`` (``--dist loadfile``, :func:`pytest_xdist_make_scheduler`)
#: they are one work unit, handed out first: one worker runs the missions one after the other while
#: the other worker takes the remaining files, each file on one worker (its module fixtures run once).
#: Two graph missions at once on this 2-core machine cost far more than in turn: the two fault
#: missions took 192 s of wall and 369 s of CPU side by side, 153 s and 238 s one after the other.
MISSION_FILES = (
    "test_bringup_e2e.py",
    "test_faults_e2e.py",
    "test_bringup_one_cycle_e2e.py",
    "test_own_controller_e2e.py",
    "test_steer_graph_e2e.py",
    "test_outside_kill_e2e.py",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Refuse a test without a kind (`make test-fast` would silently leave it out or take it in),
    and put the mission files first, in their order."""
    unmarked = [i.nodeid for i in items if not any(i.get_closest_marker(name) for name in TEST_KINDS)]
    if unmarked:
        raise pytest.UsageError(
            "tests without a kind marker (" + ", ".join(TEST_KINDS) + "):\n  " + "\n  ".join(unmarked)
        )
    rank = {name: i for i, name in enumerate(MISSION_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order otherwise


@pytest.hookimpl(optionalhook=True)  # without pytest-xdist (-p no:xdist) there is no such hook
def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """``--dist loadfile`` with the :data:`MISSION_FILES` as one work unit (pytest-xdist's own
    ``loadgroup`` would do it with marks, but it does not group under pytest 9.2: xdist issue 1386)."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class MissionsInTurn(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            path = nodeid.split("::", 1)[0]
            return "graph-missions" if Path(path).name in MISSION_FILES else path

    return MissionsInTurn(config, log)


def _run_once_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The session's temporary root, the same for every pytest-xdist worker."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if _worker_index() is not None else base  # workers' temp dirs share a parent


def run_once_folder(tmp_path_factory: pytest.TempPathFactory, name: str) -> Path:
    """The folder :func:`run_once` gave ``produce`` for ``name`` (call it after run_once)."""
    return _run_once_root(tmp_path_factory) / f"run-once-{name}"


def run_once(tmp_path_factory: pytest.TempPathFactory, name: str, produce: Callable[[Path], dict]) -> dict:
    """``produce(folder)`` once per test session, also across pytest-xdist workers.

    Its result (JSON) and folder are kept in the session's temporary root; a worker that asks while
    another one produces waits for it (a file lock). A failed ``produce`` leaves nothing, so the next
    asker tries again and fails with its own error.
    """
    import fcntl
    import json

    root = _run_once_root(tmp_path_factory)
    result = root / f"run-once-{name}.json"
    with open(root / f"run-once-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if result.exists():
            return json.loads(result.read_text())
        folder = root / f"run-once-{name}"
        folder.mkdir(exist_ok=True)
        value = produce(folder)
        result.write_text(json.dumps(value))
        return value


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for child processes: this session's domain, loopback discovery, unbuffered output."""
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Spawned:
    """A child process started in its own process group, with its output captured to a file."""

    def __init__(self, args: list[str], env: dict[str, str], log: Path) -> None:
        self.args = args
        self.log_path = log
        self._log = open(log, "wb")
        self.proc = subprocess.Popen(
            args, env=env, stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True
        )

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    def wait_for_output(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if self.proc.poll() is not None:
                return text in self.output()
            time.sleep(0.05)
        return False

    def signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT, then SIGTERM, then SIGKILL the whole process group."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                continue
            # The leader is gone; make sure no child of the group survives it.
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            break
        self._log.close()


def _spawner(env: dict[str, str], logs: Path) -> Iterator[Callable[..., Spawned]]:
    started: list[Spawned] = []

    def _spawn(*args: str, env: dict[str, str] | None = None, name: str | None = None) -> Spawned:
        label = name or Path(args[0]).name
        proc = Spawned(list(args), env or default_env, logs / f"{label}-{len(started)}.log")
        started.append(proc)
        return proc

    default_env = env
    yield _spawn
    for proc in reversed(started):
        proc.stop()


@pytest.fixture
def spawn(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Callable[..., Spawned]]:
    """Start processes for a test; every one (and its children) is killed at teardown."""
    yield from _spawner(ros_env, tmp_path)


@pytest.fixture(scope="module")
def module_spawn(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Callable[..., Spawned]]:
    """:func:`spawn` for processes that the tests of a module share (ones they only read from)."""
    yield from _spawner(dict(os.environ, PYTHONUNBUFFERED="1"), tmp_path_factory.mktemp("shared"))


@pytest.fixture
def python_exe() -> str:
    return sys.executable


def _ancestors() -> set[int]:
    pids, pid = set(), os.getpid()
    while pid > 1:
        pids.add(pid)
        try:
            pid = int((Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            break
    return pids


def _leaked_processes() -> list[str]:
    """Live processes carrying this pytest process's BORE_TEST_SESSION: started by a test, not stopped."""
    marker = f"BORE_TEST_SESSION={os.environ['BORE_TEST_SESSION']}".encode()
    mine = _ancestors()
    leaked = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) in mine:
            continue
        try:
            if marker not in (entry / "environ").read_bytes().split(b"\0"):
                continue
            if (entry / "stat").read_text().rsplit(")", 1)[1].split()[0] in ("Z", "X"):
                continue
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            leaked.append(f"{entry.name}: {cmdline.strip()}")
        except (OSError, ValueError, IndexError):
            continue
    return leaked


_skips: dict[str, str] = {}  # nodeid -> reason, of the run's skipped tests
_slow_units: dict[str, float] = {}  # nodeid -> s, unit tests over UNIT_BUDGET_S


def _skip_reason(report: pytest.TestReport) -> str:
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, (tuple, list)) else str(longrepr)
    return reason.removeprefix("Skipped: ")


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Collect the skips and the slow unit tests (under pytest-xdist the controller gets every
    worker's reports: it is the one that judges, in :func:`pytest_sessionfinish`)."""
    if report.skipped and not hasattr(report, "wasxfail"):
        _skips[report.nodeid] = _skip_reason(report)
    if report.when == "call" and "unit" in report.keywords and report.duration > UNIT_BUDGET_S:
        if not any(k in report.keywords for k in ("mission", "ros", "e2e")):
            _slow_units[report.nodeid] = report.duration


def _unexpected_skips() -> dict[str, str]:
    return {nodeid: reason for nodeid, reason in _skips.items() if reason not in EXPECTED_SKIPS}


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    """The skip count (and every unexpected skip), and the unit tests that took over their budget."""
    if hasattr(config, "workerinput"):
        return
    unexpected = _unexpected_skips()
    terminalreporter.write_line(
        f"skipped: {len(_skips)} ({len(_skips) - len(unexpected)} expected: tests/conftest.py EXPECTED_SKIPS)"
    )
    if unexpected:
        terminalreporter.write_line(
            "UNEXPECTED SKIPS (a pinned dependency or a built part missing?):", red=True
        )
        for nodeid, reason in sorted(unexpected.items()):
            terminalreporter.write_line(f"  {nodeid}: {reason}", red=True)
    if _slow_units:
        terminalreporter.write_line(
            f"unit tests over {UNIT_BUDGET_S:g} s (wall time, on this machine's load; a heavier kind?):"
        )
        for nodeid, seconds in sorted(_slow_units.items(), key=lambda kv: -kv[1]):
            terminalreporter.write_line(f"  {seconds:6.2f} s  {nodeid}")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the run on a skip not in :data:`EXPECTED_SKIPS`, and if a test left a process running
    (the spawn fixture should have stopped it)."""
    if not hasattr(session.config, "workerinput") and _unexpected_skips():
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    if session.config.pluginmanager.hasplugin("dsession"):
        return  # the pytest-xdist controller runs no test; each worker checks its own
    deadline = time.monotonic() + 5.0
    leaked = _leaked_processes()
    while leaked and time.monotonic() < deadline:
        time.sleep(0.2)
        leaked = _leaked_processes()
    if leaked:
        print("\nprocesses left running by the tests (now killed):\n  " + "\n  ".join(leaked))
        for row in leaked:
            try:
                os.kill(int(row.split(":", 1)[0]), signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


#: How long past ``--timeout`` a test may run before the watchdog ends the session. pytest-timeout's
#: default method raises from a SIGALRM handler, which runs only between bytecodes: a main thread
#: blocked inside a C call (a DDS participant being created or deleted) never sees it, and the run
#: would hang until CI's own limit.
WATCHDOG_GRACE_S = float(os.environ.get("BORE_TEST_WATCHDOG_GRACE_S", "60"))


class _Watchdog:
    """Ends a run whose current test outlives its timeout: prints every thread's stack and the test,
    kills the processes the tests started, and exits with 3."""

    def __init__(self, limit_s: float, config: pytest.Config) -> None:
        self.limit_s = limit_s
        self.config = config
        self.nodeid: str | None = None
        self.started = 0.0
        self._lock = threading.Lock()
        threading.Thread(target=self._watch, name="test-watchdog", daemon=True).start()

    def begin(self, nodeid: str) -> None:
        with self._lock:
            self.nodeid, self.started = nodeid, time.monotonic()

    def end(self) -> None:
        with self._lock:
            self.nodeid = None

    def _watch(self) -> None:
        while True:
            time.sleep(2.0)
            with self._lock:
                nodeid, elapsed = self.nodeid, time.monotonic() - self.started
            if nodeid is None or elapsed < self.limit_s:
                continue
            capture = self.config.pluginmanager.getplugin("capturemanager")
            if capture is not None:
                capture.suspend_global_capture(in_=False)  # else the report dies with the process
            err = sys.__stderr__
            err.write(f"\n\nwatchdog: {nodeid} still running after {elapsed:.0f} s; stacks:\n")
            err.flush()
            faulthandler.dump_traceback(file=err, all_threads=True)
            for row in _leaked_processes():
                err.write(f"watchdog: killing {row}\n")
                try:
                    os.kill(int(row.split(":", 1)[0]), signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            err.flush()
            os._exit(3)


_watchdog: _Watchdog | None = None


def pytest_sessionstart(session: pytest.Session) -> None:
    """Start the watchdog (when a per-test timeout is set), and remove the Fast DDS shared-memory
    files that no live participant holds: a killed run's ports would otherwise be reopened by this
    session's participants, which take the same port numbers on the same domain."""
    global _watchdog
    timeout = float(session.config.getoption("timeout", None) or 0)
    if timeout > 0 and _watchdog is None:
        _watchdog = _Watchdog(timeout + WATCHDOG_GRACE_S, session.config)
    _remove_dead_fastdds_files()


def _remove_dead_fastdds_files() -> None:
    try:
        from bore_bringup.shm import SHM_DIR, remove_zombies, zombies
    except ImportError:  # the workspace is not built: no ROS test will run either
        return
    if not SHM_DIR.is_dir():
        return
    names = [p.name for p in SHM_DIR.iterdir() if p.name.startswith("fastrtps_")]
    names = [n for n in names if not n.endswith("_el")]
    dead = set(zombies(names))
    # A dead participant's port must stay while another graph of this machine runs (shm.py says why).
    remove_zombies(names, ports=not (set(names) - dead))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    if _watchdog is not None:
        _watchdog.begin(item.nodeid)
    try:
        yield
    finally:
        if _watchdog is not None:
            _watchdog.end()


# The bringup missions that several tests read (tests/bringup_missions.py): each once per session.
@pytest.fixture(scope="session")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess, dict]:
    """The paper's default mission through the graph (3 cycles)."""
    from bringup_missions import bringup_mission

    return bringup_mission(tmp_path_factory, "default_mission")


@pytest.fixture(scope="session")
def composed_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess, dict]:
    """The 1-cycle mission with every node in one process (one executor), over ROS topics."""
    from bringup_missions import bringup_mission

    return bringup_mission(tmp_path_factory, "composed_mission")


def _inprocess_summary(tmp_path_factory: pytest.TempPathFactory, name: str, **overrides: Any) -> dict:
    """The summary of an in-process mission (``run_mission(**overrides)``), run once per session
    across pytest-xdist workers (:func:`run_once`; as JSON, like a graph run's summary.json)."""

    def produce(_folder: Path) -> dict:
        from bore_bringup.inprocess import run_mission
        from bore_bringup.summary import mission_summary

        res = run_mission(**overrides)
        robot, gains = res.parameters
        import numpy as np

        # the per-tick module positions beside it, for the tests that compare trajectories
        tracks = {m: np.asarray(track) for m, track in res.record.positions.items()}
        np.savez(_folder / "positions.npz", ticks=np.asarray(res.ticks), **tracks)
        return mission_summary(res.record, robot, gains, cycles_target=gains.gait.cycles)

    return run_once(tmp_path_factory, name, produce)


@pytest.fixture(scope="session")
def inprocess_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The fault-free 1-cycle mission of the in-process loop (the same computation as the lockstep
    graph, without middleware): the first cycle of the default graph mission, the control-rate
    convergence."""
    return _inprocess_summary(tmp_path_factory, "inprocess-1-cycle", cycles=1)


@pytest.fixture(scope="session")
def inprocess_quick_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The fault-free quick cycle (bringup_missions.QUICK_CYCLE) of the in-process loop: the
    reference of the composed graph, the fault missions, the simulation services and the own
    controller."""
    from bringup_missions import QUICK_FEED_RATE

    return _inprocess_summary(tmp_path_factory, "inprocess-quick-cycle", cycles=1, feed_rate=QUICK_FEED_RATE)


@pytest.fixture(scope="session")
def inprocess_quick_load_aware_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The quick cycle of the in-process loop with the load-aware gait."""
    from bringup_missions import QUICK_FEED_RATE

    return _inprocess_summary(
        tmp_path_factory,
        "inprocess-quick-cycle-load-aware",
        cycles=1,
        feed_rate=QUICK_FEED_RATE,
        gait_mode="load-aware",
    )


@pytest.fixture(scope="session")
def inprocess_default_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The default mission (gains.yaml's cycles) of the in-process loop: the reference of
    ``default_run``."""
    return _inprocess_summary(tmp_path_factory, "inprocess-default")


@pytest.fixture(scope="session")
def inprocess_default_positions(
    tmp_path_factory: pytest.TempPathFactory, inprocess_default_summary: dict
) -> dict[str, Any]:
    """Every module's position (m) on every tick of the in-process default mission, and ``ticks``."""
    return _positions(tmp_path_factory, "inprocess-default")


@pytest.fixture(scope="session")
def inprocess_quick_positions(
    tmp_path_factory: pytest.TempPathFactory, inprocess_quick_summary: dict
) -> dict[str, Any]:
    """Every module's position (m) on every tick of the in-process quick cycle, and ``ticks``."""
    return _positions(tmp_path_factory, "inprocess-quick-cycle")


def _positions(tmp_path_factory: pytest.TempPathFactory, name: str) -> dict[str, Any]:
    import numpy as np

    with np.load(run_once_folder(tmp_path_factory, name) / "positions.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="session")
def inprocess_steered_quick_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The steered quick cycle (bringup_missions.STEER_OPTIONS) through the in-process command with its
    figures, once per session: the reference of the steered graph mission and the command's own test.
    {"out": its folder, "returncode", "stderr"}."""
    from bringup_missions import QUICK_CYCLE, STEER_OPTIONS

    def produce(folder: Path) -> dict:
        out = folder / "run"
        command = [sys.executable, "-m", "bore_bringup.inprocess", "--out", str(out), *QUICK_CYCLE]
        proc = subprocess.run(
            [*command, *STEER_OPTIONS, "--plots", "--quiet"], capture_output=True, text=True, timeout=900
        )
        return {"out": str(out), "returncode": proc.returncode, "stderr": proc.stderr[-3000:]}

    return run_once(tmp_path_factory, "inprocess-steered-quick-cli", produce)


@pytest.fixture(scope="session")
def inprocess_load_aware_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The fault-free 1-cycle mission of the in-process loop with the load-aware gait."""
    return _inprocess_summary(
        tmp_path_factory, "inprocess-1-cycle-load-aware", cycles=1, gait_mode="load-aware"
    )


def ros_init() -> None:
    """rclpy.init() of the default context, also after it was shut down without being reset.

    rclpy's signal handler shuts the default context down but leaves it in place, after which
    ``rclpy.init()`` raises "Context.init() must only be called once" for every later test module
    of the session; a fresh default context is taken then.
    """
    import rclpy
    from rclpy.utilities import get_default_context

    try:
        rclpy.init()
    except RuntimeError:
        get_default_context(shutting_down=True)  # drop the spent context; the next call makes a new one
        rclpy.init()
