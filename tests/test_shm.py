"""The supervisor's bookkeeping of restarts (issue 16): on a fake /dev/shm, which Fast DDS files of a
dead participant are zombies, which are removed when, and the hold that keeps a dead participant's
ports from being reused by its replacement; the start-up time of a restarted process."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from bore_bringup.processes import Child, NodeSpec
from bore_bringup.shm import PortHold, remove_zombies, zombies

pytestmark = pytest.mark.unit

SEGMENT = "fastrtps_0123456789abcdef"
PORT = "fastrtps_port15661"


def _make(shm: Path, *names: str) -> None:
    for name in names:
        (shm / name).write_bytes(b"x")


def _files(shm: Path) -> set[str]:
    return {p.name for p in shm.iterdir()}


@contextmanager
def _owner(path: Path) -> Iterator[None]:
    """A live owner: holds the flock of ``path`` from its own open file description."""
    fd = os.open(path, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        yield
    finally:
        os.close(fd)


def _lock_taken_elsewhere(path: Path) -> bool:
    """Whether another process fails to take the flock, as a starting participant would."""
    code = (
        "import fcntl, os, sys\n"
        "fd = os.open(sys.argv[1], os.O_RDONLY)\n"
        "try:\n    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\nexcept OSError:\n    sys.exit(1)\n"
    )
    return subprocess.run([sys.executable, "-c", code, str(path)], check=False).returncode == 1


def test_a_file_set_is_a_zombie_only_when_no_one_holds_its_lock(tmp_path: Path) -> None:
    _make(tmp_path, SEGMENT, f"{SEGMENT}_el", PORT, f"{PORT}_el", f"sem.{PORT}_mutex", "unrelated")
    with _owner(tmp_path / f"{PORT}_el"):
        assert zombies([SEGMENT, PORT, "unrelated", "fastrtps_missing0000000"], tmp_path) == [SEGMENT]
    assert zombies([SEGMENT, PORT], tmp_path) == [SEGMENT, PORT]


def test_a_lock_file_or_semaphore_left_without_its_segment_is_a_zombie(tmp_path: Path) -> None:
    _make(tmp_path, f"{PORT}_el", f"sem.{PORT}_mutex")
    assert zombies([PORT], tmp_path) == [PORT]
    assert remove_zombies([PORT], tmp_path) == [PORT]
    assert _files(tmp_path) == set()


def test_zombie_ports_stay_while_the_graph_runs_and_go_with_it(tmp_path: Path) -> None:
    _make(tmp_path, SEGMENT, f"{SEGMENT}_el", PORT, f"{PORT}_el", f"sem.{PORT}_mutex", "other")
    assert remove_zombies([SEGMENT, PORT], tmp_path, ports=False) == [SEGMENT]
    assert _files(tmp_path) == {PORT, f"{PORT}_el", f"sem.{PORT}_mutex", "other"}
    assert remove_zombies([SEGMENT, PORT], tmp_path) == [PORT]
    assert _files(tmp_path) == {"other"}


@pytest.mark.mission
def test_held_ports_look_owned_to_other_processes_until_released(tmp_path: Path) -> None:
    _make(tmp_path, PORT, f"{PORT}_el", SEGMENT, f"{SEGMENT}_el")
    hold = PortHold(tmp_path)
    assert hold.hold([PORT, SEGMENT]) == [PORT]  # segments are never reopened: nothing to hold
    assert hold.held() == [f"{PORT}_el"]
    assert _lock_taken_elsewhere(tmp_path / f"{PORT}_el")
    assert zombies([PORT], tmp_path) == []
    assert remove_zombies([PORT], tmp_path) == []  # held: not removed
    assert (tmp_path / PORT).exists()
    assert hold.hold([PORT]) == []  # held already
    hold.release()
    assert hold.held() == []
    assert not _lock_taken_elsewhere(tmp_path / f"{PORT}_el")
    assert remove_zombies([PORT], tmp_path) == [PORT]
    assert _files(tmp_path) == {SEGMENT, f"{SEGMENT}_el"}


@pytest.mark.mission
def test_a_port_with_no_lock_file_left_gets_one_held(tmp_path: Path) -> None:
    _make(tmp_path, PORT)
    hold = PortHold(tmp_path)
    assert hold.hold([PORT]) == [PORT]
    assert _lock_taken_elsewhere(tmp_path / f"{PORT}_el")
    hold.release()


def test_a_port_with_a_live_owner_is_not_held(tmp_path: Path) -> None:
    _make(tmp_path, PORT, f"{PORT}_el")
    hold = PortHold(tmp_path)
    with _owner(tmp_path / f"{PORT}_el"):
        assert hold.hold([PORT]) == []
    assert hold.held() == []


@pytest.mark.mission
def test_start_up_time_is_read_from_the_ready_log_line(tmp_path: Path) -> None:
    # the node logs "ready" with a ROS stamp 0.5 s after its start (a first line without "ready" first)
    code = (
        "import sys, time\n"
        "print(f'[INFO] [{time.time():.9f}] [n]: loading', file=sys.stderr)\n"
        "print(f'[INFO] [{time.time() + 0.5:.9f}] [n]: n controller ready (dt 0.01 s)', file=sys.stderr)\n"
    )
    spec = NodeSpec("n", "bore_control", "n", "n", command=[sys.executable, "-c", code])
    child = Child(spec, list(spec.command or []), tmp_path, os.environ)
    try:
        child.proc.wait(timeout=30.0)
        ready = child.ready_after_s()
    finally:
        child.close_logs()
    assert ready is not None and 0.5 <= ready < 30.0
    silent = Child(spec, [sys.executable, "-c", "pass"], tmp_path, os.environ, instance=1)
    try:
        silent.proc.wait(timeout=30.0)
        assert silent.ready_after_s() is None
    finally:
        silent.close_logs()
