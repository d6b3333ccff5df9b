"""Kill faults of one gait state come in the order given (bore_bringup.supervisor.Supervision).

Kills are judged on every /gait/status and one at a time: the next only after the killed node is
back and the gait resumed, on statuses newer than that resume (which re-enters the state).
"""

from __future__ import annotations

import signal
from dataclasses import dataclass, field

import pytest
from bore_bringup.supervisor import Supervision
from bore_common.faults import parse_faults

pytestmark = pytest.mark.unit


@dataclass
class _Child:
    name: str
    pid: int
    signals: list[int] = field(default_factory=list)

    def poll(self) -> None:
        return None

    def signal_group(self, sig: int) -> None:
        self.signals.append(sig)


@dataclass
class _Stamp:
    sec: int
    nanosec: int


@dataclass
class _Header:
    stamp: _Stamp


@dataclass
class _Status:
    state_name: str
    time_in_state: float
    cycle: int = 0
    tick: int = 0
    header: _Header = field(default_factory=lambda: _Header(_Stamp(0, 0)))


@dataclass
class _Positions:
    tick: int


class _Pool:
    def __init__(self, names: list[str]) -> None:
        self.children = [_Child(n, 100 + i) for i, n in enumerate(names)]


class _Recorder:
    stamp_ns = 0
    tick = 0

    def latest(self, _topic: str, _cls: object) -> _Positions:
        return _Positions(self.tick)


class _Graph:
    """Just what :class:`Supervision` reads of its mission to inject kills."""

    t_mission_start = t_start = 0.0

    def __init__(self) -> None:
        self.supervisor = _Pool(["bam_controller", "bpm_controller", "fam_controller"])
        self.recorder = _Recorder()

    def status(self) -> tuple[None, None]:
        return None, None

    def say(self, text: str) -> None:
        pass


def _supervision(faults: list[str]) -> Supervision:
    return Supervision(_Graph(), parse_faults(faults)[0], "on-failure")  # type: ignore[arg-type]


def _lines(m: Supervision) -> list[str]:
    return [f"{e['event']} {e['node']}" for e in m.events]


def test_an_earlier_listed_kill_of_a_state_goes_first_even_when_a_later_one_is_due_sooner() -> None:
    m = _supervision(["kill:bam_controller@ELONGATING_BPM+0.5", "kill:bpm_controller@ELONGATING_BPM+0.3"])
    m.inject_kills(_Status("ELONGATING_BPM", 0.35, tick=35))  # only the second one's offset has passed
    assert _lines(m) == []
    m.inject_kills(_Status("ELONGATING_BPM", 0.52, tick=52))
    assert _lines(m) == ["killed bam_controller"]
    bam = m.mission.supervisor.children[0]
    assert bam.signals == [signal.SIGKILL] and m._killed == {bam.pid}
    m.mission.recorder.tick = 80
    m._kill_recovered()
    # The resume re-enters the state: the next kill counts its offset from there.
    m.inject_kills(_Status("ELONGATING_BPM", 0.1, tick=90))
    assert _lines(m) == ["killed bam_controller"]
    m.inject_kills(_Status("ELONGATING_BPM", 0.31, tick=111))
    assert _lines(m) == ["killed bam_controller", "killed bpm_controller"]
    assert m.pending_kills == []


def test_kills_of_other_states_or_cycles_do_not_wait_for_each_other() -> None:
    m = _supervision(
        [
            "kill:bam_controller@ELONGATING_BPM/1+0.5",
            "kill:bpm_controller@ELONGATING_BPM/0+0.3",
            "kill:fam_controller@CONTRACTING_BPM+0.5",
        ]
    )
    m.inject_kills(_Status("ELONGATING_BPM", 0.4, cycle=0, tick=40))
    assert _lines(m) == ["killed bpm_controller"]
    m.mission.recorder.tick = 60
    m._kill_recovered()
    m.inject_kills(_Status("CONTRACTING_BPM", 0.6, cycle=0, tick=70))
    assert _lines(m) == ["killed bpm_controller", "killed fam_controller"]
    assert [f.target for f in m.pending_kills] == ["bam_controller"]


def test_one_kill_per_look_at_the_status() -> None:
    m = _supervision(["kill:bam_controller@ELONGATING_BPM+0.1", "kill:fam_controller@CONTRACTING_BPM+0.1"])
    m.inject_kills(_Status("ELONGATING_BPM", 0.2, tick=20))
    m.inject_kills(_Status("ELONGATING_BPM", 0.3, tick=30))
    assert _lines(m) == ["killed bam_controller"]


def test_no_kill_until_the_last_killed_node_is_back() -> None:
    m = _supervision(["kill:bam_controller@ELONGATING_BPM+0.5", "kill:fam_controller@CONTRACTING_BPM+0.1"])
    m.inject_kills(_Status("ELONGATING_BPM", 0.5, tick=50))
    # The BAM's restart is still going on: a kill due meanwhile waits.
    m.inject_kills(_Status("CONTRACTING_BPM", 0.2, tick=300))
    assert _lines(m) == ["killed bam_controller"]
    m.mission.recorder.tick = 320
    m._kill_recovered()
    # A status from before the resume (the recorder's latest may lag it) is not judged.
    m.inject_kills(_Status("CONTRACTING_BPM", 0.4, tick=310))
    assert _lines(m) == ["killed bam_controller"]
    m.inject_kills(_Status("CONTRACTING_BPM", 0.15, tick=330))
    assert _lines(m) == ["killed bam_controller", "killed fam_controller"]


def test_a_kill_is_stamped_with_the_status_it_was_judged_on() -> None:
    """The recorder's newest tick may lag the graph by tens of ticks: the killed event carries the
    tick and sim time of the newest status, on which the kill was judged."""
    m = _supervision(["kill:bam_controller@ELONGATING_BPM+0.5"])
    m.mission.recorder.tick, m.mission.recorder.stamp_ns = 1110, 11_100_000_000
    m.inject_kills(_Status("ELONGATING_BPM", 0.5, tick=1183, header=_Header(_Stamp(11, 830_000_000))))
    (event,) = m.events
    assert (event["event"], event["node"], event["tick"], event["sim_time_s"]) == (
        "killed", "bam_controller", 1183, 11.83,
    )  # fmt: skip
    assert event["gait_state"] == "ELONGATING_BPM"
    assert event["fault"] == "kill:bam_controller@ELONGATING_BPM+0.5"
