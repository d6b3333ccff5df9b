"""Per-tick mission data, aligned on the simulation tick: what the summary and the plots read.

A :class:`RecordBuilder` collects samples keyed by tick, in any order and from any source (the
MCAP bag of a graph run, or the in-process loop), and :meth:`RecordBuilder.build` aligns them
into the arrays of a :class:`MissionRecord`. Pure: numpy only.

Tick alignment. Tick k holds the module states the simulator published for tick k (sim time
``t_k = k dt``) and the commands answering them. The controllers at tick k act on the activation
of tick k-1 (DESIGN.md, lockstep protocol), so ``state[k]`` and ``activation[m][k]`` are the gait
output *in force* during the step from tick k to k+1: the activation published for tick k-1
(IDLE / hold at the first tick).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from bore_common.gait_states import GaitState
from bore_description.params import MODULES

# The gait's state numbers (GaitState, = Activation.STATE_*), as plain ints for the record's arrays.
STATE_NAMES: dict[int, str] = {int(s): s.name for s in GaitState}
STATE_IDLE = int(GaitState.IDLE)
STATE_DONE = int(GaitState.DONE)
STATE_SAFE_HOLD = int(GaitState.SAFE_HOLD)
ANCHORS = ("fam", "bam")
PROPULSION = ("dpm", "bpm")
PAD_NAMES = ("right", "left")  # pad index 0, 1
POSITION_KEYS = ("ehm", "dpm", "fam", "bpm", "bam", "face")


@dataclass
class AnchorTrack:
    """One anchoring module over the mission. Arrays of length N (pads: N x 2)."""

    pad_position: np.ndarray
    pad_velocity: np.ndarray
    normal_force: np.ndarray
    axial_friction: np.ndarray
    slipping: np.ndarray
    axial_position: np.ndarray
    command_velocity: np.ndarray  # joint velocity commanded at that tick (reference velocity), N x 2


@dataclass
class PropulsionTrack:
    position: np.ndarray
    velocity: np.ndarray
    axial_position: np.ndarray
    command_velocity: np.ndarray


@dataclass
class DrillTrack:
    speed: np.ndarray
    feed_force: np.ndarray
    cutting_torque: np.ndarray
    face_position: np.ndarray
    command_velocity: np.ndarray  # drill joint speed commanded at that tick, rad/s (NaN before the first)


@dataclass
class MissionRecord:
    """The mission sampled once per control tick, ``tick[i] = tick0 + i``."""

    dt: float
    tick: np.ndarray
    positions: dict[str, np.ndarray]  # POSITION_KEYS -> axial position, m
    state: np.ndarray  # gait state in force (activation of the previous tick)
    cycle: np.ndarray  # cycles completed, as of that activation
    activation: dict[str, np.ndarray]  # dpm, fam, bpm, bam -> -1/0/1 in force
    anchors: dict[str, AnchorTrack]
    propulsion: dict[str, PropulsionTrack]
    drill: DrillTrack
    body_wall_contact_ticks: np.ndarray  # cumulative count reported by the simulator
    command_timeouts: np.ndarray  # cumulative
    lateral_offset: np.ndarray
    meta: dict = field(default_factory=dict)
    #: the gait's Activation.feed_rate in force (m/s, the DPM's speed limit; NaN where not recorded)
    feed_rate: np.ndarray | None = None
    #: per tick, whether the gait's activation of that tick is in the record (the fields above carry
    #: the last one forward where it is not)
    activation_recorded: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.tick.size)

    @property
    def time(self) -> np.ndarray:
        return self.tick.astype(float) * self.dt

    def slice(self, stop: int) -> MissionRecord:
        """The first ``stop`` ticks."""

        def cut(a: np.ndarray) -> np.ndarray:
            return a[:stop]

        return MissionRecord(
            dt=self.dt,
            tick=cut(self.tick),
            positions={k: cut(v) for k, v in self.positions.items()},
            state=cut(self.state),
            cycle=cut(self.cycle),
            activation={k: cut(v) for k, v in self.activation.items()},
            anchors={
                k: AnchorTrack(*(cut(getattr(a, f)) for f in AnchorTrack.__dataclass_fields__))
                for k, a in self.anchors.items()
            },
            propulsion={
                k: PropulsionTrack(*(cut(getattr(p, f)) for f in PropulsionTrack.__dataclass_fields__))
                for k, p in self.propulsion.items()
            },
            drill=DrillTrack(*(cut(getattr(self.drill, f)) for f in DrillTrack.__dataclass_fields__)),
            body_wall_contact_ticks=cut(self.body_wall_contact_ticks),
            command_timeouts=cut(self.command_timeouts),
            lateral_offset=cut(self.lateral_offset),
            meta=dict(self.meta),
            feed_rate=None if self.feed_rate is None else cut(self.feed_rate),
            activation_recorded=None if self.activation_recorded is None else cut(self.activation_recorded),
        )


def _rows(columns: Sequence[np.ndarray]) -> Iterable[tuple]:
    """Row tuples (plain Python numbers) of equally long columns."""
    return zip(*(c.tolist() for c in columns), strict=True)


class RecordBuilder:
    """Collects samples keyed by tick; :meth:`build` aligns them (missing samples carry forward)."""

    def __init__(self, dt: float) -> None:
        self.dt = float(dt)
        self._positions: dict[int, tuple[float, ...]] = {}
        self._activation: dict[int, tuple[int, int, int, int, int, int]] = {}
        self._feed: dict[int, tuple[float]] = {}
        self._anchor: dict[str, dict[int, tuple]] = {m: {} for m in ANCHORS}
        self._prop: dict[str, dict[int, tuple[float, float, float]]] = {m: {} for m in PROPULSION}
        self._drill: dict[int, tuple[float, float, float, float]] = {}
        self._command: dict[str, dict[int, tuple[float, ...]]] = {m: {} for m in MODULES}
        self._status: dict[int, tuple[int, int]] = {}
        self.meta: dict = {}

    # ------------------------------------------------------------------ samples
    def add_positions(
        self,
        tick: int,
        ehm: float,
        dpm: float,
        fam: float,
        bpm: float,
        bam: float,
        face: float,
        lateral_offset: float = 0.0,
    ) -> None:
        self._positions[int(tick)] = (ehm, dpm, fam, bpm, bam, face, lateral_offset)

    def add_activation(
        self,
        tick: int,
        state: int,
        cycle: int,
        dpm: int,
        fam: int,
        bpm: int,
        bam: int,
        feed_rate: float | None = None,
    ) -> None:
        self._activation[int(tick)] = (int(state), int(cycle), int(dpm), int(fam), int(bpm), int(bam))
        if feed_rate is not None:
            self._feed[int(tick)] = (float(feed_rate),)

    def add_anchor(
        self,
        module: str,
        tick: int,
        pad_position: Sequence[float],
        pad_velocity: Sequence[float],
        normal_force: Sequence[float],
        axial_friction: Sequence[float],
        slipping: Sequence[bool],
        axial_position: float,
    ) -> None:
        self._anchor[module][int(tick)] = (
            tuple(pad_position),
            tuple(pad_velocity),
            tuple(normal_force),
            tuple(axial_friction),
            tuple(map(bool, slipping)),
            float(axial_position),
        )

    def add_propulsion(
        self, module: str, tick: int, position: float, velocity: float, axial_position: float
    ) -> None:
        self._prop[module][int(tick)] = (float(position), float(velocity), float(axial_position))

    def add_drill(
        self, tick: int, speed: float, feed_force: float, cutting_torque: float, face_position: float
    ) -> None:
        self._drill[int(tick)] = (
            float(speed),
            float(feed_force),
            float(cutting_torque),
            float(face_position),
        )

    def add_command(self, module: str, tick: int, joint_velocity: Iterable[float]) -> None:
        self._command[module][int(tick)] = tuple(map(float, joint_velocity))

    def add_status(self, tick: int, body_wall_contact_ticks: int, command_timeouts: int) -> None:
        self._status[int(tick)] = (int(body_wall_contact_ticks), int(command_timeouts))

    # ------------------------------------------------------------------ samples from messages
    # Any object with the message's fields: a decoded bag message (bagio), the world's state
    # dataclasses, which mirror the messages, or an ActivationView (the in-process loop).
    def add_positions_msg(self, tick: int, p: Any) -> None:
        """A bore_msgs/ModulePositions."""
        self.add_positions(tick, p.ehm, p.dpm, p.fam, p.bpm, p.bam, p.face, p.lateral_offset)

    def add_activation_msg(self, tick: int, a: Any) -> None:
        """A bore_msgs/Activation."""
        self.add_activation(tick, a.state, a.cycle, a.dpm, a.fam, a.bpm, a.bam, a.feed_rate)

    def add_anchor_msg(self, module: str, tick: int, s: Any) -> None:
        """A bore_msgs/AnchorState."""
        self.add_anchor(
            module,
            tick,
            s.pad_position,
            s.pad_velocity,
            s.normal_force,
            s.axial_friction,
            s.slipping,
            s.axial_position,
        )

    def add_propulsion_msg(self, module: str, tick: int, s: Any) -> None:
        """A bore_msgs/PropulsionState."""
        self.add_propulsion(module, tick, s.position, s.velocity, s.axial_position)

    def add_drill_msg(self, tick: int, s: Any) -> None:
        """A bore_msgs/DrillState."""
        self.add_drill(tick, s.speed, s.feed_force, s.cutting_torque, s.face_position)

    # ------------------------------------------------------------------ samples in columns
    # One topic's messages at once (bagio's columnar read): the same rows as the calls above,
    # message by message in order (a later sample of a tick replaces an earlier one).
    def add_positions_columns(self, ticks: np.ndarray, columns: Sequence[np.ndarray]) -> None:
        """ModulePositions: ``columns`` = ehm, dpm, fam, bpm, bam, face, lateral_offset."""
        self._positions.update(zip(ticks.tolist(), _rows(columns), strict=True))

    def add_activation_columns(self, ticks: np.ndarray, columns: Sequence[np.ndarray]) -> None:
        """Activation: ``columns`` = state, cycle, dpm, fam, bpm, bam, feed_rate."""
        keys = ticks.tolist()
        ints = _rows(columns[:6])
        self._activation.update(zip(keys, ints, strict=True))
        self._feed.update(zip(keys, ((v,) for v in columns[6].tolist()), strict=True))

    def add_anchor_columns(self, module: str, ticks: np.ndarray, columns: Sequence[np.ndarray]) -> None:
        """AnchorState: ``columns`` = pad_position, pad_velocity, normal_force, axial_friction
        (N x 2 each), slipping (N x 2 bool), axial_position."""
        pairs = [map(tuple, c.tolist()) for c in columns[:5]]
        rows = zip(*pairs, columns[5].tolist(), strict=True)
        self._anchor[module].update(zip(ticks.tolist(), rows, strict=True))

    def add_propulsion_columns(self, module: str, ticks: np.ndarray, columns: Sequence[np.ndarray]) -> None:
        """PropulsionState: ``columns`` = position, velocity, axial_position."""
        self._prop[module].update(zip(ticks.tolist(), _rows(columns), strict=True))

    def add_drill_columns(self, ticks: np.ndarray, columns: Sequence[np.ndarray]) -> None:
        """DrillState: ``columns`` = speed, feed_force, cutting_torque, face_position."""
        self._drill.update(zip(ticks.tolist(), _rows(columns), strict=True))

    def add_command_columns(self, module: str, ticks: np.ndarray, joint_velocity: np.ndarray) -> None:
        """VelocityCommand: ``joint_velocity`` N x k."""
        self._command[module].update(zip(ticks.tolist(), map(tuple, joint_velocity.tolist()), strict=True))

    def add_status_columns(self, ticks: np.ndarray, columns: Sequence[np.ndarray]) -> None:
        """SimStatus: ``columns`` = body_wall_contact_ticks, command_timeouts."""
        self._status.update(zip(ticks.tolist(), _rows(columns), strict=True))

    # ------------------------------------------------------------------ alignment
    def ticks(self) -> np.ndarray:
        """Ticks for which the simulator's positions were recorded (the record's time base)."""
        if not self._positions:
            return np.zeros(0, dtype=np.int64)
        lo, hi = min(self._positions), max(self._positions)
        return np.arange(lo, hi + 1, dtype=np.int64)

    @staticmethod
    def _aligned(samples: dict[int, tuple], ticks: np.ndarray, width: int, default: tuple) -> list[tuple]:
        out: list[tuple] = []
        last = default
        for k in ticks:
            last = samples.get(int(k), last)
            if len(last) != width:
                last = default
            out.append(last)
        return out

    def build(self) -> MissionRecord:
        ticks = self.ticks()
        n = ticks.size
        pos = np.array(self._aligned(self._positions, ticks, 7, (np.nan,) * 7), dtype=float).reshape(n, 7)
        # Activation in force at tick k: the one published for tick k-1.
        shifted = {k + 1: v for k, v in self._activation.items()}
        act = np.array(self._aligned(shifted, ticks, 6, (STATE_IDLE, 0, 0, 0, 0, 0)), dtype=np.int64).reshape(
            n, 6
        )
        feed = np.array(
            self._aligned({k + 1: v for k, v in self._feed.items()}, ticks, 1, (np.nan,)), dtype=float
        ).reshape(n)
        anchors: dict[str, AnchorTrack] = {}
        for m in ANCHORS:
            rows = self._aligned(
                self._anchor[m],
                ticks,
                6,
                ((np.nan,) * 2, (np.nan,) * 2, (np.nan,) * 2, (np.nan,) * 2, (False, False), np.nan),
            )
            cmd = np.array(self._aligned(self._command[m], ticks, 2, (np.nan, np.nan)), dtype=float)
            anchors[m] = AnchorTrack(
                pad_position=np.array([r[0] for r in rows], dtype=float).reshape(n, 2),
                pad_velocity=np.array([r[1] for r in rows], dtype=float).reshape(n, 2),
                normal_force=np.array([r[2] for r in rows], dtype=float).reshape(n, 2),
                axial_friction=np.array([r[3] for r in rows], dtype=float).reshape(n, 2),
                slipping=np.array([r[4] for r in rows], dtype=bool).reshape(n, 2),
                axial_position=np.array([r[5] for r in rows], dtype=float).reshape(n),
                command_velocity=cmd.reshape(n, 2),
            )
        propulsion: dict[str, PropulsionTrack] = {}
        for m in PROPULSION:
            rows = np.array(self._aligned(self._prop[m], ticks, 3, (np.nan,) * 3), dtype=float).reshape(n, 3)
            cmd = np.array(self._aligned(self._command[m], ticks, 1, (np.nan,)), dtype=float).reshape(n)
            propulsion[m] = PropulsionTrack(rows[:, 0], rows[:, 1], rows[:, 2], cmd)
        drill = np.array(self._aligned(self._drill, ticks, 4, (np.nan,) * 4), dtype=float).reshape(n, 4)
        drill_cmd = np.array(self._aligned(self._command["ehm"], ticks, 1, (np.nan,)), dtype=float).reshape(n)
        status = np.array(self._aligned(self._status, ticks, 2, (0, 0)), dtype=np.int64).reshape(n, 2)
        return MissionRecord(
            dt=self.dt,
            tick=ticks,
            positions={k: pos[:, i] for i, k in enumerate(POSITION_KEYS)},
            state=act[:, 0],
            cycle=act[:, 1],
            activation={"dpm": act[:, 2], "fam": act[:, 3], "bpm": act[:, 4], "bam": act[:, 5]},
            anchors=anchors,
            propulsion=propulsion,
            drill=DrillTrack(drill[:, 0], drill[:, 1], drill[:, 2], drill[:, 3], drill_cmd),
            body_wall_contact_ticks=status[:, 0],
            command_timeouts=status[:, 1],
            lateral_offset=pos[:, 6],
            meta=dict(self.meta),
            feed_rate=feed,
            activation_recorded=np.isin(ticks, np.array(list(self._activation), dtype=np.int64)),
        )
