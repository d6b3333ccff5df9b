"""Fast DDS shared-memory files a killed node leaves in /dev/shm, found and removed. No rclpy.

Every Fast DDS participant with the shared-memory transport (rmw_fastrtps always adds it under
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) creates a segment ``fastrtps_<16 hex>`` with a lock file
``<segment>_el``, and a port ``fastrtps_port<N>`` (its user-data unicast port) with a lock file
``_el`` or ``_sl`` and a semaphore ``sem.fastrtps_port<N>_mutex``. A live owner holds the lock file's
flock; a process that ends normally removes its files, one killed with SIGKILL leaves them behind
(about 0.55 MB per segment). A file set whose lock nobody holds any more is a zombie: this is the
test ``fastdds shm clean`` uses, limited here to the files the node itself had mapped, so a file
of another graph on the machine is never touched.
"""

from __future__ import annotations

import fcntl
import os
import re
from collections.abc import Iterable
from pathlib import Path

SHM_DIR = Path("/dev/shm")
_SEGMENT = re.compile(r"^fastrtps_[0-9a-z]{16}$")
_PORT = re.compile(r"^fastrtps_port\d{1,5}$")


def mapped_fastdds_files(pid: int) -> set[str]:
    """Names of the Fast DDS files in /dev/shm that process ``pid`` maps (empty if it is gone)."""
    names: set[str] = set()
    try:
        with open(f"/proc/{pid}/maps") as f:
            for line in f:
                path = line.rsplit(None, 1)[-1] if "/dev/shm/fastrtps_" in line else ""
                if path.startswith("/dev/shm/"):
                    names.add(path[len("/dev/shm/") :])
    except OSError:
        pass
    return names


def _locked(path: Path) -> bool:
    """Whether someone holds the flock of ``path`` (a missing file is not locked)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def lock_owners(name: str, shm_dir: Path = SHM_DIR) -> set[int]:
    """The pids holding a flock on the lock files of segment or port ``name`` (/proc/locks, by inode)."""
    family = _family(name)
    inodes = set()
    for lock in family[0] if family else ():
        try:
            inodes.add(os.stat(shm_dir / lock).st_ino)
        except OSError:
            pass
    owners: set[int] = set()
    try:
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return owners
    for line in lines:
        fields = line.split()
        if len(fields) > 5 and fields[1] == "FLOCK" and int(fields[5].rsplit(":", 1)[-1]) in inodes:
            owners.add(int(fields[4]))
    return owners


def _family(name: str) -> tuple[list[str], list[str]] | None:
    """(lock files, all files) of a segment or port name, None for anything else."""
    if _SEGMENT.match(name):
        return [f"{name}_el", f"{name}_sl"], [name, f"{name}_el", f"{name}_sl"]
    if _PORT.match(name):
        return [f"{name}_el", f"{name}_sl"], [name, f"{name}_el", f"{name}_sl", f"sem.{name}_mutex"]
    return None


def zombies(names: Iterable[str], shm_dir: Path = SHM_DIR) -> list[str]:
    """The segments and ports among ``names`` of which a file is left and whose owner is gone.

    A lock file or a semaphore left without its segment counts too: Fast DDS leaves them so when a
    port's segment is gone with its participants stopped."""
    out = []
    for name in sorted(set(names)):
        family = _family(name)
        if family is None:
            continue
        locks, files = family
        if not any((shm_dir / f).exists() for f in files):
            continue
        present = [lock for lock in locks if (shm_dir / lock).exists()]
        if not present or not any(_locked(shm_dir / lock) for lock in present):
            out.append(name)
    return out


class PortHold:
    """Holds the lock files of dead participants' ports, so no new participant takes those ports.

    A participant opens the lowest port number whose lock nobody holds (the ``fastrtps_port7000+``
    metatraffic ports are shared by every domain on the machine), so the process that replaces a
    SIGKILLed one would open the dead one's ports. The others still have the dead participant
    (for its lease) and its ports open, and go on writing its traffic into them; a port whose file
    was removed is never reached again by them. Holding the flock (as a live owner does) makes
    Fast DDS skip those ports (it logs ``open_and_lock_file failed`` once per port): the replacement
    gets ports no one has stale state for, and is discovered as a new participant. The ports are
    released (and then removed, once zombies) only when the whole graph is stopped.

    The supervisor uses it only when it cannot take the ports over with a placeholder participant
    (:mod:`bore_bringup.port_keeper`): every participant created on the machine, on any domain,
    tries a held ``fastrtps_port7000+`` port first and logs ``open_and_lock_file failed`` for it."""

    def __init__(self, shm_dir: Path = SHM_DIR) -> None:
        self.shm_dir = shm_dir
        self._fds: dict[str, int] = {}  # lock file name -> open descriptor holding its flock

    def hold(self, names: Iterable[str]) -> list[str]:
        """Take the flock of every zombie port among ``names``; returns the ports now held."""
        held = []
        for name in zombies(names, self.shm_dir):
            if not _PORT.match(name):
                continue
            family = _family(name)
            assert family is not None
            locks = [lock for lock in family[0] if (self.shm_dir / lock).exists()]
            for lock in locks or [f"{name}_el"]:  # no lock file left: create the exclusive one
                if lock in self._fds:
                    continue
                try:
                    fd = os.open(self.shm_dir / lock, os.O_RDONLY | os.O_CREAT, 0o644)
                except OSError:
                    continue
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:  # taken meanwhile by a live participant: it is no zombie any more
                    os.close(fd)
                    continue
                self._fds[lock] = fd
                if name not in held:
                    held.append(name)
        return held

    def held(self) -> list[str]:
        """The lock files held."""
        return sorted(self._fds)

    def release(self) -> None:
        """Let go of every lock (the ports become zombies again, to be removed)."""
        for fd in self._fds.values():
            try:
                os.close(fd)
            except OSError:
                pass
        self._fds.clear()


def remove_zombies(names: Iterable[str], shm_dir: Path = SHM_DIR, ports: bool = True) -> list[str]:
    """Remove every file of the zombie segments (and ports, if ``ports``) among ``names``; returns the
    names removed.

    A zombie *port* must stay while other participants of the graph run: they keep the port they
    opened for the dead participant by its number. Removed, a new process that takes that number
    creates a new port file and the others go on writing into the old one, which it never reads (a
    restarted publisher then stays undiscovered, 40 s in a kill -9 and restart experiment);
    the supervisor keeps the numbers taken (:mod:`bore_bringup.port_keeper`). A zombie *segment* (the
    dead participant's own outgoing data) is never opened again and can go at once."""
    removed = []
    for name in zombies(names, shm_dir):
        if not ports and _PORT.match(name):
            continue
        family = _family(name)
        assert family is not None
        for f in family[1]:
            try:
                os.unlink(shm_dir / f)
            except OSError:
                continue
        removed.append(name)
    return removed
