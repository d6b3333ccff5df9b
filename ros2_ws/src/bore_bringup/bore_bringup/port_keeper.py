"""A SIGKILLed node's Fast DDS ports, taken over by live placeholder participants until its peers forget it.

Why (measured, docs/DESIGN.md "Fast DDS after SIGKILL"): a participant killed with SIGKILL leaves its
shared-memory ports in /dev/shm, and its peers go on writing its traffic into them until its lease
(10 s) runs out. Each new participant opens the lowest port number nobody owns, so the replacement
would open the dead one's ports, where the peers' stale state is. Two kinds of port are concerned:
the domain's user-data ports (``7400 + 250 domain + 11 + 2 participant id``) and the SHM
metatraffic ports ``fastrtps_port7000+`` (``port base - 400`` upwards), which are shared by every
domain on the machine.

Fast DDS takes a port whose owner is dead for a zombie and re-initialises it, which needs the port's
lock file. Holding that lock from the supervisor (:class:`bore_bringup.shm.PortHold`) kept the
replacement off the ports, but every participant created anywhere on the machine, on any domain
(every ``ros2`` call), then tried the held metatraffic port first and logged ``RTPS_TRANSPORT_SHM
Error ... Failed init_port fastrtps_port70NN: open_and_lock_file failed`` on its stderr, once per
held port, until the graph stopped.

Here the zombie ports are instead *taken over* by a placeholder: a hidden node in a process of its
own, created on the graph's domain before the replacement starts. Being new, it opens the lowest free
ports, which are the dead one's, with a live owner, so every later participant (the replacement,
``ros2`` calls, other graphs) skips them as it skips any port in use, silently. Where a lower port is
free, a placeholder takes that one instead: more are created until the zombies are taken, and those
that got none of them are destroyed then. The placeholders are destroyed, a normal
exit, once the dead participant's lease has run out at its peers (``keep_for``): from then on
nobody has state for those ports.

Each placeholder is a process, not a context of the supervising process: Fast DDS (2.14) deadlocked
destroying a placeholder's endpoints while it delivered their removal to another participant of the
same process (``PDP::removeWriterProxyData`` waiting on a mutex, seen in a fault mission's shut-down,
which then never ended). A participant alone in its process has no such peer.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping
from pathlib import Path

from bore_bringup.shm import _PORT, SHM_DIR, lock_owners, zombies

#: The dead participant's lease at its peers (tools/ros2cli/fastdds_discovery.xml: 10 s) and a margin.
KEEP_FOR_S = 15.0
#: Placeholders created per restart at most (each takes the lowest free ports; gaps below the
#: zombies take one each).
MAX_PLACEHOLDERS = 16
#: Rounds of take-over per restart: a metatraffic port that a participant elsewhere on the machine
#: took while the placeholders started is a zombie again if that participant has ended since.
TAKE_OVER_ROUNDS = 3


#: A placeholder's program: one participant (a hidden node, never spun) until its stdin closes.
_PLACEHOLDER_PROGRAM = """
import sys
import rclpy
rclpy.init(args=["--ros-args", "--log-level", "fatal"], domain_id=int(sys.argv[1]))
node = rclpy.create_node(sys.argv[2], start_parameter_services=False, enable_rosout=False)
print("ready", flush=True)
sys.stdin.read()
node.destroy_node()
rclpy.try_shutdown()
"""
#: Wall seconds a placeholder may take to its ready line (a loaded machine: imports, participant).
READY_TIMEOUT_S = 60.0
#: Wall seconds a placeholder may take to end once told to.
CLOSE_TIMEOUT_S = 5.0


class _Placeholder:
    """A hidden node in a process of its own: one Fast DDS participant, never spun."""

    def __init__(self, domain_id: int, index: int, env: Mapping[str, str] | None = None) -> None:
        child_env = dict(os.environ if env is None else env, ROS_DOMAIN_ID=str(domain_id))
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _PLACEHOLDER_PROGRAM, str(domain_id), f"_bore_port_keeper_{index}"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=child_env,
            start_new_session=True,  # a Ctrl-C of the supervisor's terminal is the supervisor's to handle
        )
        ready, _, _ = select.select([self.proc.stdout], [], [], READY_TIMEOUT_S)
        line = self.proc.stdout.readline() if ready else b""
        if line.strip() != b"ready":
            self.close()
            raise RuntimeError(f"port placeholder {index} did not start (pid {self.proc.pid})")

    @property
    def pid(self) -> int:
        return self.proc.pid

    def close(self) -> None:
        """End the participant normally (stdin closed); killed if it does not end in time."""
        try:
            if self.proc.stdin is not None:
                self.proc.stdin.close()
            self.proc.wait(timeout=CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        finally:
            if self.proc.stdout is not None:
                self.proc.stdout.close()


class PortKeeper:
    """Takes over the zombie ports of dead children (see the module docstring)."""

    def __init__(
        self,
        domain_id: int,
        shm_dir: Path = SHM_DIR,
        keep_for: float = KEEP_FOR_S,
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.domain_id = domain_id
        self.env = env
        self.shm_dir = shm_dir
        self.keep_for = keep_for
        self._lock = threading.Lock()
        self._kept: list[tuple[float, _Placeholder]] = []  # (release time, placeholder)
        self._count = 0
        self.taken: list[str] = []  # every port taken over
        self.owners: dict[str, set[int]] = {}  # port -> the pids that held it when taken over

    def take_over(self, names: Iterable[str]) -> list[str]:
        """Take the zombie ports among ``names``; returns those now owned by a live participant.

        Each new placeholder opens the lowest free ports: where a lower number is free (a gap left
        by a participant that ended normally) it takes that one, so the placeholders stay until the
        zombies are taken (at most ``MAX_PLACEHOLDERS``), and those that got no zombie go then. A
        metatraffic port can be taken meanwhile by a participant created elsewhere on the machine
        (every domain shares them): if that one has already ended, its port is a zombie again and is
        taken over again (``TAKE_OVER_ROUNDS``). ``owners`` keeps who held each port at the end."""
        self.expire()
        ports = [n for n in zombies(names, self.shm_dir) if _PORT.match(n)]
        taken: list[str] = []
        for _ in range(TAKE_OVER_ROUNDS):
            got = self._take_over_once(ports)
            taken += [p for p in got if p not in taken]
            ports = zombies(taken, self.shm_dir)  # taken by a participant that has ended since
            if not ports:
                break
        for port in taken:
            self.owners[port] = lock_owners(port, self.shm_dir)
        self.taken += taken
        return taken

    def _take_over_once(self, ports: list[str]) -> list[str]:
        taken: list[str] = []
        useless: list[_Placeholder] = []
        for _ in range(MAX_PLACEHOLDERS if ports else 0):
            self._count += 1
            placeholder = _Placeholder(self.domain_id, self._count, self.env)
            still = set(zombies(ports, self.shm_dir))
            now_owned = [p for p in ports if p not in still]
            if not now_owned:
                useless.append(placeholder)  # it filled a gap below the zombies
                continue
            with self._lock:
                self._kept.append((time.monotonic() + self.keep_for, placeholder))
            timer = threading.Timer(self.keep_for, self.expire)
            timer.daemon = True
            timer.start()
            taken += now_owned
            ports = [p for p in ports if p in still]
            if not ports:
                break
        for placeholder in useless:
            placeholder.close()
        return taken

    def kept(self) -> int:
        """Placeholders alive."""
        with self._lock:
            return len(self._kept)

    def pids(self) -> list[int]:
        """The processes of the placeholders alive."""
        with self._lock:
            return [p.pid for _, p in self._kept]

    def expire(self, now: float | None = None) -> None:
        """Destroy the placeholders whose time is up."""
        now = time.monotonic() if now is None else now
        with self._lock:
            due = [p for t, p in self._kept if t <= now]
            self._kept = [(t, p) for t, p in self._kept if t > now]
        for placeholder in due:
            placeholder.close()

    def release(self) -> None:
        """Destroy every placeholder (the graph is stopped)."""
        self.expire(now=float("inf"))
