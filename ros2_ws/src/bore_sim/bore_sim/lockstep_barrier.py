"""The simulator's side of the lockstep protocol as a pure core: the wait for the commands of tick k.

After publishing tick k the simulator waits for one command of tick k from every module. A module
that does not answer within the wait gets its hold command and becomes *lost*: later ticks wait
for it only briefly (so a dead controller costs one long wait, and sim time goes on with its hold
command while it is restarted), until it answers a tick in time again, or shows it is alive one
tick behind. No rclpy and no clock: the node arms its timers from :meth:`wait_kind` and calls
:meth:`time_out` when one fires.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

FULL, LOST_ONLY, COMPLETE, WAITING = "full", "lost_only", "complete", "waiting"


class LockstepBarrier:
    """Collects the commands of one tick; ``hold[m]`` is module m's hold command."""

    def __init__(self, modules: Sequence[str], hold: Mapping[str, tuple[float, ...]]) -> None:
        self.modules = tuple(modules)
        self.hold = dict(hold)
        self.answers: dict[str, tuple[float, ...]] = {}
        self.lost: set[str] = set()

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
        """Record ``module``'s answer (None: lost on the way, its hold command). Returns (``COMPLETE``
        when every module answered, ``LOST_ONLY`` when only lost modules are missing, else
        ``WAITING``; whether ``module`` just came back)."""
        self.answers[module] = velocities if velocities is not None else self.hold[module]
        back = module in self.lost
        self.lost.discard(module)
        if len(self.answers) == len(self.modules):
            return COMPLETE, back
        if self.lost and all(m in self.answers or m in self.lost for m in self.modules):
            return LOST_ONLY, back
        return WAITING, back

    def time_out(self) -> tuple[list[str], list[str]]:
        """The wait ended: every missing module gets its hold command. Returns (missing, newly lost)."""
        missing = [m for m in self.modules if m not in self.answers]
        for m in missing:
            self.answers[m] = self.hold[m]
        newly_lost = [m for m in missing if m not in self.lost]
        self.lost.update(newly_lost)
        return missing, newly_lost

    def take(self) -> dict[str, tuple[float, ...]]:
        """The answers of the tick (to step the world with); the barrier starts the next tick."""
        answers, self.answers = self.answers, {}
        return answers

    def wait_kind(self) -> str:
        """How long to wait for the next tick: ``FULL`` (command_timeout), or ``LOST_ONLY``
        (lost_command_wait) when every module is lost."""
        return LOST_ONLY if self.lost and len(self.lost) == len(self.modules) else FULL

    def reset(self) -> None:
        self.answers.clear()
        self.lost.clear()
