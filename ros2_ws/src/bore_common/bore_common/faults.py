"""Fault injection: the grammar of ``--fault`` and the per-message decisions, as a pure core.

A fault is one string (``bringup --fault``, ``bench --fault``, the nodes' ``faults`` parameter)::

    kill:NODE@T                  SIGKILL node NODE at sim time T (s); bringup restarts it
    kill:NODE@STATE[/C][+DT]     ... DT s (sim) after the gait entered STATE with C cycles done
                                 (C omitted: the first time the gait is in STATE)
    drop:TOPIC=FRACTION[@W]      the receiver loses FRACTION (0..1) of TOPIC's messages
    delay:TOPIC=SECONDS[@W]      the receiver gets TOPIC's messages SECONDS (sim) late
    nan:TOPIC[@W]                the controller publishing TOPIC (a /<module>/command) sends NaN
    freeze:TOPIC[@W]             the controller reading TOPIC (a /<module>/state) sees the value
                                 TOPIC had when the window opened (a stuck sensor)

``W`` is a window of sim time, ``T0-T1`` or ``T0-`` (open end); without it the fault lasts the
whole run. Link faults (drop, delay) act on ``/<module>/command`` (receiver: the simulator) and
``/gait/activation`` (receivers: the five controllers).

Which messages are dropped is a function of (seed, topic, tick) only, so a run is repeatable and
every receiver of a broadcast loses the same ticks. In lockstep a dropped message still counts
as arrived for the protocol (a real-time receiver would not wait for it either); the receiver
acts as it does on a missing message (the simulator: hold command; a controller: the last
activation it has).

Pure Python, no rclpy: the nodes, bringup, the benchmark and the in-process loop share it.
"""

from __future__ import annotations

import math
import re
import zlib
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from bore_description.params import MODULES

from bore_common.gait_states import GaitState

KINDS = ("kill", "drop", "delay", "nan", "freeze")
COMMAND_TOPICS = tuple(f"/{m}/command" for m in MODULES)
STATE_TOPICS = tuple(f"/{m}/state" for m in MODULES)
ACTIVATION_TOPIC = "/gait/activation"
LINK_TOPICS = (*COMMAND_TOPICS, ACTIVATION_TOPIC)
#: longest delay accepted (s of sim time): the delay lines keep this much history
MAX_DELAY = 10.0

GRAMMAR = (
    "kill:NODE@T | kill:NODE@STATE[/CYCLE][+DT] | drop:TOPIC=FRACTION[@T0-T1] | "
    "delay:TOPIC=SECONDS[@T0-T1] | nan:/<module>/command[@T0-T1] | freeze:/<module>/state[@T0-T1]"
)

_NUM = r"[0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?"
_WINDOW = re.compile(rf"^(?P<t0>{_NUM})-(?P<t1>{_NUM})?$")
_WHEN_STATE = re.compile(rf"^(?P<state>[A-Z_]+)(?:/(?P<cycle>[0-9]+))?(?:\+(?P<dt>{_NUM}))?$")


@dataclass(frozen=True)
class Fault:
    """One fault (see the module docstring for the grammar)."""

    kind: str
    target: str  # node name (kill) or topic
    amount: float = 0.0  # drop: fraction; delay: s of sim time
    start: float = 0.0  # s of sim time (kill at a time: the time)
    end: float = math.inf
    phase: str = ""  # kill: gait state name
    phase_cycle: int = -1  # kill: cycles completed (-1: any, i.e. the first time)
    text: str = ""

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    def describe(self) -> str:
        return self.text or self.kind


class FaultError(ValueError):
    """A fault string that does not parse (the message names it and gives the grammar)."""


def _bad(text: str, why: str) -> FaultError:
    return FaultError(f"--fault {text!r}: {why}; expected {GRAMMAR}")


def _window(text: str, spec: str) -> tuple[float, float]:
    m = _WINDOW.match(spec)
    if m is None:
        raise _bad(text, f"window {spec!r} is not T0-T1 or T0- (sim seconds)")
    t0 = float(m["t0"])
    t1 = float(m["t1"]) if m["t1"] else math.inf
    if not t1 > t0:
        raise _bad(text, f"window {spec!r} ends before it starts")
    return t0, t1


def parse_fault(text: str) -> Fault:
    """Parse one fault string; raises :class:`FaultError` naming it."""
    raw = text.strip()
    kind, sep, rest = raw.partition(":")
    if not sep or kind not in KINDS:
        raise _bad(text, f"unknown kind {kind!r} (one of {', '.join(KINDS)})")
    body, at, when = rest.partition("@")
    if kind == "kill":
        node = body.strip()
        if not at or not node or not when:
            raise _bad(text, "kill needs NODE@WHEN")
        if re.fullmatch(_NUM, when):
            return Fault("kill", node, start=float(when), text=raw)
        m = _WHEN_STATE.match(when)
        if m is None or m["state"] not in GaitState.__members__:
            raise _bad(text, f"{when!r} is neither a sim time nor STATE[/CYCLE][+DT] of a gait state")
        return Fault(
            "kill",
            node,
            start=float(m["dt"]) if m["dt"] else 0.0,
            phase=m["state"],
            phase_cycle=int(m["cycle"]) if m["cycle"] is not None else -1,
            text=raw,
        )
    t0, t1 = _window(text, when) if at else (0.0, math.inf)
    topic, eq, value = body.partition("=")
    topic = topic.strip()
    amount = 0.0
    if kind in ("drop", "delay"):
        if topic not in LINK_TOPICS:
            raise _bad(text, f"{kind} acts on {', '.join(LINK_TOPICS)}, not {topic!r}")
        try:
            amount = float(value) if eq else math.nan
        except ValueError:
            amount = math.nan
        if kind == "drop" and not 0.0 <= amount <= 1.0:
            raise _bad(text, f"drop fraction {value!r} not in [0, 1]")
        if kind == "delay" and not 0.0 < amount <= MAX_DELAY:
            raise _bad(text, f"delay {value!r} not in (0, {MAX_DELAY:g}] s")
    elif eq:
        raise _bad(text, f"{kind} takes no value")
    elif kind == "nan" and topic not in COMMAND_TOPICS:
        raise _bad(text, f"nan acts on {', '.join(COMMAND_TOPICS)}, not {topic!r}")
    elif kind == "freeze" and topic not in STATE_TOPICS:
        raise _bad(text, f"freeze acts on {', '.join(STATE_TOPICS)}, not {topic!r}")
    return Fault(kind, topic, amount=amount, start=t0, end=t1, text=raw)


