"""The simulator's side of the lockstep protocol as a pure core: the wait for the commands of tick k.

After publishing tick k the simulator waits for one command of tick k from every module. A module
that does not answer within the wait gets its hold command and becomes *lost*: later ticks wait
for it only briefly (so a dead controller costs one long wait, and sim time goes on with its hold
command while it is restarted), until it answers a tick in time again, or shows it is alive one
tick behind. A module that has not answered once since the start waits the start-up wait
(``STARTUP``: discovery), not the per-tick one. A missing command (lost on the way, or late) is
replaced by the module's last command for up to ``repeat_ticks`` ticks in a row, then by its hold
command: a lossy link does not stall a moving module at every lost message. No rclpy and no clock:
the node arms its timers from :meth:`wait_kind` and calls :meth:`time_out` when one fires.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

FULL, LOST_ONLY, STARTUP, COMPLETE, WAITING = "full", "lost_only", "startup", "complete", "waiting"


class LockstepBarrier:
    """Collects the commands of one tick; ``hold[m]`` is module m's hold command."""

    def __init__(
        self, modules: Sequence[str], hold: Mapping[str, tuple[float, ...]], repeat_ticks: int = 0
    ) -> None:
        if repeat_ticks < 0:
            raise ValueError(f"command_repeat_ticks = {repeat_ticks!r}: out of range, valid range [0, inf)")
        self.modules = tuple(modules)
        self.hold = dict(hold)
        self.repeat_ticks = int(repeat_ticks)
        self.answers: dict[str, tuple[float, ...]] = {}
        self.lost: set[str] = set()
        self.answered: set[str] = set()  # modules that answered at least once (discovered)
        self.repeated = 0  # missing commands replaced by the module's last one
        self._last: dict[str, tuple[float, ...]] = {}  # last command each module sent itself
        self._in_row: dict[str, int] = {}  # consecutive ticks its last command was repeated

    def _missing(self, module: str) -> tuple[float, ...]:
        """What a module whose command of this tick is missing gets: its last command while it was
        repeated fewer than ``repeat_ticks`` ticks in a row, else its hold command."""
        last = self._last.get(module)
        n = self._in_row.get(module, 0)
        if last is None or n >= self.repeat_ticks:
            return self.hold[module]
        self._in_row[module] = n + 1
        self.repeated += 1
        return last

    def accepts(self, module: str, tick: int, world_tick: int) -> tuple[bool, bool]:
        """(whether a command of ``tick`` counts for the tick being waited for, whether ``module``
        just came back). A stale, early or duplicate command does not count, but a lost module one
        tick behind is alive (restarted): it is waited for in full again from the next tick on."""
        if tick != world_tick or module in self.answers:
            if module in self.lost and tick + 1 == world_tick:
                self.lost.discard(module)
                return False, True
            return False, False
        return True, False

    def answer(self, module: str, velocities: tuple[float, ...] | None) -> tuple[str, bool]:
        """Record ``module``'s answer (None: lost on the way: its last command or its hold command,
        see :meth:`_missing`). Returns (``COMPLETE`` when every module answered, ``LOST_ONLY`` when
        only lost modules are missing, else ``WAITING``; whether ``module`` just came back)."""
        self.answered.add(module)
        if velocities is None:
            self.answers[module] = self._missing(module)
        else:
            self.answers[module] = velocities
            self._last[module] = velocities
            self._in_row[module] = 0
        back = module in self.lost
        self.lost.discard(module)
        if len(self.answers) == len(self.modules):
            return COMPLETE, back
        if self.lost and all(m in self.answers or m in self.lost for m in self.modules):
            return LOST_ONLY, back
        return WAITING, back

    def time_out(self) -> tuple[list[str], list[str]]:
        """The wait ended: every missing module gets its last or its hold command (:meth:`_missing`).
        Returns (missing, newly lost)."""
        missing = [m for m in self.modules if m not in self.answers]
        for m in missing:
            self.answers[m] = self._missing(m)
        newly_lost = [m for m in missing if m not in self.lost]
        self.lost.update(newly_lost)
        return missing, newly_lost

    def take(self) -> dict[str, tuple[float, ...]]:
        """The answers of the tick (to step the world with); the barrier starts the next tick."""
        answers, self.answers = self.answers, {}
        return answers

    def wait_kind(self) -> str:
        """How long to wait for the next tick: ``STARTUP`` (first_command_timeout) while a module that
        is not lost never answered, ``LOST_ONLY`` (lost_command_wait) when every module is lost, else
        ``FULL`` (command_timeout)."""
        if self.lost and len(self.lost) == len(self.modules):
            return LOST_ONLY
        if any(m not in self.answered and m not in self.lost for m in self.modules):
            return STARTUP
        return FULL

    def reset(self) -> None:
        """A new world (tick 0 again): no answers, nobody lost, no last command to repeat."""
        self.answers.clear()
        self.lost.clear()
        self._last.clear()
        self._in_row.clear()
