"""The gait's side of the lockstep protocol as a pure core: per-tick staging of the module states.

The gait steps once per tick k, on exactly the five module states of tick k. It runs beside the
controllers (they use activation k-1 at tick k), so the simulator may already publish tick k+1
while the gait still waits for a state of tick k: a state of a newer tick is staged under its tick,
not applied. Tick k is decided once every module delivered its state of tick k or a newer one (a
state lost in a burst beyond the queue depth never comes: that module keeps its last values). A
module whose newest state lags the newest one by more than ``stale_limit`` seconds of sim time does
not hold the gait up: it steps on what there is, and the gait core, seeing the stale stamp,
enters SAFE_HOLD.

No rclpy and no clock: stamps (sim seconds) come with the states. The node passes two callbacks:
``apply(row)`` applies a row of states (None where a module has none) to the gait inputs and
updates ``stamps[i]`` (the applied stamp per module) for each one it accepts, and ``step(tick, now,
state)`` steps the gait core on tick ``tick`` (``state``: a state of that tick, for its header).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any


class TickSynchroniser:
    """Stages module states per tick and steps the gait once per complete (or stale) tick."""

    def __init__(
        self,
        stamps: Sequence[float],
        apply: Callable[[list[Any]], None],
        step: Callable[[int, float, Any], None],
        *,
        stale_limit: float,
        modules: int = 5,
    ) -> None:
        self.stamps = stamps  # the applied stamp per module (owned by the caller's inputs)
        self._apply = apply
        self._step = step
        self.stale_limit = stale_limit
        self.modules = modules
        self.newest = [-1] * modules  # newest tick seen per module
        self.stage: dict[int, list[Any]] = {}  # tick -> the states of that tick (None: not yet)
        self.last_tick = -1  # tick of the last step

    @property
    def started(self) -> bool:
        """Whether any state arrived yet."""
        return any(t >= 0 for t in self.newest)

    def arrive(self, index: int, tick: int, stamp: float, state: Any) -> None:
        """Module ``index``'s state of ``tick``, stamped ``stamp`` (sim s)."""
        n = self.modules
        if tick <= self.last_tick:
            # Old or duplicate. But a module that lagged made the gait step without it (below); its
            # state of a tick already stepped is still its newest news: apply it if it is newer than
            # what the inputs hold, or the module stays stale for good (each later state would again
            # arrive just after the step it missed).
            if stamp > self.stamps[index]:
                self._apply([state if i == index else None for i in range(n)])
            return
        row = self.stage.get(tick)
        if row is None:
            row = self.stage[tick] = [None] * n
        row[index] = (stamp, state)
        newest = self.newest
        newest[index] = max(newest[index], tick)
        stepped = False
        while self.stage:
            oldest = min(self.stage)
            nxt = self.stage[oldest]
            if None in nxt and not all(nxt[i] is not None or newest[i] > oldest for i in range(n)):
                break
            self._consume(oldest)
            stepped = True
        if stepped or not self.stage or min(newest) < 0:
            return
        # some module lags: how old is its newest state (as applied so far plus what is staged)?
        lag = list(self.stamps)
        for k in sorted(self.stage):
            for i, entry in enumerate(self.stage[k]):
                if entry is not None:
                    lag[i] = entry[0]
        if min(lag) < stamp - self.stale_limit:
            # step on what there is: the core sees the stale module and enters SAFE_HOLD
            for k in sorted(self.stage):
                if k < tick:
                    self._apply_staged(self.stage.pop(k))
            self._consume(tick, stamp, state)

    def _apply_staged(self, row: list[Any]) -> None:
        self._apply([None if entry is None else entry[1] for entry in row])

    def _consume(self, tick: int, now: float | None = None, state: Any = None) -> None:
        row = self.stage.pop(tick, None)
        if row is not None:
            self._apply_staged(row)
            if state is None:
                now, state = next(entry for entry in row if entry is not None)
        for k in [k for k in self.stage if k <= tick]:
            del self.stage[k]
        self.last_tick = tick
        self._step(tick, now, state)