def parse_faults(texts: Iterable[str]) -> tuple[list[Fault], list[str]]:
    """Parse every string; returns the faults and one problem line per bad string."""
    faults: list[Fault] = []
    problems: list[str] = []
    for text in texts:
        try:
            faults.append(parse_fault(text))
        except FaultError as exc:
            problems.append(str(exc))
    return faults, problems


def of_kind(faults: Iterable[Fault], kind: str, target: str) -> list[Fault]:
    return [f for f in faults if f.kind == kind and f.target == target]


# --------------------------------------------------------------------------- per-message decisions


def _mix64(x: int) -> int:
    """splitmix64 finaliser: a well-spread 64-bit hash of ``x``."""
    x &= 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return x ^ (x >> 31)


def unit_hash(seed: int, topic: str, tick: int) -> float:
    """A uniform number in [0, 1) that depends only on (seed, topic, tick)."""
    h = _mix64((seed * 0x9E3779B97F4A7C15) ^ (zlib.crc32(topic.encode()) << 32) ^ tick)
    return (h >> 11) * (1.0 / (1 << 53))


class LinkFaults:
    """The drop and delay faults of one topic, as its receiver applies them."""

    def __init__(self, faults: Sequence[Fault], topic: str, dt: float, seed: int = 0) -> None:
        self.topic = topic
        self.seed = int(seed)
        self.dt = float(dt)
        self.drops = of_kind(faults, "drop", topic)
        self.delays = of_kind(faults, "delay", topic)
        self.enabled = bool(self.drops or self.delays)
        self.dropped = 0

    def drop(self, tick: int, t: float) -> bool:
        """Whether the message of ``tick`` (sim time ``t``) is lost; counts the losses."""
        for f in self.drops:
            if f.active(t) and unit_hash(self.seed, self.topic, tick) < f.amount:
                self.dropped += 1
                return True
        return False

    def delay_ticks(self, t: float) -> int:
        """By how many ticks the messages of sim time ``t`` are late (0: none)."""
        n = 0
        for f in self.delays:
            if f.active(t):
                n = max(n, int(round(f.amount / self.dt)))
        return n


class DelayLine:
    """The messages of the last ticks, to hand out the newest one at least ``n`` ticks old."""

    def __init__(self, max_ticks: int) -> None:
        self._items: deque[tuple[int, Any]] = deque(maxlen=max(int(max_ticks), 1) + 2)

    def push(self, tick: int, item: Any) -> None:
        if self._items and tick <= self._items[-1][0]:
            while self._items and self._items[-1][0] >= tick:
                self._items.pop()
        self._items.append((tick, item))

    def newest_at_most(self, tick: int) -> Any:
        """The newest item of tick <= ``tick``, or None."""
        for t, item in reversed(self._items):
            if t <= tick:
                return item
        return None

    def clear(self) -> None:
        self._items.clear()


class CommandFaults:
    """The NaN fault of a controller's own command topic."""

    def __init__(self, faults: Sequence[Fault], topic: str) -> None:
        self.faults = of_kind(faults, "nan", topic)
        self.enabled = bool(self.faults)
        self.injected = 0

    def corrupt(self, t: float) -> bool:
        for f in self.faults:
            if f.active(t):
                self.injected += 1
                return True
        return False


class SensorFreeze:
    """The freeze fault of a state topic, as the controller reading it applies it.

    :meth:`apply` returns the message to use: while the window is open, the first message seen in
    it (its values), restamped with the current tick and header; else the message itself.
    """

    def __init__(self, faults: Sequence[Fault], topic: str) -> None:
        self.faults = of_kind(faults, "freeze", topic)
        self.enabled = bool(self.faults)
        self.frozen: Any = None
        self.frozen_ticks = 0

    def apply(self, msg: Any, t: float) -> Any:
        if not any(f.active(t) for f in self.faults):
            self.frozen = None
            return msg
        if self.frozen is None:
            import copy

            self.frozen = copy.deepcopy(msg)
        held = self.frozen
        held.header = msg.header
        held.tick = msg.tick
        self.frozen_ticks += 1
        return held


def max_delay_ticks(faults: Iterable[Fault], dt: float) -> int:
    return max((int(round(f.amount / dt)) for f in faults if f.kind == "delay"), default=0)
